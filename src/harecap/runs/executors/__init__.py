"""How a run's episodes are played: in threads, in worker processes, or on a Ray cluster.

The runner (:mod:`harecap.runs.runner`) is the driver: it decides which episodes to play, when
to stop scheduling (run-level caps), and is the one writer of the run directory's results table.
An :class:`Executor` plays the episodes it is given and hands back their results:

- ``thread`` plays them in threads of the driver, all sharing one model object and writing their
  trajectories as they go;
- ``process`` plays them in worker processes, each with its own envs and model client; every
  event is streamed back to the driver, which writes the trajectory as it arrives;
- ``ray`` plays them in Ray actors, on any node of a cluster; a finished episode comes back
  whole and the driver writes it at once, so a trajectory is never half written.

Every executor plays an episode with :func:`harecap.runs.executors.episodes.play_one`, so
results do not depend on the executor.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from harecap.config import ExecutorKind, RunConfig
from harecap.core import Task
from harecap.errors import ConfigError
from harecap.runs.components import Components
from harecap.runs.layout import RunDir
from harecap.runs.progress import RunMeter
from harecap.runs.results import EpisodeResult

ComponentFactory = Callable[[RunConfig], Components]
"""Builds a run's parts from its config; worker processes and Ray actors call it (so it must be
importable by name: a module-level function such as ``build_components``)."""


class Executor(Protocol):
    """Plays the episodes the driver submits; :meth:`wait` hands back finished ones."""

    def submit(self, task: Task, sample_index: int) -> None:
        """Start playing one episode (the driver keeps at most ``workers`` running)."""
        ...

    def wait(self) -> list[EpisodeResult]:
        """Block until a submitted episode ends; return every result that came since the last call.

        Their trajectories are written; their results rows are not (the driver writes those).
        """
        ...

    def close(self, *, cancel: bool = False) -> None:
        """Stop the workers: after the last episode, or at once with ``cancel`` (Ctrl-C)."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class Setup:
    """What an executor needs to know about its run."""

    cfg: RunConfig
    run_dir: RunDir
    components: Components
    """The driver's parts (the thread executor plays with them; the others build their own)."""
    meter: RunMeter
    workers: int
    """Episodes in flight at most."""
    factory: ComponentFactory | None
    """How workers build their parts; None: only the thread executor can run."""


def executor_kind(cfg: RunConfig, workers: int, *, custom_parts: bool) -> ExecutorKind:
    """The executor of a run: ``cfg.executor``, else the default for its env.

    ALFWorld's engine takes tens of milliseconds of CPU per step and serialises its calls within
    a process, so ALFWorld runs with several workers default to ``process``; Robotouille steps
    take well under a millisecond, so threads (no start-up cost) are its default. A run with
    parts built by the caller and no factory plays in threads.
    """
    if cfg.executor is not None:
        return cfg.executor
    if custom_parts or workers <= 1:
        return "thread"
    return "process" if cfg.env.kind == "alfworld" else "thread"


def open_executor(kind: ExecutorKind, setup: Setup) -> Executor:
    """A started executor of ``kind``.

    Raises:
        ConfigError: ``process`` or ``ray`` without a component factory, or ``ray`` without the
            ``ray`` extra.
    """
    if kind == "thread":
        from harecap.runs.executors.threads import ThreadExecutor

        return ThreadExecutor(setup)
    if setup.factory is None:
        raise ConfigError(
            f"executor {kind!r} builds the run's parts in each worker, so it needs a component "
            "factory (run_suite(..., factory=...)); parts built by the caller play with "
            "executor 'thread'"
        )
    if kind == "process":
        from harecap.runs.executors.processes import ProcessExecutor

        return ProcessExecutor(setup)
    from harecap.runs.executors.cluster import RayExecutor

    return RayExecutor(setup)
