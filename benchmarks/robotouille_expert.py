"""Expert plans for every Robotouille evaluation instance, next to the configured budgets.

Run: ``.venv/bin/python benchmarks/robotouille_expert.py [--data-dir DIR] [--max-nodes N]
[--split synchronous] [--seeds 42,84] [--tasks 7_,8_] [--json OUT]``

For each instance: the plan length, how it was found (``optimal``: A* proved it shortest;
``staged``: the goal's parts one after another; ``w=1.5``: weighted A*; ``= bound``: a fallback
plan as long as the lower bound, so a shortest plan too), the lower bound A*
proved, expansions and seconds, and the upstream ``optimal_steps``. Every plan is replayed on
``RobotouilleEnv`` with exact action strings and must end in success.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from harecap.core import Task
from harecap.envs.robotouille import RobotouilleEnv, load_instance, load_suite, search_plan
from harecap.envs.robotouille.expert import NoPlanError


@dataclasses.dataclass
class Row:
    task: str
    seed: int
    plan: int | None
    how: str
    lower_bound: int | None
    optimal_steps: int
    expanded: int
    seconds: float
    replay_ok: bool


def replay(env: RobotouilleEnv, task: Task, actions: tuple[str, ...]) -> bool:
    env.reset(task)
    done = False
    for action in actions:
        result = env.step(action)
        if not result.info["valid_action"]:
            return False
        done = result.terminated
    return done


def solve(env: RobotouilleEnv, task: Task, data_dir: Path | None, max_nodes: int) -> Row:
    name = str(task.meta["task_name"])
    optimal_steps = int(task.meta["optimal_steps"])
    state = load_instance(name, task.seed, data_dir).state
    start = time.perf_counter()
    try:
        result = search_plan(state, max_nodes=max_nodes)
    except NoPlanError:
        seconds = time.perf_counter() - start
        return Row(name, task.seed, None, "none", None, optimal_steps, 0, seconds, False)
    seconds = time.perf_counter() - start
    if result.weight == 1.0:
        how = "optimal"
    else:
        how = "staged" if result.weight == 0.0 else f"w={result.weight}"
        if result.optimal:
            how += ", = bound"  # as long as the proven lower bound: a shortest plan too
    return Row(
        name,
        task.seed,
        len(result.actions),
        how,
        result.lower_bound,
        optimal_steps,
        result.expanded,
        round(seconds, 2),
        replay(env, task, result.actions),
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir", type=Path, default=None)
    parser.add_argument("--max-nodes", type=int, default=20_000)
    parser.add_argument("--split", choices=["synchronous", "asynchronous"], action="append")
    parser.add_argument("--seeds", default="", help="comma-separated seeds (default: all)")
    parser.add_argument("--tasks", default="", help="comma-separated task-name prefixes")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    args = parser.parse_args()
    seeds = {int(s) for s in args.seeds.split(",") if s}
    prefixes = [p for p in args.tasks.split(",") if p]
    env = RobotouilleEnv(args.data_dir)
    rows: list[Row] = []
    print("| task | seed | plan | how | lower bound | optimal_steps | expanded | s |")
    print("|---|---|---|---|---|---|---|---|")
    for split in args.split or ["synchronous", "asynchronous"]:
        for task in load_suite(f"robotouille/{split}", args.data_dir):
            short = str(task.meta["task_name"]).split("/")[1]
            if seeds and task.seed not in seeds:
                continue
            if prefixes and not any(short.startswith(p) for p in prefixes):
                continue
            row = solve(env, task, args.data_dir, args.max_nodes)
            rows.append(row)
            flag = "" if row.replay_ok else " FAILED"
            print(
                f"| {row.task} | {row.seed} | {row.plan} | {row.how} | {row.lower_bound} | "
                f"{row.optimal_steps} | {row.expanded} | {row.seconds:.1f} |{flag}",
                flush=True,
            )
    if args.json:
        payload = [dataclasses.asdict(r) for r in rows]
        args.json.write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
    optimal = sum(r.how == "optimal" or r.how.endswith("= bound") for r in rows)
    failed = sum(not r.replay_ok for r in rows)
    longer = sum(r.plan is not None and r.plan > r.optimal_steps for r in rows)
    print(
        f"\n{len(rows)} instances: {optimal} proven shortest, {failed} without a valid plan, "
        f"{longer} plans longer than the configured optimal_steps"
    )
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
