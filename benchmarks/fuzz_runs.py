"""Fuzz ``harecap run`` (a resume) and ``harecap report`` with random and hostile run folders.

    .venv/bin/python benchmarks/fuzz_runs.py -n 10000 [--seed 1]

Each example copies one played tiny simulated run, damages its results table and files
(malformed JSON, wrong types, huge numbers, non-UTF-8 bytes, torn rows, symbolic links), then
resumes and reports it. The property (tests/runs/fuzzing.py): exit 0, 1, 2 or 3 with at most one
error line, no traceback, nothing written outside the run folder or the report's folder. It
prints how many examples ran and how many failed, with the first failures.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import traceback
from pathlib import Path

from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.runs.fuzzing

from tests.runs.fuzzing import Damage, check_one, damages, play_tiny


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", "--examples", type=int, default=200, help="examples to run")
    parser.add_argument("--seed", type=int, default=None, help="seed of the examples")
    parser.add_argument("--show", type=int, default=3, help="failures to print in full")
    args = parser.parse_args()
    failures: list[str] = []
    ran = 0
    with tempfile.TemporaryDirectory() as tmp:
        played = Path(tmp) / "played"
        play_tiny(played)
        rows = [json.loads(line) for line in (played / "results.jsonl").read_text().splitlines()]

        @settings(max_examples=args.examples, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))  # fmt: skip
        @given(data=st.data())
        def example(data: st.DataObject) -> None:
            nonlocal ran
            change: Damage = data.draw(damages(rows))
            ran += 1
            with tempfile.TemporaryDirectory() as work:
                try:
                    check_one(played, Path(work), change)
                except AssertionError:
                    failures.append(f"{change}\n{traceback.format_exc(limit=2)}")
            if ran % 500 == 0:
                print(f"... {ran} examples, {len(failures)} failed", flush=True)

        if args.seed is not None:
            example = seed(args.seed)(example)
        example()
    print(f"{ran} examples ran, {len(failures)} failed")
    for failure in failures[: args.show]:
        print("---", failure, sep="\n")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
