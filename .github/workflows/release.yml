# Builds the release artefacts of pm-axis with the same script as a developer does (scripts/release.sh),
# once per target, runs every check on the x86_64 build (.ci/run), and on a tag attaches the artefacts to
# the GitHub release. The wheel is abi3 + manylinux2014, so one wheel per target serves every CPython >= 3.11.
name: release

on:
  push:
    tags: ["v*"]
  workflow_dispatch:

jobs:
  build:
    strategy:
      fail-fast: false
      matrix:
        include:
          - target: x86_64-unknown-linux-gnu
            runner: ubuntu-latest
            check: true
          - target: aarch64-unknown-linux-gnu
            runner: ubuntu-24.04-arm
            check: false
    # Each target builds on a machine of its own architecture (the C package is built natively).
    runs-on: ${{ matrix.runner }}
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
        with:
          targets: ${{ matrix.target }}
          components: rustfmt, clippy
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Build the wheel, the sdist and the C package
        if: ${{ !matrix.check }}
        run: scripts/release.sh --target ${{ matrix.target }} --out dist
      - name: Build and run every check (.ci/run calls scripts/release.sh)
        if: ${{ matrix.check }}
        env:
          CI: "true"
        run: bash .ci/run
      - uses: actions/upload-artifact@v4
        with:
          name: pm-axis-${{ matrix.target }}
          path: |
            dist/*.whl
            dist/*.tar.gz
            dist/auditwheel.txt
            dist/SHA256SUMS

  publish:
    needs: build
    if: startsWith(github.ref, 'refs/tags/v')
    runs-on: ubuntu-latest
    permissions:
      contents: write
    steps:
      - uses: actions/download-artifact@v4
        with:
          path: dist
          merge-multiple: true
      - name: Attach the artefacts to the release
        env:
          GH_TOKEN: ${{ github.token }}
        run: gh release create "${GITHUB_REF_NAME}" dist/*.whl dist/*.tar.gz --repo "${GITHUB_REPOSITORY}" --generate-notes
