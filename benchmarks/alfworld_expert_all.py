"""Replay the expert on every game of an ALFWorld split and print the tally.

    .venv/bin/python benchmarks/alfworld_expert_all.py --data-dir ../shared/data/alfworld

For each game: the expert's walkthrough (stored, else fast-downward's plan from the start),
replayed through ``AlfworldEnv`` in the normalized dialect; the game counts as won when the
engine reports ``won`` after the last command. Every valid action seen on the way is also
checked against ``ALFWORLD_IDS`` (each slot of each command is one ``<class> <n>`` id, and the
pattern finds exactly those). Takes about 10 minutes for the 134 evaluation games on 2 cores.
"""

from __future__ import annotations

import argparse
import collections
import json
import re
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from harecap.envs.alfworld import ALFWORLD_IDS, AlfworldEnv, load_suite, walkthrough
from harecap.envs.alfworld.dialect import command_ids

_ID = re.compile(r"[a-z]+ \d+")


@dataclass(frozen=True, slots=True)
class Row:
    id: str
    task_type: str
    won: bool
    plan_steps: int
    invalid_actions: int
    id_problems: list[str]
    plan_s: float
    total_s: float


def id_problems(actions: tuple[str, ...]) -> list[str]:
    """Valid actions whose ids ALFWORLD_IDS would read wrongly, with the reason."""
    problems = []
    for action in actions:
        slots = command_ids(action)
        if slots is None:
            problems.append(f"{action!r}: unknown command form")
            continue
        found = [" ".join(m) for m in re.findall(ALFWORLD_IDS.pattern, action)]
        if not all(_ID.fullmatch(s) for s in slots) or found != list(slots):
            problems.append(f"{action!r}: slots {list(slots)} but the pattern finds {found}")
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-dir", type=Path, default=None)
    parser.add_argument("--split", default="eval_out_of_distribution")
    parser.add_argument("--dialect", choices=["put", "move"], default="put")
    parser.add_argument("--limit", type=int, default=0, help="only the first N games")
    parser.add_argument("--out", type=Path, default=None, help="write per-game rows as JSON")
    args = parser.parse_args()

    tasks = load_suite(args.split, args.data_dir)
    if args.limit:
        tasks = tasks[: args.limit]
    rows: list[Row] = []
    classes: collections.Counter[str] = collections.Counter()
    start = time.perf_counter()
    with AlfworldEnv(args.data_dir, dialect=args.dialect) as env:
        for i, task in enumerate(tasks, 1):
            t0 = time.perf_counter()
            plan = walkthrough(task, args.data_dir, dialect=args.dialect, env=env)
            t_plan = time.perf_counter() - t0
            result = env.reset(task)
            seen = set(result.observation.valid_actions)
            won, invalid = False, 0
            for action in plan:
                step = env.step(action)
                seen.update(step.observation.valid_actions)
                invalid += not step.info["valid_action"]
                won = step.info["success"]
                if step.terminated:
                    break
            problems = id_problems(tuple(sorted(seen)))
            for action in seen:
                classes.update(m[0] for m in re.findall(ALFWORLD_IDS.pattern, action))
            row = Row(
                id=task.id,
                task_type=str(task.meta["task_type"]),
                won=bool(won),
                plan_steps=len(plan),
                invalid_actions=invalid,
                id_problems=problems,
                plan_s=round(t_plan, 2),
                total_s=round(time.perf_counter() - t0, 2),
            )
            rows.append(row)
            mark = "won " if won and not problems else "FAIL"
            print(
                f"[{i:3}/{len(tasks)}] {mark} {row.plan_steps:2} steps "
                f"{row.total_s:5.1f}s {task.id}",
                flush=True,
            )
            for problem in problems:
                print(f"    id problem: {problem}", flush=True)

    elapsed = time.perf_counter() - start
    by_type: dict[str, list[int]] = collections.defaultdict(lambda: [0, 0])
    for row in rows:
        by_type[row.task_type][0] += row.won
        by_type[row.task_type][1] += 1
    wins = sum(row.won for row in rows)
    print(f"\nexpert won {wins}/{len(rows)} games of {args.split} in {elapsed:.0f} s")
    for task_type, (w, n) in sorted(by_type.items()):
        print(f"  {task_type:34} {w:3}/{n}")
    n_problems = sum(len(row.id_problems) for row in rows)
    print(
        f"id syntax: {n_problems} problems over {len(classes)} classes: "
        f"{', '.join(sorted(classes))}"
    )
    plan_s = sorted(row.plan_s for row in rows)
    print(f"planning: median {plan_s[len(plan_s) // 2]:.1f} s, max {plan_s[-1]:.1f} s")
    if args.out:
        args.out.write_text(json.dumps([asdict(r) for r in rows], indent=1), encoding="utf-8")
    return 0 if wins == len(rows) and n_problems == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
