#!/usr/bin/env bash
# Builds every release artefact of pm-axis into dist/ from a clean tree:
#   - the portable Python wheel: abi3 (every CPython from 3.11), manylinux2014 (glibc 2.17), linked with
#     zig through maturin, checked by maturin's policy check and by `auditwheel show`;
#   - the source distribution (the fallback for other platforms; needs Rust to install);
#   - the C package of the C interface (header(s), static and shared library, pkg-config and CMake files,
#     examples, licence), when crates/pm_capi is in the tree, linked with zig for glibc 2.17 as the wheel;
#   - the FMI 3.0 FMUs (docs/fmu.md; x86_64): pm_axis_controller_rig.fmu and pm_axis_rig_<scenario>.fmu for
#     every built-in scenario, written by `pm-axis fmu` of the wheel, whose FMU binary (crates/pm_fmu,
#     libpm_axis_fmu.so, no Python) is linked with zig for glibc 2.17 before maturin packs it.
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
        -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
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
# The FMU binary, into the package before maturin packs the wheel ([tool.maturin] include): the fmi3
# functions without Python (the extension needs libpython's symbols, so it cannot be an FMU's binary),
# linked by zig for glibc 2.17 as the wheel. x86_64 only (the FMUs' platform, x86_64-linux).
fmu_lib="python/pm_axis/_fmu/libpm_axis_fmu.so"
rm -f "$fmu_lib"
if [ "$target" = x86_64-unknown-linux-gnu ]; then
    env PMX_ZIG_TARGET="$arch.2.17" PMX_ZIG_PYTHON="$PWD/.venv-release/bin/python" \
        CARGO_TARGET_X86_64_UNKNOWN_LINUX_GNU_LINKER="$PWD/scripts/zig-cc" \
        cargo build --release --locked -p pm_fmu --target "$target"
    install -D -m 755 "target/$target/release/libpm_axis_fmu.so" "$fmu_lib"
    top="$(objdump -T "$fmu_lib" | grep -o 'GLIBC_[0-9.]*' | sed 's/GLIBC_//' | sort -V | tail -1)"
    if [ "$(printf '%s\n%s\n' "$top" 2.17 | sort -V | tail -1)" != 2.17 ]; then
        echo "release.sh: libpm_axis_fmu.so needs GLIBC_$top, newer than 2.17" >&2
        exit 1
    fi
    echo "release.sh: libpm_axis_fmu.so needs at most GLIBC_$top"
fi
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

# The FMUs, by the wheel's own `pm-axis fmu` (installed into the release tools' environment): the controller
# of `rig` and the rig of every built-in scenario.
if [ "$target" = x86_64-unknown-linux-gnu ] && [ "$target" = "$host" ]; then
    python -c 'import sys, zipfile; sys.exit("pm_axis/_fmu/libpm_axis_fmu.so" not in zipfile.ZipFile(sys.argv[1]).namelist())' "$wheel" || {
        echo "release.sh: $wheel has no pm_axis/_fmu/libpm_axis_fmu.so" >&2
        exit 1
    }
    .venv-release/bin/python -m pip install --quiet "$wheel"
    .venv-release/bin/python -m pip install --quiet --force-reinstall --no-deps "$wheel"
    .venv-release/bin/pm-axis fmu controller rig -o "$out/pm_axis_controller_rig.fmu"
    for s in $(.venv-release/bin/python -c 'import pm_axis; print(*pm_axis.BUILTIN_NAMES)'); do
        .venv-release/bin/pm-axis fmu rig "$s" -o "$out/pm_axis_rig_$s.fmu"
    done
else
    echo "(no FMUs: they are x86_64-linux, written on an x86_64 machine)"
fi

(cd "$out" && sha256sum -- * > SHA256SUMS)
echo "== built in $(( $(date +%s) - start )) s:"
ls -l "$out"
