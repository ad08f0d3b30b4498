"""Fuzz ``harecap rules learn / show / audit`` with hostile trajectories and libraries.

    .venv/bin/python benchmarks/fuzz_rules.py -n 10000 [--seed 1]

Each example copies one played tiny simulated ReCAP run (or the library learned from it),
replaces one value anywhere in it by a hostile one (markup, control characters, huge integers,
NaN, wrong types) and damages the file's lines (garbage, torn, not UTF-8, nesting too deep),
then runs the commands. The property (tests/rules/test_hostile_files.py): exit 0 or 2 with one
error line, no traceback, nothing written but the named output. Prints how many examples ran
and how many failed, with the first failures.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, seed, settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.rules

from tests.rules.test_hostile_files import (
    LIBRARY_CASES,
    TRAJECTORY_CASES,
    library_case,
    play_tiny,
    trajectory_case,
)


def fuzz(
    name: str, cases: dict[str, Any], case: Callable[..., None], n: int, start: int | None
) -> tuple[int, list[str]]:
    """Run ``case`` on ``n`` drawn examples; return how many ran and the failures."""
    failures: list[str] = []
    ran = 0

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(**cases)
    def example(**drawn: Any) -> None:
        nonlocal ran
        ran += 1
        if ran % 500 == 0:
            print(f"{name}: {ran} examples so far, {len(failures)} failed", flush=True)
        with tempfile.TemporaryDirectory() as work:
            try:
                case(work=Path(work), **drawn)
            except Exception:  # every failure is counted, the fuzzing goes on
                shown = {k: repr(v)[:80] for k, v in drawn.items()}
                failures.append(f"{name} {shown}\n{traceback.format_exc(limit=3)}")

    (seed(start)(example) if start is not None else example)()
    return ran, failures


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("-n", "--examples", type=int, default=200, help="examples per entry")
    parser.add_argument("--seed", type=int, default=None, help="seed of the examples")
    parser.add_argument("--show", type=int, default=3, help="failures to print in full")
    parser.add_argument("--only", choices=("trajectories", "libraries"), help="one entry only")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run, library = play_tiny(Path(tmp))
        total = 0
        failed: list[str] = []
        for name, cases, case in (
            ("trajectories", TRAJECTORY_CASES, trajectory_case),
            ("libraries", LIBRARY_CASES, library_case),
        ):
            if args.only not in (None, name):
                continue
            bound = (lambda c: lambda **kw: c(run, library, **kw))(case)
            ran, failures = fuzz(name, cases, bound, args.examples, args.seed)
            print(f"{name}: {ran} examples ran, {len(failures)} failed")
            total += ran
            failed += failures
    for failure in failed[: args.show]:
        print("---", failure, sep="\n")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
