"""The ``ray`` executor: episodes in Ray actors, on one machine or across a cluster.

``ray`` is an optional extra (``pip install 'harecap[ray]'``). The driver joins the cluster at
``ray_address`` (or ``$RAY_ADDRESS``), else starts a local one for the run. It creates one actor
per CPU of the cluster (at most ``workers``); each actor builds the run's parts from the config,
keeps one env per thread and plays up to ``ceil(workers / actors)`` episodes at once in threads.
An episode's events stay in its actor until it ends; the whole episode then comes back to the
driver, which writes its trajectory in one atomic write and its results row, so no half episode
is ever written. An actor that dies is restarted and the episodes it was playing are played again
from their start (up to :data:`RETRIES` times; then the episode is recorded as an error). Each
actor's model client gets an equal share of ``model.max_concurrency``.
"""

from __future__ import annotations

import importlib
import math
import os
import threading
import time
from dataclasses import dataclass, replace
from types import ModuleType
from typing import Any

from harecap.config import RunConfig
from harecap.core import Task
from harecap.errors import ConfigError
from harecap.runs.executors import ComponentFactory, Setup
from harecap.runs.executors.episodes import BoundedModel, EnvPool, play_one, record_error
from harecap.runs.results import EpisodeResult
from harecap.trajectory import Recorder, to_line

INSTALL_HINT = "pip install 'harecap[ray]'"
RETRIES = 2
"""How many times an episode whose actor died is played again before it is an error."""


def import_ray() -> ModuleType:
    """The ``ray`` module, or a ConfigError saying how to install the extra."""
    try:
        return importlib.import_module("ray")
    except ImportError as e:
        raise ConfigError(f"--executor ray needs the ray extra ({e}); {INSTALL_HINT}") from None


class EpisodeWorker:
    """A Ray actor (created by :class:`RayExecutor`): the run's parts, envs kept per thread."""

    def __init__(self, cfg: RunConfig, factory: ComponentFactory, slots: int | None) -> None:
        components = factory(cfg)
        if slots is not None:
            bounded = BoundedModel(components.model, threading.BoundedSemaphore(slots))
            components = replace(components, model=bounded)
        self._cfg = cfg
        self._components = components
        self._tasks = {task.id: task for task in components.tasks}
        self._envs = EnvPool(components.make_env)

    def play(self, task_id: str, sample_index: int) -> tuple[list[str], EpisodeResult]:
        """Play one episode; return its trajectory lines and results row."""
        recorder = Recorder()
        result = play_one(
            self._components,
            self._envs,
            self._cfg,
            self._tasks[task_id],
            sample_index,
            recorder=recorder,
            meter=None,
        )
        return [to_line(event) for event in recorder.events], result

    def pid(self) -> int:
        """The actor's process id (tests kill it)."""
        return os.getpid()


@dataclass(frozen=True, slots=True)
class _Running:
    task: Task
    sample_index: int
    actor: int
    started: float


class RayExecutor:
    """Ray actors that hand back whole episodes."""

    def __init__(self, setup: Setup) -> None:
        assert setup.factory is not None
        ray = import_ray()
        self._ray = ray
        self._setup = setup
        self._owns_cluster = not ray.is_initialized()
        if self._owns_cluster:
            address = setup.cfg.ray_address or os.environ.get("RAY_ADDRESS") or None
            ray.init(address=address, include_dashboard=False, log_to_driver=True)
        cpus = int(ray.cluster_resources().get("CPU", 1))
        count = max(1, min(setup.workers, cpus))
        threads = math.ceil(setup.workers / count)
        limit = getattr(setup.cfg.model, "max_concurrency", None)
        slots = max(1, limit // count) if limit else None
        actor = ray.remote(
            num_cpus=1, max_restarts=-1, max_task_retries=RETRIES, max_concurrency=threads
        )(EpisodeWorker)
        self._actors: list[Any] = [
            actor.remote(setup.cfg, setup.factory, slots) for _ in range(count)
        ]
        self._load = [0] * count
        self._running: dict[Any, _Running] = {}

    def submit(self, task: Task, sample_index: int) -> None:
        index = min(range(len(self._actors)), key=self._load.__getitem__)
        ref = self._actors[index].play.remote(task.id, sample_index)
        self._load[index] += 1
        self._running[ref] = _Running(task, sample_index, index, time.monotonic())

    def wait(self) -> list[EpisodeResult]:
        ready, _ = self._ray.wait(list(self._running), num_returns=1)
        more, _ = self._ray.wait(list(self._running), num_returns=len(self._running), timeout=0)
        return [self._finish(ref) for ref in dict.fromkeys([*ready, *more])]

    def close(self, *, cancel: bool = False) -> None:
        del cancel  # nothing is written before an episode ends: stopping at once is always safe
        for actor in self._actors:
            self._ray.kill(actor)
        self._actors = []
        if self._owns_cluster:
            self._ray.shutdown()

    def actor_pids(self) -> list[int]:
        """The process ids of the actors."""
        return [int(pid) for pid in self._ray.get([a.pid.remote() for a in self._actors])]

    def _finish(self, ref: Any) -> EpisodeResult:
        running = self._running.pop(ref)
        self._load[running.actor] -= 1
        run_dir = self._setup.run_dir
        path = run_dir.episode_path(running.task.id, running.sample_index)
        lines: list[str]
        result: EpisodeResult
        try:
            lines, result = self._ray.get(ref)
        except self._ray.exceptions.RayError as e:  # its actor died RETRIES + 1 times
            recorder = Recorder()
            result = record_error(
                recorder,
                running.task,
                running.sample_index,
                self._setup.components.header,
                f"WorkerDied: the Ray actor playing it died {RETRIES + 1} times ({e})",
                running.started,
            )
            lines = [to_line(event) for event in recorder.events]
        run_dir.write_episode(path, "".join(lines))
        self._setup.meter.add_calls(result.n_calls, result.total_tokens)
        return result.model_copy(update={"episode_file": run_dir.relative(path)})
