"""The simulated LLM on both benchmarks: success, calls, tokens, tree depth, leaf grounding share.

    .venv/bin/python benchmarks/sim_bench.py --robotouille-dir ../shared/data/robotouille \
        --alfworld-dir ../shared/data/alfworld --seeds 42,84 --alfworld 30

Plays ReCAP (and, with ``--methods``, the ReAct and CoT baselines) with the real agents, demos,
envs and runner against ``harecap.sim`` in-process, and prints one row per benchmark and method.
"Grounding" is the share of model calls that are strict leaf grounding calls (a DOWN or INIT
call answered with one valid action; the paper measured 23.7 %, 29.6 % and 45.7 % with
Qwen3.5-27B on successful ReCAP trajectories). These are a simulator's numbers: they check the
harness and the sim's calibration, and are never a model's results.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from harecap.agents import CotConfig, ReactConfig, RecapConfig, make_agent
from harecap.agents.config import PackName
from harecap.core import Task, TextEnv
from harecap.demos import load_demo
from harecap.envs.alfworld import ALFWORLD_IDS, AlfworldEnv
from harecap.envs.alfworld import load_suite as alfworld_suite
from harecap.envs.robotouille import ROBOTOUILLE_IDS, RobotouilleEnv
from harecap.envs.robotouille import load_suite as robotouille_suite
from harecap.rules.exact import ExactGrounder, NoGrounder
from harecap.runs.episode import RunHeader, run_episode
from harecap.sim import PROFILE_NAMES, SimConfig, SimModel
from harecap.trajectory import EpisodeEnd, LLMCall, NodePush, Recorder


@dataclass(frozen=True)
class Episode:
    task: str
    success: bool
    termination: str
    steps: int
    calls: int
    grounding: int
    tokens: int
    depth: int
    wall_s: float


def play(model: SimModel, env: TextEnv, task: Task, method: str) -> Episode:
    """One episode with the real agent of ``method`` and its demo."""
    pack: PackName = "alfworld"
    if task.env == "robotouille":
        pack = "robotouille_async" if "asynchronous" in task.suite else "robotouille_sync"
    task_type = str(task.meta.get("task_type", "")) or None
    demo = load_demo(pack, task_type, agent="recap" if method == "recap" else "react")
    config: RecapConfig | ReactConfig | CotConfig
    if method == "recap":
        root_fail = "finish" if task.env == "alfworld" else "target_root"
        config = RecapConfig(prompt_pack=pack, root_fail=root_fail)
    elif method == "react":
        config = ReactConfig(prompt_pack=pack)
    else:
        config = CotConfig(prompt_pack=pack)
    grounder = ExactGrounder() if task.env == "robotouille" else NoGrounder()
    recorder = Recorder()
    agent = make_agent(config, model, grounder, recorder=recorder, demo=demo)
    ids = ROBOTOUILLE_IDS if task.env == "robotouille" else ALFWORLD_IDS
    header = RunHeader(method=method, model=model.name, simulated_model=True, id_syntax=ids)
    started = time.perf_counter()
    run_episode(env, agent, task, recorder=recorder, header=header)
    wall = time.perf_counter() - started
    end = recorder.events[-1]
    assert isinstance(end, EpisodeEnd)
    calls = [e for e in recorder.events if isinstance(e, LLMCall)]
    depth = max((e.depth for e in recorder.events if isinstance(e, NodePush)), default=0)
    return Episode(
        task=task.id,
        success=end.success,
        termination=end.termination,
        steps=end.steps,
        calls=len(calls),
        grounding=sum(c.grounding for c in calls),
        tokens=end.usage.prompt_tokens + end.usage.completion_tokens,
        depth=depth,
        wall_s=wall,
    )


def row(name: str, method: str, episodes: Sequence[Episode]) -> str:
    solved = [e for e in episodes if e.success]
    calls = sum(e.calls for e in episodes)
    ground_all = sum(e.grounding for e in episodes) / max(1, calls)
    ground_ok = sum(e.grounding for e in solved) / max(1, sum(e.calls for e in solved))
    mean = statistics.mean
    return (
        f"| {name} | {method} | {len(solved)}/{len(episodes)} "
        f"({len(solved) / max(1, len(episodes)):.0%}) "
        f"| {mean(e.calls for e in episodes):.1f} | {mean(e.tokens for e in episodes):,.0f} "
        f"| {mean(e.steps for e in episodes):.1f} | {mean(e.depth for e in episodes):.1f} "
        f"| {ground_all:.1%} | {ground_ok:.1%} | {mean(e.wall_s for e in episodes):.1f} |"
    )


HEADER = (
    "| benchmark | method | success | calls | tokens | steps | depth | grounding (all) "
    "| grounding (solved) | s/episode |\n|---|---|---|---|---|---|---|---|---|---|"
)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robotouille-dir", type=Path, default=None)
    parser.add_argument("--alfworld-dir", type=Path, default=None)
    parser.add_argument("--seeds", default="42", help="Robotouille layout seeds, e.g. 42,84")
    parser.add_argument("--tasks", default="", help="Robotouille task numbers (default: all 10)")
    parser.add_argument("--alfworld", type=int, default=24, help="ALFWorld games, spread evenly")
    parser.add_argument("--tiny", action="store_true", help="play the tiny ALFWorld games too")
    parser.add_argument("--sim-seed", type=int, default=0)
    parser.add_argument("--profile", default="default", choices=PROFILE_NAMES)
    parser.add_argument(
        "--rate", action="append", default=[], help="replace one rate, e.g. false_finish=0.005"
    )
    parser.add_argument("--methods", default="recap", help="comma list of recap, react, cot")
    parser.add_argument("--verbose", action="store_true", help="print every episode")
    args = parser.parse_args(argv)
    rates = {key: float(value) for key, _, value in (r.partition("=") for r in args.rate)}
    config = SimConfig.model_validate(
        {
            "seed": args.sim_seed,
            "profile": args.profile,
            "rates": rates,
            "robotouille_dir": args.robotouille_dir,
        }
    )
    model = SimModel(config)
    seeds = {int(s) for s in args.seeds.split(",") if s}
    numbers = {int(n) for n in args.tasks.split(",") if n}
    benchmarks: list[tuple[str, list[Task], Callable[[], TextEnv]]] = []
    for split in ("synchronous", "asynchronous"):
        tasks = [
            t
            for t in robotouille_suite(f"robotouille/{split}", args.robotouille_dir)
            if t.seed in seeds
            and (
                not numbers or int(str(t.meta["task_name"]).split("/")[1].split("_")[0]) in numbers
            )
        ]
        benchmarks.append(
            (f"robotouille/{split}", tasks, lambda: RobotouilleEnv(args.robotouille_dir))
        )
    if args.alfworld:
        games = alfworld_suite("alfworld/eval_out_of_distribution", args.alfworld_dir)
        step = max(1, len(games) // args.alfworld)
        picked = games[::step][: args.alfworld]
        benchmarks.append(("alfworld/unseen", picked, lambda: AlfworldEnv(args.alfworld_dir)))
    if args.tiny:
        benchmarks.append(("alfworld/tiny", alfworld_suite("alfworld/tiny"), AlfworldEnv))
    print(
        f"simulated LLM {model.name}, seed {args.sim_seed}"
        + (f", rates {rates}" if rates else "")
        + " (not a model's results)\n"
    )
    print(HEADER)
    for method in args.methods.split(","):
        for name, tasks, make_env in benchmarks:
            env = make_env()
            episodes = []
            for task in tasks:
                episode = play(model, env, task, method)
                episodes.append(episode)
                if args.verbose:
                    print(f"  {method} {episode}", flush=True)
            env.close()
            print(row(name, method, episodes), flush=True)


if __name__ == "__main__":
    main()
