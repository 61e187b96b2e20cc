#!/usr/bin/env bash
# Builds every release artefact of pm-axis into dist/ from a clean tree:
#   - the portable Python wheel: abi3 (every CPython from 3.11), manylinux2014 (glibc 2.17), linked with
#     zig through maturin, checked by maturin's policy check and by `auditwheel show`;
#   - the source distribution (the fallback for other platforms; needs Rust to install);
#   - the C package of the C interface (header(s), static and shared library, pkg-config and CMake files,
#     examples, licence), when crates/pm_capi is in the tree, linked with zig for glibc 2.17 as the wheel.
# Usage: scripts/release.sh [--target x86_64-unknown-linux-gnu] [--out dist]
# It installs its own build tools (maturin[zig], ziglang, auditwheel) into .venv-release. The GitHub
# workflow .github/workflows/release.yml calls this script once per target.
set -euo pipefail
cd "$(dirname "$0")/.."

target="x86_64-unknown-linux-gnu"
out="dist"
while [ $# -gt 0 ]; do
    case "$1" in
        --target) target="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
        *) echo "release.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
    esac
done
case "$target" in
    x86_64-unknown-linux-gnu) plat="manylinux2014"; arch="x86_64-linux-gnu" ;;
    aarch64-unknown-linux-gnu) plat="manylinux2014"; arch="aarch64-linux-gnu" ;;
    *) echo "release.sh: target $target is not supported (x86_64- or aarch64-unknown-linux-gnu)" >&2; exit 2 ;;
esac

# The output directory is replaced: only a previous output of this script (its SHA256SUMS), an empty
# directory or a new one inside this tree, never an arbitrary path.
repo="$PWD"
out_abs="$(realpath -m -- "$out")"
case "$out_abs" in
    "$repo"/?*) ;;
    *) echo "release.sh: --out $out is outside this tree ($repo): refused" >&2; exit 2 ;;
esac
if [ -e "$out_abs" ] && { [ ! -d "$out_abs" ] || { [ -n "$(ls -A "$out_abs")" ] && [ ! -f "$out_abs/SHA256SUMS" ]; }; }; then
    echo "release.sh: --out $out exists and is not an output of this script (no SHA256SUMS): remove it yourself" >&2
    exit 2
fi

version="$(sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -1)"
start=$(date +%s)
echo "== pm-axis $version release build for $target into $out/"

if [ ! -x .venv-release/bin/python ]; then
    python3 -m venv .venv-release
fi
.venv-release/bin/python -m pip install --quiet --upgrade pip
.venv-release/bin/python -m pip install --quiet "maturin[zig]>=1.5,<2" "auditwheel>=6" "patchelf>=0.17"
export PATH="$PWD/.venv-release/bin:$PATH"   # maturin finds zig as `python -m ziglang`
maturin="maturin"
if command -v rustup >/dev/null && ! rustup target list --installed | grep -qx "$target"; then
    rustup target add "$target"
fi

rm -rf -- "$out_abs"
mkdir -p "$out"
"$maturin" build --release --locked --zig --compatibility "$plat" --target "$target" --out "$out"
"$maturin" sdist --out "$out"
wheel="$(ls "$out"/*.whl)"
.venv-release/bin/auditwheel show "$wheel" | tee "$out/auditwheel.txt"
# The wheel must be what its name promises: glibc 2.17 at the most.
grep -q "consistent with the following platform tag" "$out/auditwheel.txt" &&
    grep -q '"manylinux_2_17_' "$out/auditwheel.txt" || {
    echo "release.sh: auditwheel does not find $wheel manylinux_2_17 (see $out/auditwheel.txt)" >&2
    exit 1
}

host="$(rustc -vV | sed -n 's/^host: //p')"
if [ "$target" != "$host" ]; then
    echo "(no C package: it is built natively; run this script on a $target machine)"
elif [ -d crates/pm_capi ] && [ -x scripts/capi_package.sh ]; then
    scripts/capi_package.sh --target "$target" --out "$out" --name "pm_axis-capi-$version-$arch" --glibc "$arch.2.17"
else
    echo "(no C package: crates/pm_capi or scripts/capi_package.sh is not in this tree)"
fi

(cd "$out" && sha256sum -- * > SHA256SUMS)
echo "== built in $(( $(date +%s) - start )) s:"
ls -l "$out"
