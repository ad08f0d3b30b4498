"""Fuzz every agent (ReCAP on both packs, ReAct, CoT) with hostile model replies.

    .venv/bin/python benchmarks/fuzz_agents.py -n 10000 [--seed 1]

Each example plays twelve replies drawn from any text, JSON of any shape, plans with hostile
subtasks and replies that ``json.loads`` rejects in odd ways (deep nesting, over-long integers).
The property (tests/agents/test_hostile_replies.py): the agent goes on or ends with a named
termination, only valid actions reach the env, every event is one JSON line. Prints how many
examples ran and how many failed per agent, with the first failures.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.agents

from benchmarks.fuzz_rules import fuzz  # the same driver: count failures, go on
from tests.agents.test_hostile_replies import AGENTS, REPLIES, agent_case


def fuzz_agent(name: str, n: int, start: int | None) -> tuple[int, list[str]]:
    """Play ``n`` drawn scripts with agent ``name``; return how many ran and the failures."""
    return fuzz(
        name, {"replies": REPLIES}, lambda work, replies: agent_case(name, replies), n, start
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("-n", "--examples", type=int, default=200, help="examples per agent")
    parser.add_argument("--seed", type=int, default=None, help="seed of the examples")
    parser.add_argument("--show", type=int, default=3, help="failures to print in full")
    args = parser.parse_args()
    failed: list[str] = []
    for name in AGENTS:
        ran, failures = fuzz_agent(name, args.examples, args.seed)
        print(f"{name}: {ran} examples ran, {len(failures)} failed")
        failed += failures
    for failure in failed[: args.show]:
        print("---", failure, sep="\n")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
