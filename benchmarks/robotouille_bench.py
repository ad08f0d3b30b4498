"""Reset and step latency of RobotouilleEnv over all 200 evaluation instances, and peak memory.

Run: ``.venv/bin/python benchmarks/robotouille_bench.py [--data-dir DIR] [--steps 40]``

Each instance is reset once (layout generation, state building, rendering) and then played
for ``--steps`` steps of a seeded random walk over the valid actions (so cutting, cooking,
frying, filling and boiling all occur). Goals: every reset < 50 ms, median step < 1 ms, peak
memory < 200 MB (the process's peak resident size). The exit status is 1 if a goal is missed.
"""

from __future__ import annotations

import argparse
import random
import resource
import statistics
import sys
import time
from pathlib import Path

from harecap.envs.robotouille import RobotouilleEnv, load_suite

RESET_GOAL_MS = 50.0
STEP_MEDIAN_GOAL_MS = 1.0
MEMORY_GOAL_MB = 200.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir", type=Path, default=None)
    parser.add_argument("--steps", type=int, default=40, help="random-walk steps per instance")
    parser.add_argument("--no-goal-line", action="store_true", help="ReCAP-style observations")
    args = parser.parse_args()
    tasks = [
        *load_suite("robotouille/synchronous", args.data_dir),
        *load_suite("robotouille/asynchronous", args.data_dir),
    ]
    env = RobotouilleEnv(args.data_dir, goal_line=not args.no_goal_line)
    env.reset(tasks[0])  # read the domain once, outside the timings
    resets: list[tuple[float, str]] = []
    steps: list[float] = []
    for task in tasks:
        start = time.perf_counter()
        observation = env.reset(task).observation
        resets.append(((time.perf_counter() - start) * 1e3, task.id))
        rng = random.Random(task.id)
        for _ in range(args.steps):
            action = rng.choice(observation.valid_actions)
            start = time.perf_counter()
            observation = env.step(action).observation
            steps.append((time.perf_counter() - start) * 1e3)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    reset_ms = [ms for ms, _ in resets]
    slowest_ms, slowest = max(resets)
    rows = [
        ("instances", f"{len(tasks)}", ""),
        ("reset median", f"{statistics.median(reset_ms):.2f} ms", ""),
        ("reset max", f"{slowest_ms:.2f} ms ({slowest})", f"< {RESET_GOAL_MS:.0f} ms"),
        ("step median", f"{statistics.median(steps):.3f} ms", f"< {STEP_MEDIAN_GOAL_MS:.0f} ms"),
        ("step max", f"{max(steps):.3f} ms", ""),
        ("steps timed", f"{len(steps)}", ""),
        ("peak memory (RSS)", f"{peak_mb:.0f} MB", f"< {MEMORY_GOAL_MB:.0f} MB"),
    ]
    width = max(len(r[0]) for r in rows)
    for name, value, goal in rows:
        print(f"{name:<{width}}  {value:<40} {goal}")
    ok = (
        slowest_ms < RESET_GOAL_MS
        and statistics.median(steps) < STEP_MEDIAN_GOAL_MS
        and peak_mb < MEMORY_GOAL_MB
    )
    print("all goals met" if ok else "GOAL MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
