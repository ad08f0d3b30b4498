"""How long the simulated LLM takes to plan each Robotouille evaluation instance.

    HARECAP_SHARED=../shared .venv/bin/python benchmarks/sim_planning.py [--data-dir DIR]

For each of the 200 starting states (both splits, 10 tasks x 10 seeds): the seconds
:func:`harecap.sim.planning.plan_state` takes, whether the optimal search found the plan or
the constructive planner made it, and its length next to the upstream optimal step count. It
prints the slowest instances and the mean, median and largest time, and exits 1 if a state got
no plan or its plan does not reach the goal. Times are of this machine at this moment, so each
is also given as a ratio to an ideal measured in the same run: replaying the plan on the engine
(one engine step per action, no search).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

from harecap.envs.robotouille import apply, is_goal, load_instance, load_suite
from harecap.envs.robotouille.env import parse_task_id
from harecap.envs.robotouille.expert import shortest_plan
from harecap.sim.planning import PLAN_NODES, plan_state


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    shared = Path(os.environ.get("HARECAP_SHARED", "../shared")) / "data" / "robotouille"
    parser.add_argument("--data-dir", type=Path, default=shared, help="Robotouille data")
    parser.add_argument("--show", type=int, default=5, help="slowest instances to print")
    args = parser.parse_args()
    rows: list[tuple[float, str, str, int, float]] = []
    bad = 0
    for split in ("synchronous", "asynchronous"):
        for task in load_suite(f"robotouille/{split}", args.data_dir):
            name, seed = parse_task_id(task)
            state = load_instance(name, seed, args.data_dir).state
            started = time.perf_counter()
            plan = plan_state(state)
            seconds = time.perf_counter() - started
            how = "search" if shortest_plan(state, max_nodes=PLAN_NODES) == plan else "recipe"
            end = state
            started = time.perf_counter()
            for action in plan or ():
                end = apply(end, action)
            replay = max(time.perf_counter() - started, 1e-6)
            if plan is None or not is_goal(end):
                bad += 1
                print(f"NO PLAN: {task.id}")
            rows.append((seconds, task.id, how, len(plan or ()), seconds / replay))
    times = [r[0] for r in rows]
    ratios = [r[4] for r in rows]
    for seconds, task_id, how, length, ratio in sorted(rows, reverse=True)[: args.show]:
        print(f"{seconds:7.3f} s ({ratio:5.1f} x replay)  {how:6}  {length:3} steps  {task_id}")
    made = sum(r[2] == "recipe" for r in rows)
    print(f"{len(rows)} states, {len(rows) - made} planned by the search and {made} by the "
          f"constructive planner; {bad} without a plan; seconds per state: mean "
          f"{statistics.mean(times):.3f}, median {statistics.median(times):.3f}, "
          f"largest {max(times):.3f}; planning / replaying the plan: median "
          f"{statistics.median(ratios):.1f} x, largest {max(ratios):.1f} x")  # fmt: skip
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
