"""Reset and step latency of ``AlfworldEnv``, and its overhead over the bare engine.

    .venv/bin/python benchmarks/alfworld_bench.py                      # the tiny games
    .venv/bin/python benchmarks/alfworld_bench.py --data-dir ../shared/data/alfworld --real 6

The bare engine is what ALFWorld's own text env runs: TextWorld's ``PddlEnv`` with ALFWorld's
object names (``AlfredDemangler``). Both sides play the same games and the same expert
commands, one operation on each side in turn (who goes first alternates from game to game).
Medians are over every game (resets) and every command (steps).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from harecap.core import Task
from harecap.envs.alfworld import AlfworldEnv, load_suite, walkthrough
from harecap.envs.alfworld.dialect import Dialect, detect_dialect, strip_loc_prefix, to_dialect
from harecap.envs.alfworld.games import game_path, read_game_file

Timings = dict[str, list[float]]
Game = tuple[Task, Path, Dialect, list[str]]
INVALID = "think: where is the mug?"


def timed(fn: Callable[[], Any]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


class BareEngine:
    """TextWorld's PddlEnv with ALFWorld's names (what AlfredTWEnv plays), nothing else."""

    def __init__(self) -> None:
        import textworld
        from textworld.envs import PddlEnv

        self.env = PddlEnv(textworld.EnvInfos(won=True, admissible_commands=True))

    def load_and_reset(self, path: Path) -> None:
        from alfworld.agents.utils.misc import Demangler

        self.env.load(str(path))
        demangler = Demangler(game_infos=self.env._entity_infos, shuffle=False)
        for info in self.env._entity_infos.values():
            info.name = demangler.demangle_alfred_name(info.id)
        self.env.reset()


def measure(
    games: list[Game], data_dir: Path | None
) -> tuple[Timings, Timings, list[tuple[str, list[str]]]]:
    """Time each operation on the bare engine and on the adapter, alternately, game by game.

    Also returns the engine's (feedback, admissible commands) after every step.
    """
    samples: list[tuple[str, list[str]]] = []
    bare: Timings = {key: [] for key in KEYS}
    ours: Timings = {key: [] for key in KEYS}
    argv = sys.argv
    engine = BareEngine()
    with AlfworldEnv(data_dir) as env:
        for i, (task, path, native, plan) in enumerate(games):
            sides: list[Side] = [
                (
                    bare,
                    partial(engine.load_and_reset, path),
                    engine.env.reset,
                    engine.env.step,
                    [to_dialect(c, native) for c in plan],
                ),
                (ours, partial(env.reset, task), partial(env.reset, task), env.step, plan),
            ]
            if i % 2:  # who goes first alternates from game to game
                sides.reverse()
            for out, load, _, _, _ in sides:
                out["reset (new game)"].append(timed(load))
            for out, _, reset, _, _ in sides:
                out["reset (same game)"].append(timed(reset))
            for j in range(len(plan)):
                for out, _, _, step, commands in sides:
                    out["step"].append(timed(partial(step, commands[j])))
                state = engine.env.state
                samples.append((state.feedback, list(state["admissible_commands"])))
            for out, _, _, step, _ in sides:
                out["invalid action"].append(timed(partial(step, INVALID)))
    sys.argv = argv  # the bare engine overwrites it on every translation
    return bare, ours, samples


def text_processing_s(samples: list[tuple[str, list[str]]], repeat: int = 200) -> float:
    """Mean time of the adapter's own work on one step's engine output (cleaning, dialect)."""
    env = AlfworldEnv()
    start = time.perf_counter()
    for _ in range(repeat):
        for feedback, admissible in samples:
            env._observe(strip_loc_prefix(feedback), admissible)  # what step() does
    return (time.perf_counter() - start) / (repeat * len(samples))


Side = tuple[Timings, Callable[[], Any], Callable[[], Any], Callable[[str], Any], list[str]]
"""One side of the comparison: its timings, load+reset, reset, step and its commands."""
KEYS = ("reset (new game)", "reset (same game)", "step", "invalid action")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-dir", type=Path, default=None)
    parser.add_argument("--real", type=int, default=0, help="also N evaluation games (spread)")
    args = parser.parse_args()

    tasks = load_suite("alfworld/tiny")
    if args.real:
        evaluation = load_suite("alfworld/eval_out_of_distribution", args.data_dir)
        stride = max(1, len(evaluation) // args.real)
        tasks += evaluation[::stride][: args.real]
    games: list[Game] = []
    with AlfworldEnv(args.data_dir) as env:
        for task in tasks:
            path = game_path(task, args.data_dir)
            native = detect_dialect(read_game_file(path).grammar) or "put"
            games.append((task, path, native, walkthrough(task, args.data_dir, env=env)))
    bare, ours, samples = measure(games, args.data_dir)

    n_real = len(tasks) - 6
    print(f"{len(tasks)} games (6 tiny, {n_real} real), {len(bare['step'])} expert steps; medians")
    print(f"{'operation':20} {'engine ms':>10} {'adapter ms':>11} {'overhead ms':>12}")
    for key in KEYS:
        b = statistics.median(bare[key]) * 1000
        a = statistics.median(ours[key]) * 1000
        print(f"{key:20} {b:10.1f} {a:11.1f} {a - b:+12.1f}")
    us = text_processing_s(samples) * 1e6
    print(f"adapter's own work per step (text clean-up, dialect, lookups): {us:.0f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
