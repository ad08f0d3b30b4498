"""Fuzz `harecap view` with random and hostile episode files, as many examples as asked.

The property is the one of tests/view/test_view_fuzz.py (tests/view/fuzz.py): well-formed
trajectories with hostile strings, numbers and nesting in their fields, and broken files (lines
that are not JSON, non-UTF-8 bytes, torn last lines) through `harecap view` and `harecap view
--tree` exit 0 or 2, print one line (or warnings), no traceback, and write nothing outside the
output folder. Failures are counted, not shrunk; the first few are printed.

    .venv/bin/python benchmarks/fuzz_view.py -n 10000 [--seed 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hypothesis import HealthCheck, Phase, given, seed, settings

from tests.view.fuzz import runs_of_files, view_problem


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", "--examples", type=int, default=1000, help="examples to run")
    parser.add_argument("--seed", type=int, default=None, help="seed of the examples")
    parser.add_argument("--show", type=int, default=3, help="failures to print")
    args = parser.parse_args()
    ran, failures = 0, []

    @settings(max_examples=args.examples, deadline=None, database=None,
              phases=[Phase.generate], suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(runs_of_files())
    def one(files: list[bytes]) -> None:
        nonlocal ran
        ran += 1
        problem = view_problem(files)
        if problem is not None:
            failures.append((problem, files))
        if ran % 500 == 0:
            print(f"... {ran} examples, {len(failures)} failed", flush=True)

    if args.seed is not None:
        one = seed(args.seed)(one)
    started = time.perf_counter()
    one()
    for problem, files in failures[: args.show]:
        print(f"FAILED: {problem}\n  files: {files!r:.600}")
    seconds = time.perf_counter() - started
    print(f"{ran} examples ran, {len(failures)} failed ({seconds:.0f} s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
