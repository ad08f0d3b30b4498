"""Harness overhead per episode, and parallel wall time against the ideal, for ``run_suite``.

    .venv/bin/python benchmarks/harness_bench.py
    .venv/bin/python benchmarks/harness_bench.py --latency-ms 20 --episodes 128 --workers 1 8 32
    .venv/bin/python benchmarks/harness_bench.py --server     # through HTTP to the local server
    .venv/bin/python benchmarks/harness_bench.py --sim --robotouille-data DIR   # real parts

Part 1 plays episodes with a zero-latency model through the whole runner (run directory,
trajectory files, results rows, manifest) and reports the time per episode and per step: that
is the harness's own cost, since the model takes no time.

Part 2 gives the model a fixed latency and plays the same suite with 1, 8 and 32 workers. The
ideal wall time is ``calls x latency / workers`` (every worker always waiting on the model);
the ratio ``wall / ideal`` is 1.0 for a harness that adds nothing. With ``--server`` the model is
the real OpenAI-compatible client talking to the local test server, which sleeps for the
latency before each answer; the server runs in the benchmark's own process, so at 32 workers
client, server and harness share one interpreter lock and the measured call time grows.

The second ratio divides by the ideal computed from the latency the model really showed (sleep
overshoot and HTTP included), which isolates the harness from the model's own jitter.

Part 3 (``--sim``) plays ReCAP on the demo's Robotouille tasks with the simulated LLM at a fixed
latency, through the real composition root. Episodes differ in length there, so the ideal is the
schedule the runner uses (episodes started in order as workers free up) with zero overhead. On 2
cores the simulator's and the agent's own CPU time per call is part of what it measures.
"""

from __future__ import annotations

import argparse
import dataclasses
import heapq
import json
import math
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from harecap.config import RunConfig, config_from_data
from harecap.core import CallContext, ChatModel, Completion, Message, Task
from harecap.experiments.demo import DEMO_CONFIGS
from harecap.runs.components import Components
from harecap.runs.compose import build_components
from harecap.runs.episode import RunHeader, episode_id
from harecap.runs.layout import RunDir
from harecap.runs.runner import run_suite
from harecap.testing import WALK_IDS, StepAgent, WalkEnv, WalkModel, walk_tasks
from harecap.trajectory import Recorder

CFG: RunConfig = config_from_data(
    {
        "env": {"kind": "robotouille"},
        "suite": {"name": "robotouille/walk"},
        "model": {"kind": "scripted"},
        "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
        "grounder": {"kind": "exact"},
    }
)


def components(tasks: list[Task], model: ChatModel) -> Components:
    def make_agent(m: ChatModel, recorder: Recorder, task: Task, k: int) -> StepAgent:
        return StepAgent(m, recorder, episode_id=episode_id(task.id, k), sample_index=k)

    return Components(
        tasks=tasks,
        model=model,
        make_env=WalkEnv,
        make_agent=make_agent,
        header=RunHeader(method="recap", model=model.name, id_syntax=WALK_IDS),
    )


def play(tasks: list[Task], model: ChatModel, workers: int) -> float:
    """Wall seconds of one fresh run of ``tasks``."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        results = run_suite(
            CFG, RunDir(Path(tmp)), components=components(tasks, model), workers=workers,
            command=["harness_bench"],
        )  # fmt: skip
        wall = time.perf_counter() - start
    if not all(r.success for r in results):
        raise SystemExit("benchmark episodes should all succeed; the doubles are broken")
    return wall


def overhead(episodes: int, steps: int) -> None:
    tasks = walk_tasks(episodes, target=steps, max_steps=steps)
    play(tasks[:4], WalkModel(), 1)  # warm up imports and the file system
    wall = min(play(tasks, WalkModel(), 1) for _ in range(3))
    per_episode = wall / episodes
    print(f"harness overhead (model time 0, 1 worker, {episodes} episodes x {steps} steps):")
    print(f"  per episode {1e3 * per_episode:.2f} ms, per step (one call + one env step) "
          f"{1e3 * per_episode / steps:.3f} ms")  # fmt: skip


class _ServerModel:
    """The real client against the local server (imported lazily: only with --server)."""

    def __init__(self, latency_s: float) -> None:
        from harecap.llm import ModelConfig, OpenAICompatModel
        from harecap.llm.testserver import OpenAICompatServer, Step

        reply = Step(content="forward", prompt_tokens=20, completion_tokens=1, delay_s=latency_s)
        self.server = OpenAICompatServer([reply], repeat_last=True, model="bench").start()
        self.model = OpenAICompatModel(
            ModelConfig(base_url=self.server.base_url, model="bench", max_concurrency=64,
                        api_key_env="HARECAP_BENCH_KEY")
        )  # fmt: skip

    @property
    def name(self) -> str:
        return self.model.name

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        return self.model.complete(messages, context=context)

    def close(self) -> None:
        self.model.close()
        self.server.close()


class _Timed:
    """Measures the time the wrapped model spends per call (its real latency, sleep overshoot
    and HTTP included), so the ideal can be computed from what the model really took."""

    def __init__(self, model: ChatModel) -> None:
        self.model = model
        self.seconds = 0.0
        self.calls = 0
        self._lock = threading.Lock()

    @property
    def name(self) -> str:
        return self.model.name

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        start = time.perf_counter()
        completion = self.model.complete(messages, context=context)
        spent = time.perf_counter() - start
        with self._lock:
            self.seconds += spent
            self.calls += 1
        return completion


@contextmanager
def latency_model(latency_s: float, *, server: bool) -> Iterator[ChatModel]:
    if not server:
        yield WalkModel(latency_s=latency_s)
        return
    model = _ServerModel(latency_s)
    try:
        yield model
    finally:
        model.close()


def scaling(episodes: int, steps: int, latency_s: float, workers: list[int], server: bool) -> None:
    tasks = walk_tasks(episodes, target=steps, max_steps=steps)
    where = "real client + local HTTP server" if server else "in-process model double"
    print(f"\nparallel episodes ({episodes} episodes x {steps} calls, {1e3 * latency_s:g} ms per "
          f"call, {where}):")  # fmt: skip
    print(
        f"  {'workers':>7}  {'wall s':>8}  {'ideal s':>8}  {'wall/ideal':>10}  "
        f"{'measured call ms':>16}  {'wall/ideal(measured)':>20}"
    )
    rows = []
    for n in workers:
        with latency_model(latency_s, server=server) as inner:
            model = _Timed(inner)
            wall = play(tasks, model, n)
        # Episodes are sequential chains of `steps` calls: with n workers the ideal is
        # ceil(episodes / n) episode lengths.
        rounds = steps * math.ceil(episodes / n)
        ideal = latency_s * rounds
        measured = model.seconds / model.calls
        row = {
            "workers": n,
            "wall_s": wall,
            "ideal_s": ideal,
            "ratio": wall / ideal,
            "measured_call_s": measured,
            "ratio_measured": wall / (measured * rounds),
        }
        rows.append(row)
        print(
            f"  {n:>7}  {wall:>8.3f}  {ideal:>8.3f}  {wall / ideal:>10.3f}  "
            f"{1e3 * measured:>16.2f}  {row['ratio_measured']:>20.3f}"
        )
    print(json.dumps({"scaling": rows}))


def fifo_ideal(lengths: Sequence[float], workers: int) -> float:
    """Wall time of episodes of these model-time lengths started in order on ``workers`` slots,
    each as soon as a slot is free, with no overhead at all (the runner's schedule)."""
    free = [0.0] * workers
    for length in lengths:
        start = heapq.heappop(free)
        heapq.heappush(free, start + length)
    return max(free)


def sim_scaling(
    episodes: int, latency_s: float, workers: list[int], robotouille_data: Path | None
) -> None:
    """The real composition (ReCAP agent, Robotouille, the simulated LLM at a fixed latency)."""
    data = dict(DEMO_CONFIGS["robotouille"])
    data["model"] = {**data["model"], "latency_s": latency_s, "tokenizer": "none"}
    data["suite"] = {**data["suite"], "limit": episodes}
    if robotouille_data is not None:
        data["env"] = {**data["env"], "data_dir": str(robotouille_data)}
    cfg = config_from_data(data)
    print(f"\nsimulated LLM, ReCAP on Robotouille ({episodes} episodes, {1e3 * latency_s:g} ms "
          "per call on top of the simulator's own time):")  # fmt: skip
    print(f"  {'workers':>7}  {'calls':>6}  {'wall s':>8}  {'ideal s':>8}  {'wall/ideal':>10}  "
          f"{'measured call ms':>16}  {'wall/ideal(measured)':>20}")  # fmt: skip
    rows = []
    for n in workers:
        parts = build_components(cfg)
        model = _Timed(parts.model)
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            results = run_suite(
                cfg, RunDir(Path(tmp)), components=dataclasses.replace(parts, model=model),
                workers=n, command=["harness_bench"],
            )  # fmt: skip
            wall = time.perf_counter() - start
        calls = [r.n_calls for r in results]
        measured = model.seconds / model.calls
        ideal = fifo_ideal([c * latency_s for c in calls], n)
        ideal_measured = fifo_ideal([c * measured for c in calls], n)
        rows.append(
            {
                "workers": n,
                "calls": sum(calls),
                "wall_s": wall,
                "ideal_s": ideal,
                "measured_call_s": measured,
                "ratio_measured": wall / ideal_measured,
            }
        )
        print(f"  {n:>7}  {sum(calls):>6}  {wall:>8.3f}  {ideal:>8.3f}  {wall / ideal:>10.3f}  "
              f"{1e3 * measured:>16.2f}  {wall / ideal_measured:>20.3f}")  # fmt: skip
    print(json.dumps({"sim_scaling": rows}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--steps", type=int, default=5, help="calls (and steps) per episode")
    parser.add_argument("--latency-ms", type=float, default=50.0)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 8, 32])
    parser.add_argument("--server", action="store_true", help="real client, local HTTP server")
    parser.add_argument(
        "--sim", action="store_true", help="also: ReCAP on Robotouille with the simulated LLM"
    )
    parser.add_argument("--sim-episodes", type=int, default=12)
    parser.add_argument("--robotouille-data", type=Path, default=None)
    args = parser.parse_args()
    overhead(args.episodes, args.steps)
    scaling(args.episodes, args.steps, args.latency_ms / 1e3, args.workers, args.server)
    if args.sim:
        sim_scaling(args.sim_episodes, args.latency_ms / 1e3, args.workers, args.robotouille_data)


if __name__ == "__main__":
    main()
