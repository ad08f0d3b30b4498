"""The ``thread`` executor: episodes in threads of the driver, sharing one model object."""

from __future__ import annotations

from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait

from harecap.core import Task
from harecap.runs.executors import Setup
from harecap.runs.executors.episodes import EnvPool, play_one, unrecorded
from harecap.runs.results import EpisodeResult


class ThreadExecutor:
    """At most ``workers`` episodes in threads; each thread keeps one env across its episodes.

    Every episode shares the driver's model object, so ``model.max_concurrency`` bounds the
    requests in flight and the response cache is shared. Trajectories are written as the
    episodes run; model calls reach the run meter as they are made.
    """

    def __init__(self, setup: Setup) -> None:
        self._setup = setup
        self._envs = EnvPool(setup.components.make_env)
        self._pool = ThreadPoolExecutor(setup.workers, thread_name_prefix="harecap-episode")
        self._running: set[Future[EpisodeResult]] = set()

    def submit(self, task: Task, sample_index: int) -> None:
        self._running.add(self._pool.submit(self._play, task, sample_index))

    def wait(self) -> list[EpisodeResult]:
        finished, self._running = wait(self._running, return_when=FIRST_COMPLETED)
        return [future.result() for future in finished]

    def close(self, *, cancel: bool = False) -> None:
        if cancel:  # do not wait for running episodes: their partial files are redone on resume
            self._pool.shutdown(wait=False, cancel_futures=True)
            return
        self._pool.shutdown(wait=True)
        self._envs.close()

    def _play(self, task: Task, sample_index: int) -> EpisodeResult:
        setup = self._setup
        path = setup.run_dir.episode_path(task.id, sample_index)
        try:
            recorder = setup.run_dir.recorder(task.id, sample_index)
        except OSError as e:  # the trajectory cannot even be opened: an errored episode
            return unrecorded(task, sample_index, e, path)
        result = play_one(
            setup.components,
            self._envs,
            setup.cfg,
            task,
            sample_index,
            recorder=recorder,
            meter=setup.meter,
        )
        try:
            recorder.close()
        except OSError as e:  # its last lines may be lost: a resume replays or rebuilds it
            return result.model_copy(
                update={"status": "error", "error": f"closing {path} failed: {e}"}
            )
        return result
