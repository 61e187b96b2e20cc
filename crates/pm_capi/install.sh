#!/usr/bin/env bash
# Builds libpm_axis (release) and installs it into PREFIX for C and C++ users:
#   PREFIX/include/pm_axis.h, pm_axis.hpp
#   PREFIX/lib/libpm_axis.a, libpm_axis.so.N (SONAME libpm_axis.so.N, N the C ABI version) and the link
#   libpm_axis.so -> libpm_axis.so.N
#   PREFIX/lib/pkgconfig/pm_axis.pc                 (pkg-config --cflags --libs pm_axis)
#   PREFIX/lib/cmake/pm_axis/pm_axisConfig.cmake    (find_package(pm_axis): pm_axis::pm_axis, pm_axis::static)
# Usage: crates/pm_capi/install.sh PREFIX   (CARGO_TARGET_DIR and CARGO_BUILD_TARGET are honoured)
# The installed tree is relocatable: pm_axis.pc and pm_axisConfig.cmake find it where it is.
set -euo pipefail
prefix="${1:?usage: install.sh PREFIX}"
root="$(cd "$(dirname "$0")/../.." && pwd)"
target="${CARGO_TARGET_DIR:-$root/target}"
# A cross or explicit target (CARGO_BUILD_TARGET, as cargo reads it) builds into target/<triple>/.
if [ -n "${CARGO_BUILD_TARGET:-}" ]; then target="$target/$CARGO_BUILD_TARGET"; fi
mkdir -p "$prefix"
prefix="$(cd "$prefix" && pwd)"
version="$(sed -n 's/^version = "\(.*\)"/\1/p' "$root/Cargo.toml" | head -1)"

# The build, and the system libraries a static libpm_axis needs as rustc lists them
# (`--print native-static-libs`, printed when it builds; kept beside the library for a build that was
# already up to date): pkg-config's Libs.private and CMake's pm_axis::static both take this one list.
libs_file="$target/release/pm_axis.native-static-libs"
printed="$(cd "$root" && cargo rustc --release --locked --quiet -p pm_capi --lib -- --print native-static-libs 2>&1 |
    sed -n 's/.*native-static-libs: //p' | tail -1)"
if [ -n "$printed" ]; then
    printf '%s\n' "$printed" > "$libs_file"
fi
static_libs="$(cat "$libs_file" 2>/dev/null || true)"
if [ -z "$static_libs" ]; then
    echo "install.sh: rustc did not list the native static libraries (remove $target/release/libpm_axis.a and rerun)" >&2
    exit 1
fi
cmake_libs="$(printf '%s' "$static_libs" | sed 's/-l//g; s/ \+/;/g')"

install -d "$prefix/include" "$prefix/lib/pkgconfig" "$prefix/lib/cmake/pm_axis"
install -m 644 "$root/include/pm_axis.h" "$root/include/pm_axis.hpp" "$prefix/include/"
install -m 644 "$target/release/libpm_axis.a" "$prefix/lib/"
abi="$(sed -n 's/^pub const PMX_ABI_VERSION: u32 = \([0-9]*\);/\1/p' "$root/crates/pm_capi/src/lib.rs")"
soname="libpm_axis.so.$abi"
install -m 755 "$target/release/libpm_axis.so" "$prefix/lib/$soname"
ln -sf "$soname" "$prefix/lib/libpm_axis.so"

cat > "$prefix/lib/pkgconfig/pm_axis.pc" <<PC
prefix=\${pcfiledir}/../..
includedir=\${prefix}/include
libdir=\${prefix}/lib

Name: pm_axis
Description: NMPC cascade controller of a pneumatic-muscle axis (C ABI of pm-axis)
Version: $version
Cflags: -I\${includedir}
Libs: -L\${libdir} -Wl,-rpath,\${libdir} -lpm_axis
Libs.private: $static_libs
PC

cat > "$prefix/lib/cmake/pm_axis/pm_axisConfig.cmake" <<CM
# pm_axis: the C ABI of pm-axis (ABI version $abi). Targets: pm_axis::pm_axis (shared), pm_axis::static.
get_filename_component(_pmx_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
if(NOT TARGET pm_axis::pm_axis)
  add_library(pm_axis::pm_axis SHARED IMPORTED)
  set_target_properties(pm_axis::pm_axis PROPERTIES
    IMPORTED_LOCATION "\${_pmx_prefix}/lib/$soname"
    IMPORTED_SONAME "$soname"
    INTERFACE_INCLUDE_DIRECTORIES "\${_pmx_prefix}/include")
endif()
if(NOT TARGET pm_axis::static)
  add_library(pm_axis::static STATIC IMPORTED)
  set_target_properties(pm_axis::static PROPERTIES
    IMPORTED_LOCATION "\${_pmx_prefix}/lib/libpm_axis.a"
    INTERFACE_INCLUDE_DIRECTORIES "\${_pmx_prefix}/include"
    INTERFACE_LINK_LIBRARIES "$cmake_libs")
endif()
unset(_pmx_prefix)
set(pm_axis_ABI_VERSION $abi)
set(pm_axis_FOUND TRUE)
CM
# Compatible as the ABI is: a request for the same major version (for 0.x, the same minor: a 0.x minor
# release may change the ABI) that is not newer than this one.
cat > "$prefix/lib/cmake/pm_axis/pm_axisConfigVersion.cmake" <<'CMV'
set(PACKAGE_VERSION "@VERSION@")
set(PACKAGE_VERSION_COMPATIBLE FALSE)
string(REGEX REPLACE "^([0-9]+)\\.([0-9]+).*" "\\1" _pmx_major "${PACKAGE_VERSION}")
string(REGEX REPLACE "^([0-9]+)\\.([0-9]+).*" "\\2" _pmx_minor "${PACKAGE_VERSION}")
if(NOT PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION
   AND PACKAGE_FIND_VERSION_MAJOR STREQUAL _pmx_major
   AND (NOT _pmx_major STREQUAL "0" OR PACKAGE_FIND_VERSION_MINOR STREQUAL _pmx_minor))
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
endif()
if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
  set(PACKAGE_VERSION_EXACT TRUE)
endif()
unset(_pmx_major)
unset(_pmx_minor)
CMV
sed -i "s/@VERSION@/$version/" "$prefix/lib/cmake/pm_axis/pm_axisConfigVersion.cmake"
echo "installed libpm_axis $version into $prefix"
