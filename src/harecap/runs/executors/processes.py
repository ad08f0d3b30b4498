"""The ``process`` executor: episodes in worker processes, each with its own envs and model.

The driver starts ``min(workers, cores)`` processes (``spawn``: nothing of the driver's state is
inherited) and gives each at most ``ceil(workers / processes)`` episodes at once, played in that
many threads of the process. A worker builds the run's parts from the config itself, so its model
client is its own; a cross-process semaphore with ``model.max_concurrency`` slots, taken around
every request, still bounds the requests in flight of the whole run. Workers write nothing: every
event of an episode is sent to the driver, which appends it to the trajectory as it arrives (so a
killed run leaves the same partial files as the thread executor), and counts each model call
live. A worker that dies ends its running episodes with an ``error`` naming its exit code and is
replaced.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from multiprocessing.process import BaseProcess
from typing import Any

from harecap.config import RunConfig
from harecap.core import Task, Usage
from harecap.errors import HarecapError
from harecap.runs.executors import ComponentFactory, Setup
from harecap.runs.executors.episodes import (
    BoundedModel,
    EnvPool,
    play_one,
    record_error,
    unrecorded,
)
from harecap.runs.results import EpisodeResult
from harecap.trajectory import Event, JsonlRecorder, Recorder

Key = tuple[str, int]
_POLL_S = 0.2


@dataclass(slots=True)
class _Worker:
    process: BaseProcess
    inbox: Any
    """Its job queue: ``(task_id, sample_index)``, or ``None`` to stop one thread."""
    assigned: set[Key] = field(default_factory=set)


@dataclass(slots=True)
class _Open:
    task: Task
    started: float
    recorder: JsonlRecorder | None = None
    write_error: OSError | None = None
    """The file error that stopped its trajectory being written (the episode is an error)."""


class ProcessExecutor:
    """Worker processes that stream each episode's events to the driver."""

    def __init__(self, setup: Setup) -> None:
        assert setup.factory is not None
        self._setup = setup
        self._factory: ComponentFactory = setup.factory
        self._ctx = multiprocessing.get_context("spawn")
        count = min(setup.workers, os.cpu_count() or 1)
        self._threads = math.ceil(setup.workers / count)
        limit = getattr(setup.cfg.model, "max_concurrency", None)
        self._slots = self._ctx.BoundedSemaphore(limit) if limit else None
        self._outbox: Any = self._ctx.Queue()
        self._finished: queue.Queue[EpisodeResult | BaseException] = queue.Queue()
        self._open: dict[Key, _Open] = {}
        self._lock = threading.Lock()
        self._workers = [self._start_worker() for _ in range(count)]
        self._reader = threading.Thread(target=self._read, name="harecap-events", daemon=True)
        self._reader.start()

    # -- the driver's side -------------------------------------------------------------------

    def submit(self, task: Task, sample_index: int) -> None:
        key = (task.id, sample_index)
        with self._lock:
            worker = min(self._workers, key=lambda w: len(w.assigned))
            worker.assigned.add(key)
            self._open[key] = _Open(task=task, started=time.monotonic())
        worker.inbox.put(key)

    def wait(self) -> list[EpisodeResult]:
        while True:
            try:
                first = self._finished.get(timeout=_POLL_S)
            except queue.Empty:
                self._check_workers()
                continue
            got = [first]
            while True:
                try:
                    got.append(self._finished.get_nowait())
                except queue.Empty:
                    break
            for item in got:
                if isinstance(item, BaseException):
                    raise item
            return [item for item in got if isinstance(item, EpisodeResult)]

    def close(self, *, cancel: bool = False) -> None:
        if not cancel:
            for worker in self._workers:
                for _ in range(self._threads):
                    worker.inbox.put(None)
            for worker in self._workers:
                worker.process.join(timeout=60)
        for worker in self._workers:
            if worker.process.is_alive():
                worker.process.terminate()
                worker.process.join(timeout=10)
        self._outbox.put(None)
        self._reader.join(timeout=10)
        with self._lock:
            for still in self._open.values():  # partial files, redone on resume
                if still.recorder is not None:
                    still.recorder.close()
            self._open.clear()

    def _start_worker(self) -> _Worker:
        inbox = self._ctx.Queue()
        process = self._ctx.Process(
            target=_worker_main,
            args=(self._setup.cfg, self._factory, inbox, self._outbox, self._threads, self._slots),
            name="harecap-worker",
            daemon=True,
        )
        process.start()
        return _Worker(process=process, inbox=inbox)

    def _read(self) -> None:
        """Take the workers' messages: write events, count calls, hand over finished episodes."""
        while (message := self._outbox.get()) is not None:
            kind = message[0]
            if kind == "call":
                self._setup.meter.add_call(message[1])
            elif kind == "event":
                self._write(message[1], message[2])
            elif kind == "done":
                self._done(message[1], message[2])
            else:  # "fatal": a worker could not start or lost a thread
                self._finished.put(message[1])

    def _write(self, key: Key, event: Event) -> None:
        with self._lock:
            episode = self._open.get(key)
            if episode is None or episode.write_error is not None:  # dead worker, or no file
                return
            try:
                if episode.recorder is None:
                    episode.recorder = self._setup.run_dir.recorder(*key)
                episode.recorder.record(event)
            except OSError as e:  # the episode boundary: its row says so, the run goes on
                episode.write_error = e

    def _done(self, key: Key, result: EpisodeResult) -> None:
        with self._lock:
            episode = self._open.pop(key, None)
            for worker in self._workers:
                worker.assigned.discard(key)
        if episode is None:
            return
        path = self._setup.run_dir.episode_path(*key)
        try:
            if episode.recorder is not None:
                episode.recorder.close()
        except OSError as e:
            episode.write_error = episode.write_error or e
        if episode.write_error is not None:
            result = unrecorded(episode.task, key[1], episode.write_error, path)
        file = self._setup.run_dir.relative(path)
        self._finished.put(result.model_copy(update={"episode_file": file}))

    def _check_workers(self) -> None:
        """End the episodes of a worker that died with an error, and start a replacement."""
        for index, worker in enumerate(self._workers):
            if worker.process.is_alive():
                continue
            code = worker.process.exitcode
            with self._lock:
                lost = sorted(worker.assigned)
                worker.assigned.clear()
                episodes = [(key, self._open.pop(key)) for key in lost if key in self._open]
                self._workers[index] = self._start_worker()
            for (task_id, k), episode in episodes:
                recorder = episode.recorder or self._setup.run_dir.recorder(task_id, k)
                result = record_error(
                    recorder,
                    episode.task,
                    k,
                    self._setup.components.header,
                    f"WorkerDied: the worker process playing it died (exit code {code})",
                    episode.started,
                )
                recorder.close()
                file = self._setup.run_dir.relative(recorder.path)
                self._finished.put(result.model_copy(update={"episode_file": file}))


# -- the worker's side -------------------------------------------------------------------------


class _Forwarder(Recorder):
    """Keeps an episode's events (the agent and the error boundary read them), sends each on."""

    def __init__(self, outbox: Any, key: Key) -> None:
        super().__init__()
        self._outbox = outbox
        self._key = key

    def record(self, event: Event) -> None:
        super().record(event)
        self._outbox.put(("event", self._key, event))


@dataclass(frozen=True, slots=True)
class _CallForwarder:
    outbox: Any

    def add_call(self, usage: Usage) -> None:
        self.outbox.put(("call", usage))


def _worker_main(
    cfg: RunConfig,
    factory: ComponentFactory,
    inbox: Any,
    outbox: Any,
    threads: int,
    slots: Any,
) -> None:
    """A worker process: build the parts, then play jobs from ``inbox`` in ``threads`` threads."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle
    _end_with_driver()
    try:
        components = factory(cfg)
    except Exception as e:  # the driver raises it: a worker that cannot start is a run error
        outbox.put(("fatal", _picklable(e)))
        return
    if slots is not None:
        components = replace(components, model=BoundedModel(components.model, slots))
    tasks = {task.id: task for task in components.tasks}
    envs = EnvPool(components.make_env)
    meter = _CallForwarder(outbox)

    def serve() -> None:
        try:
            while (job := inbox.get()) is not None:
                task_id, k = job
                recorder = _Forwarder(outbox, (task_id, k))
                result = play_one(
                    components, envs, cfg, tasks[task_id], k, recorder=recorder, meter=meter
                )
                outbox.put(("done", (task_id, k), result))
        except Exception as e:  # outside the episode boundary: the run cannot go on
            outbox.put(("fatal", _picklable(e)))

    pool = [threading.Thread(target=serve, name=f"harecap-episode-{i}") for i in range(threads)]
    for thread in pool:
        thread.start()
    for thread in pool:
        thread.join()
    envs.close()
    _close(components.model)


def _end_with_driver() -> None:
    """End this worker as soon as the driver process is gone.

    A driver killed by a signal (SIGTERM, SIGKILL) or leaving through ``os._exit`` cannot stop
    its workers; without this they would wait on their job queues for ever.
    """
    driver = multiprocessing.parent_process()
    if driver is None:
        return

    def watch() -> None:
        driver.join()
        os._exit(1)

    threading.Thread(target=watch, name="harecap-driver-watch", daemon=True).start()


def _picklable(error: Exception) -> BaseException:
    return (
        error
        if isinstance(error, HarecapError)
        else HarecapError(f"{type(error).__name__}: {error}")
    )


def _close(model: object) -> None:
    close: Callable[[], None] | None = getattr(model, "close", None)
    if callable(close):
        close()
