#!/usr/bin/env bash
# Installs pm-axis with its test dependencies into ./.venv and runs every check: Rust format, lints and
# tests (the binding crate is not compiled by `cargo test`), then the Python tests against the installed
# wheel. Exits non-zero on any failure. `.ci/run` calls exactly this script.
set -euo pipefail
cd "$(dirname "$0")/.."

python3 -m venv .venv
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install --quiet --upgrade pip
python -m pip install --quiet ".[test]"          # builds the Rust extension with maturin

cargo fmt --all --check
cargo clippy --workspace --all-targets --quiet -- -D warnings
cargo test --workspace --quiet
ruff check python tests benches
python -m mypy python/pm_axis
python -m mypy.stubtest pm_axis._core
python -m pytest -q -p no:cacheprovider
