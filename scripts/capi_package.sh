#!/usr/bin/env bash
# Packs the C interface of pm-axis (crates/pm_capi) into OUT/NAME.tar.gz: a prefix with include/
# (pm_axis.h, pm_axis.hpp), lib/ (libpm_axis.a, libpm_axis.so, pkgconfig/pm_axis.pc, cmake/pm_axis/),
# share/pm_axis/ (the examples with their CMake project, docs/c_api.md) and LICENSE. pkg-config and CMake
# find it wherever it is unpacked. Called by scripts/release.sh.
# Usage: scripts/capi_package.sh --target TRIPLE --out DIR --name NAME [--glibc ZIG_TARGET]
# With --glibc (e.g. x86_64-linux-gnu.2.17) the library is linked by zig cc for that glibc (scripts/zig-cc),
# and the static archive is checked the same way: a C example linked with it for that glibc needs no newer
# GLIBC_ symbol.
set -euo pipefail
cd "$(dirname "$0")/.."
target="" out="dist" name="" glibc=""
while [ $# -gt 0 ]; do
    case "$1" in
        --target) target="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        --name) name="$2"; shift 2 ;;
        --glibc) glibc="$2"; shift 2 ;;
        *) echo "capi_package.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
[ -n "$name" ] || { echo "capi_package.sh: --name is required" >&2; exit 2; }
stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
if [ -n "$target" ]; then export CARGO_BUILD_TARGET="$target"; fi
if [ -n "$glibc" ]; then
    [ -n "$target" ] || { echo "capi_package.sh: --glibc needs --target" >&2; exit 2; }
    export PMX_ZIG_TARGET="$glibc"
    export "CARGO_TARGET_$(printf '%s' "$target" | tr 'a-z-' 'A-Z_')_LINKER=$PWD/scripts/zig-cc"
fi
crates/pm_capi/install.sh "$stage/$name"
if [ -n "$glibc" ]; then
    want="${glibc##*gnu.}"
    scripts/zig-cc -std=c11 -O2 -Iinclude examples/c/closed_loop.c "$stage/$name/lib/libpm_axis.a" \
        $(sed -n 's/^Libs.private: //p' "$stage/$name/lib/pkgconfig/pm_axis.pc") -o "$stage/static-check"
    for bin in "$stage/$name/lib/libpm_axis.so."* "$stage/static-check"; do
        top="$(objdump -T "$bin" | grep -o 'GLIBC_[0-9.]*' | sed 's/GLIBC_//' | sort -V | tail -1)"
        if [ "$(printf '%s\n%s\n' "$top" "$want" | sort -V | tail -1)" != "$want" ]; then
            echo "capi_package.sh: $(basename "$bin") needs GLIBC_$top, newer than $want" >&2
            exit 1
        fi
        echo "capi_package.sh: $(basename "$bin") needs at most GLIBC_$top (target $want)"
    done
    rm -f "$stage/static-check"
fi
install -d "$stage/$name/share/pm_axis"
cp -r examples "$stage/$name/share/pm_axis/examples"
# The FMU importer (examples/fmu, docs/fmu.md) is an example of the FMUs, not of the C interface.
rm -rf "$stage/$name/share/pm_axis/examples/fmu"
install -m 644 docs/c_api.md "$stage/$name/share/pm_axis/c_api.md"
install -m 644 LICENSE "$stage/$name/LICENSE"
mkdir -p "$out"
tar czf "$out/$name.tar.gz" -C "$stage" "$name"
echo "packed $out/$name.tar.gz"
