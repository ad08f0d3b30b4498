"""What every executor does with one episode: play it inside the run's error boundary.

:func:`play_one` builds the episode's agent and model, plays it with
:func:`harecap.runs.episode.run_episode` and turns anything it raises into an ``error`` ending.
:class:`EnvPool` keeps one env per worker thread. Both run wherever the episode runs: a thread
of the driver, a thread of a worker process or of a Ray actor.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

from harecap.config import RunConfig
from harecap.core import CallContext, ChatModel, Completion, Message, Task, TextEnv
from harecap.llm.wrappers import ModelWrapper
from harecap.runs.components import Components
from harecap.runs.episode import (
    EpisodeModel,
    RunHeader,
    end_event,
    episode_result,
    run_episode,
    start_event,
)
from harecap.runs.progress import CallMeter
from harecap.runs.results import EpisodeResult
from harecap.trajectory import Action, EpisodeEnd, EpisodeStart, Recorder

_log = logging.getLogger(__name__)


def play_one(
    components: Components,
    envs: EnvPool,
    cfg: RunConfig,
    task: Task,
    sample_index: int,
    *,
    recorder: Recorder,
    meter: CallMeter | None,
) -> EpisodeResult:
    """One episode inside the run's error boundary: anything it raises is recorded, not raised.

    The caller owns ``recorder`` (and closes it) and writes the results row.
    """
    started = time.monotonic()
    try:
        model = EpisodeModel(components.model, meter=meter, max_tokens=cfg.limits.max_tokens)
        agent = components.make_agent(model, recorder, task, sample_index)
        return run_episode(
            envs.get(),
            agent,
            task,
            recorder=recorder,
            header=components.header,
            sample_index=sample_index,
        )
    except Exception as e:  # the episode boundary: record, drop the env, go on
        envs.discard()
        try:
            return record_error(recorder, task, sample_index, components.header, e, started)
        except OSError as again:  # the trajectory cannot be written either
            return unrecorded(task, sample_index, again, None, cause=e)


def unrecorded(
    task: Task,
    sample_index: int,
    error: OSError,
    path: Path | None,
    cause: Exception | None = None,
) -> EpisodeResult:
    """The row of an errored episode whose trajectory could not be written."""
    first = f"{type(cause).__name__}: {cause}; then " if cause is not None else ""
    where = f"the trajectory {path}" if path is not None else "its trajectory"
    return EpisodeResult(
        task_id=task.id,
        sample_index=sample_index,
        status="error",
        termination="error",
        error=f"{first}{where} could not be written: {error}",
    )


def record_error(
    recorder: Recorder,
    task: Task,
    sample_index: int,
    header: RunHeader,
    error: BaseException | str,
    started: float,
) -> EpisodeResult:
    """End the episode ``recorder`` holds with termination ``error`` (unless it already ended).

    ``error`` is the exception, or a description when there is none (a worker that died).
    """
    if not any(isinstance(e, EpisodeStart) for e in recorder.events):
        recorder.record(start_event(task, header, sample_index=sample_index, goal=task.goal))
    ended = [e for e in recorder.events if isinstance(e, EpisodeEnd)]
    if ended:  # it failed after its end was written: the episode itself is complete
        return episode_result(ended[-1], recorder)
    steps = sum(isinstance(e, Action) for e in recorder.events)
    exception = error if isinstance(error, BaseException) else None
    end = end_event(
        recorder.events,
        success=False,
        steps=steps,
        termination="error",
        wall_s=time.monotonic() - started,
        error=f"{type(error).__name__}: {error}" if exception else str(error),
        traceback_text="".join(traceback.format_exception(exception)) if exception else None,
    )
    recorder.record(end)
    return episode_result(end, recorder)


class EnvPool:
    """One env per worker thread, reused across that thread's episodes; all closed at the end."""

    def __init__(self, make_env: Callable[[], TextEnv]) -> None:
        self._make_env = make_env
        self._local = threading.local()
        self._lock = threading.Lock()
        self._all: list[TextEnv] = []

    def close(self) -> None:
        """Close every env made so far."""
        with self._lock:
            envs, self._all = self._all, []
        for env in envs:
            env.close()

    def get(self) -> TextEnv:
        env: TextEnv | None = getattr(self._local, "env", None)
        if env is None:
            env = self._make_env()
            self._local.env = env
            with self._lock:
                self._all.append(env)
        return env

    def discard(self) -> None:
        """Forget this thread's env (after an error it may be in a broken state)."""
        env: TextEnv | None = getattr(self._local, "env", None)
        if env is not None:
            self._local.env = None
            with self._lock:
                self._all.remove(env)
            try:
                env.close()
            except Exception as e:  # the episode boundary: a broken env may fail to close too
                _log.warning("closing the env of a failed episode failed: %r", e)


class BoundedModel(ModelWrapper):
    """A model whose calls each hold one slot of ``slots``, a semaphore shared beyond it.

    Worker processes share one cross-process semaphore, so ``model.max_concurrency`` bounds the
    requests in flight of the whole run, not of each worker.
    """

    def __init__(self, model: ChatModel, slots: AbstractContextManager[Any]) -> None:
        super().__init__(model)
        self._slots = slots

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        with self._slots:
            return self.inner.complete(messages, context=context)
