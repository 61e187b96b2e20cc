"""The release: one version everywhere, and the artefacts scripts/release.sh builds (the portable wheel's
tag and the shared libraries it needs, the sdist's file list, the C package's contents). `.ci/run` builds
them and points ``PM_AXIS_DIST`` at them; there (``CI=true``) a missing artefact fails."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

import pm_axis

ROOT = Path(__file__).resolve().parents[1]
VERSION = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]["version"]
#: The C ABI's version (`PMX_ABI_VERSION`, one place: crates/pm_capi/src/lib.rs): the shared library's
#: SONAME is libpm_axis.so.ABI.
_ABI = re.search(r"pub const PMX_ABI_VERSION: u32 = (\d+);", (ROOT / "crates/pm_capi/src/lib.rs").read_text())
ABI = int(_ABI.group(1)) if _ABI else 0
WHEEL_TAG = "cp311-abi3-manylinux2014_x86_64.manylinux_2_17_x86_64"
#: The system libraries the wheel's extension links (auditwheel show): all in the manylinux2014 set.
WHEEL_LIBRARIES = {"libc.so.6", "libm.so.6", "libpthread.so.0", "libdl.so.2"}


def _dist() -> Path:
    d = os.environ.get("PM_AXIS_DIST")
    if d is None or not Path(d).is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail("PM_AXIS_DIST must name the folder scripts/release.sh built (.ci/run sets it)")
        pytest.skip("no release artefacts: run scripts/release.sh and set PM_AXIS_DIST")
    return Path(d)


def _one(folder: Path, pattern: str) -> Path:
    found = sorted(folder.glob(pattern))
    assert len(found) == 1, f"{pattern} in {folder}: {found}"
    return found[0]


def test_the_version_is_written_once():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "version" not in pyproject and "version" in pyproject["dynamic"]
    assert pm_axis.__version__ == VERSION
    out = subprocess.run([sys.executable, "-m", "pm_axis.cli", "--version"], capture_output=True, text=True)
    assert out.stdout.strip() == f"pm-axis {VERSION}", out.stdout + out.stderr
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert re.search(rf"^## \[{re.escape(VERSION)}\] - \d{{4}}-\d{{2}}-\d{{2}}$", changelog, re.M), VERSION


def test_the_wheel_is_portable_abi3_manylinux2014():
    wheel = _one(_dist(), "pm_axis-*.whl")
    assert wheel.name == f"pm_axis-{VERSION}-{WHEEL_TAG}.whl"
    report = (wheel.parent / "auditwheel.txt").read_text()
    assert 'is consistent with the following platform tag:\n"manylinux_2_17_x86_64"' in report, report
    libs = set(re.findall(r"(lib[\w+-]+\.so\.\d+)\s+with\s+versions", report))
    assert libs == WHEEL_LIBRARIES, report
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    assert "pm_axis/_core.abi3.so" in names and "pm_axis/py.typed" in names and "pm_axis/_core.pyi" in names
    assert f"pm_axis-{VERSION}.dist-info/licenses/LICENSE" in names, sorted(n for n in names if "dist-info" in n)


def _tracked(*folders: str) -> set[str]:
    out = subprocess.run(["git", "ls-files", *folders], cwd=ROOT, capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def _crates_of_the_binding() -> list[str]:
    """The binding crate and every workspace crate it depends on, directly or through another."""
    paths = {
        name: dep["path"]
        for name, dep in tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["dependencies"].items()
        if isinstance(dep, dict) and "path" in dep
    }
    todo, seen = ["crates/pm_py"], []
    while todo:
        crate = todo.pop()
        if crate in seen:
            continue
        seen.append(crate)
        deps = tomllib.loads((ROOT / crate / "Cargo.toml").read_text()).get("dependencies", {})
        todo += [paths[d] for d in deps if d in paths]
    return sorted(seen)


def test_the_sdist_holds_exactly_what_the_build_needs():
    sdist = _one(_dist(), f"pm_axis-{VERSION}.tar.gz")
    with tarfile.open(sdist) as t:
        names = {n.split("/", 1)[1] for n in t.getnames() if "/" in n and t.getmember(n).isfile()}
    crates = _crates_of_the_binding()
    assert "crates/pm_core" in crates
    rust = {p for p in _tracked(*(f"{c}/src" for c in crates)) if p.endswith(".rs")}
    python = _tracked("python/pm_axis")
    fixed = {"Cargo.toml", "Cargo.lock", "pyproject.toml", "README.md", "LICENSE", "PKG-INFO"}
    fixed |= {f"{c}/Cargo.toml" for c in crates}
    want = rust | python | fixed
    assert names == want, (sorted(names - want), sorted(want - names))


def test_the_c_package_has_headers_libraries_package_files_examples_and_licence():
    pkg = _one(_dist(), f"pm_axis-capi-{VERSION}-x86_64-linux-gnu.tar.gz")
    with tarfile.open(pkg) as t:
        names = {n.split("/", 1)[1] for n in t.getnames() if "/" in n and t.getmember(n).isfile()}
    want = {
        "include/pm_axis.h",
        "include/pm_axis.hpp",
        "lib/libpm_axis.a",
        f"lib/libpm_axis.so.{ABI}",
        "lib/pkgconfig/pm_axis.pc",
        "lib/cmake/pm_axis/pm_axisConfig.cmake",
        "lib/cmake/pm_axis/pm_axisConfigVersion.cmake",
        "share/pm_axis/c_api.md",
        "share/pm_axis/examples/CMakeLists.txt",
        "share/pm_axis/examples/c/closed_loop.c",
        "share/pm_axis/examples/cpp/closed_loop.cpp",
        "share/pm_axis/examples/c/runner.c",
        "share/pm_axis/examples/cpp/runner.cpp",
        "share/pm_axis/examples/driver/sim_driver.c",
        "LICENSE",
    }
    assert names == want, (sorted(names - want), sorted(want - names))
    with tarfile.open(pkg) as t:
        link = next(m for m in t.getmembers() if m.name.endswith("/lib/libpm_axis.so"))
    assert link.issym() and link.linkname == f"libpm_axis.so.{ABI}"


def _unpacked(tmp_path: Path) -> Path:
    pkg = _one(_dist(), f"pm_axis-capi-{VERSION}-x86_64-linux-gnu.tar.gz")
    with tarfile.open(pkg) as t:
        t.extractall(tmp_path, filter="tar")
    return _one(tmp_path, "pm_axis-capi-*")


#: The oldest glibc the wheel and the C package run on (manylinux2014).
GLIBC = (2, 17)


def _glibc_needed(elf: Path) -> tuple[int, ...]:
    """The highest GLIBC_ symbol version `elf` imports."""
    out = subprocess.run(["readelf", "--dyn-syms", "-W", str(elf)], capture_output=True, text=True, check=True)
    versions = {tuple(int(p) for p in v.split(".")) for v in re.findall(r"@GLIBC_([\d.]+)", out.stdout)}
    assert versions, f"{elf.name} imports no versioned glibc symbol: {out.stdout[:500]}"
    return max(versions)


def test_every_shipped_binary_runs_on_glibc_2_17(tmp_path: Path) -> None:
    wheel = _one(_dist(), "pm_axis-*.whl")
    with zipfile.ZipFile(wheel) as z:
        z.extract("pm_axis/_core.abi3.so", tmp_path / "wheel")
    binaries = [tmp_path / "wheel/pm_axis/_core.abi3.so", _unpacked(tmp_path) / "lib" / f"libpm_axis.so.{ABI}"]
    needed = {b.name: _glibc_needed(b) for b in binaries}
    assert all(v <= GLIBC for v in needed.values()), needed


def test_the_shared_library_has_the_abi_version_in_its_soname(tmp_path: Path) -> None:
    lib = _unpacked(tmp_path) / "lib" / f"libpm_axis.so.{ABI}"
    out = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True, check=True).stdout
    assert re.search(rf"\(SONAME\)\s+Library soname: \[libpm_axis\.so\.{ABI}\]", out), out


@pytest.mark.parametrize(
    ("request_", "found"), [("0.1", True), (VERSION, True), ("0.0.9", False), ("0.2", False), ("1.0", False)]
)
def test_cmake_finds_the_package_only_for_a_compatible_version(tmp_path: Path, request_: str, found: bool) -> None:
    cmake = os.environ.get("PMX_CMAKE") or shutil.which("cmake")
    if cmake is None:
        if os.environ.get("CI") == "true":
            pytest.fail("PMX_CMAKE must name cmake (.ci/run sets it)")
        pytest.skip("no cmake")
    prefix = _unpacked(tmp_path / "pkg")
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.16)\nproject(t NONE)\n"
        f'find_package(pm_axis {request_} QUIET)\nmessage(STATUS "found=${{pm_axis_FOUND}}")\n'
    )
    r = subprocess.run(
        [cmake, "-S", str(proj), "-B", str(tmp_path / "b"), f"-DCMAKE_PREFIX_PATH={prefix}"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert ("found=1" in r.stdout) == found, r.stdout


@pytest.mark.parametrize("where", ["outside", "foreign"])
def test_release_sh_replaces_only_its_own_output_directory(tmp_path: Path, where: str) -> None:
    root = Path(__file__).resolve().parent.parent
    if where == "outside":
        out, why = tmp_path / "dist", "is outside this tree"
    else:
        foreign = root / "build" / f"not-a-release-{tmp_path.name}"
        foreign.mkdir(parents=True)
        (foreign / "keep.txt").write_text("a user's file")
        out, why = foreign, "is not an output of this script"
    try:
        p = subprocess.run(
            ["bash", str(root / "scripts" / "release.sh"), "--out", str(out)],
            capture_output=True,
            text=True,
            check=False,
            timeout=60,
        )
        assert p.returncode == 2 and why in p.stderr, p.stderr
        if where == "foreign":
            assert (out / "keep.txt").read_text() == "a user's file"
    finally:
        if where == "foreign":
            shutil.rmtree(out)


def test_pkg_config_and_cmake_name_the_same_static_libraries(tmp_path: Path) -> None:
    prefix = _unpacked(tmp_path)
    pc = (prefix / "lib" / "pkgconfig" / "pm_axis.pc").read_text()
    private = next(line for line in pc.splitlines() if line.startswith("Libs.private:")).split(":", 1)[1].split()
    cmake = (prefix / "lib" / "cmake" / "pm_axis" / "pm_axisConfig.cmake").read_text()
    listed = re.search(r'INTERFACE_LINK_LIBRARIES "([^"]*)"', cmake)
    assert listed, cmake
    assert [f"-l{lib}" for lib in listed.group(1).split(";")] == private
    assert "-lpthread" in private and "-lm" in private  # what the Rust standard library needs
