"""Expert plans for every Robotouille evaluation instance, next to the configured budgets.

Run: ``.venv/bin/python benchmarks/robotouille_expert.py [--data-dir DIR] [--max-nodes N]
[--split synchronous|asynchronous] [--seeds 42,84] [--json OUT]``

For each instance: the plan length, whether A* proved it shortest (else the fallback's weight
and the proven lower bound), expansions and seconds, and the upstream ``optimal_steps``. Every
plan is replayed on ``RobotouilleEnv`` with exact action strings and must end in success.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from harecap.core import Task
from harecap.envs.robotouille import RobotouilleEnv, load_instance, load_suite, search_plan


def replay(env: RobotouilleEnv, task: Task, actions: tuple[str, ...]) -> bool:
    env.reset(task)
    done = False
    for action in actions:
        result = env.step(action)
        if not result.info["valid_action"]:
            return False
        done = result.terminated
    return done


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir", type=Path, default=None)
    parser.add_argument("--max-nodes", type=int, default=20_000)
    parser.add_argument("--split", choices=["synchronous", "asynchronous"], action="append")
    parser.add_argument("--seeds", default="")
    parser.add_argument("--tasks", default="", help="comma-separated task-name prefixes")
    parser.add_argument("--json", type=Path, default=None, help="write the rows as JSON")
    args = parser.parse_args()
    seeds = {int(s) for s in args.seeds.split(",") if s}
    prefixes = [p for p in args.tasks.split(",") if p]
    env = RobotouilleEnv(args.data_dir)
    rows = []
    print("| task | seed | plan | proven optimal | lower bound | optimal_steps | expanded | s |")
    print("|---|---|---|---|---|---|---|---|")
    for split in args.split or ["synchronous", "asynchronous"]:
        for task in load_suite(f"robotouille/{split}", args.data_dir):
            name = str(task.meta["task_name"])
            if seeds and task.seed not in seeds:
                continue
            if prefixes and not any(name.split("/")[1].startswith(p) for p in prefixes):
                continue
            state = load_instance(name, task.seed, args.data_dir).state
            start = time.perf_counter()
            result = search_plan(state, max_nodes=args.max_nodes)
            seconds = time.perf_counter() - start
            ok = replay(env, task, result.actions)
            row = {
                "task": name,
                "seed": task.seed,
                "plan": len(result.actions),
                "optimal": result.optimal,
                "weight": result.weight,
                "lower_bound": result.lower_bound,
                "optimal_steps": task.meta["optimal_steps"],
                "expanded": result.expanded,
                "seconds": round(seconds, 2),
                "replay_ok": ok,
            }
            rows.append(row)
            proven = "yes" if result.optimal else f"no (w={result.weight})"
            print(
                f"| {name} | {task.seed} | {len(result.actions)} | {proven} | "
                f"{result.lower_bound} | {task.meta['optimal_steps']} | {result.expanded} | "
                f"{seconds:.1f} |" + ("" if ok else " REPLAY FAILED"),
                flush=True,
            )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    n_opt = sum(r["optimal"] for r in rows)
    print(
        f"\n{len(rows)} instances, {n_opt} proven optimal, "
        f"{sum(not r['replay_ok'] for r in rows)} replay failures",
        file=sys.stderr,
    )
    return 0 if all(r["replay_ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
