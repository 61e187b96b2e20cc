#!/usr/bin/env bash
# Packs the C interface of pm-axis (crates/pm_capi) into OUT/NAME.tar.gz: a prefix with include/
# (pm_axis.h, pm_axis.hpp), lib/ (libpm_axis.a, libpm_axis.so, pkgconfig/pm_axis.pc, cmake/pm_axis/),
# share/pm_axis/ (the examples with their CMake project, docs/c_api.md) and LICENSE. pkg-config and CMake
# find it wherever it is unpacked. Called by scripts/release.sh.
# Usage: scripts/capi_package.sh --target TRIPLE --out DIR --name NAME
set -euo pipefail
cd "$(dirname "$0")/.."
target="" out="dist" name=""
while [ $# -gt 0 ]; do
    case "$1" in
        --target) target="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        --name) name="$2"; shift 2 ;;
        *) echo "capi_package.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
[ -n "$name" ] || { echo "capi_package.sh: --name is required" >&2; exit 2; }
stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
if [ -n "$target" ]; then export CARGO_BUILD_TARGET="$target"; fi
crates/pm_capi/install.sh "$stage/$name"
install -d "$stage/$name/share/pm_axis"
cp -r examples "$stage/$name/share/pm_axis/examples"
install -m 644 docs/c_api.md "$stage/$name/share/pm_axis/c_api.md"
install -m 644 LICENSE "$stage/$name/LICENSE"
mkdir -p "$out"
tar czf "$out/$name.tar.gz" -C "$stage" "$name"
echo "packed $out/$name.tar.gz"
