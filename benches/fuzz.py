"""The fuzzers at scale: the Rust property tests (`crates/pm_core/tests/fuzz_core.rs`, proptest) and the
Python ones (`tests/test_fuzz_api.py`, hypothesis) with `--cases` cases per target (default 10^4; CI
runs 256 and 60). Prints the cases, the outcome and the wall time of each run.

    python benches/fuzz.py [--cases 10000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(name: str, cmd: list[str], env: dict[str, str]) -> bool:
    t = time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, env={**os.environ, **env}, capture_output=True, text=True, check=False)
    dt = time.perf_counter() - t
    tail = [ln for ln in (r.stdout + r.stderr).splitlines() if "passed" in ln or "test result" in ln or "FAIL" in ln]
    print(f"{name}: {'ok' if r.returncode == 0 else 'FAILED'} in {dt:.1f} s: {' | '.join(tail[-3:])}", flush=True)
    if r.returncode != 0:
        print(r.stdout[-4000:], r.stderr[-4000:], sep="\n")
    return r.returncode == 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=10_000)
    args = ap.parse_args()
    n = str(args.cases)
    print(f"{args.cases} cases per target (the runner's driver target: {args.cases // 10})")
    ok = run(
        "rust (Nmpc::step, pressure loops, cascade)",
        ["cargo", "test", "--release", "-p", "pm_core", "--test", "fuzz_core"],
        {"PM_FUZZ_CASES": n},
    )
    ok &= run(
        "python (scenario dicts, measurements, Nmpc arguments, Runner driver)",
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--durations=0", "tests/test_fuzz_api.py"],
        {"PM_FUZZ_EXAMPLES": n},
    )
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
