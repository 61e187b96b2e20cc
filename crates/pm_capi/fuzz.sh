#!/usr/bin/env bash
# 10^4 random call sequences through the C ABI (tests/fuzz.rs at PMX_FUZZ_CASES=10000), release build.
set -euo pipefail
cd "$(dirname "$0")/../.."
PMX_FUZZ_CASES="${PMX_FUZZ_CASES:-10000}" cargo test --release -p pm_capi --test fuzz -- --nocapture
