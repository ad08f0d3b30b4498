"""The three executors keep the runner's semantics: same results, resume, caps, errors.

Ray tests start a local Ray cluster with 2 CPUs; they skip when the ``ray`` extra is missing.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from harecap.config import RunConfig, config_from_data
from harecap.runs.layout import RunDir
from harecap.runs.results import EpisodeResult
from harecap.runs.runner import run_suite
from harecap.testing import EXPLODING_TASK, walk_components
from harecap.trajectory import Action, EpisodeEnd, EpisodeStart, iter_events, read_episodes

EXECUTORS = ["thread", "process", pytest.param("ray", marks=pytest.mark.ray)]
RAY_MISSING = "the ray extra is not installed: pip install 'harecap[ray]'"


@pytest.fixture(scope="module")
def ray_cluster() -> Iterator[None]:
    """A local Ray cluster with 2 CPUs for this module's ray tests."""
    if importlib.util.find_spec("ray") is None:
        pytest.skip(RAY_MISSING)
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.fixture
def executor(request: pytest.FixtureRequest) -> str:
    kind = str(request.param)
    if kind == "ray":
        request.getfixturevalue("ray_cluster")
    return kind


def walk_cfg(**sections: Any) -> RunConfig:
    data: dict[str, Any] = {
        "method": "recap",
        "env": {"kind": "robotouille"},
        "suite": {"name": "robotouille/walk", "limit": 6},
        "model": {"kind": "scripted", "model": "walk-model"},
        "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
        "grounder": {"kind": "exact"},
    }
    data.update(sections)
    return config_from_data(data)


def table(
    results: list[EpisodeResult], *, exclude: frozenset[str] = frozenset()
) -> list[tuple[object, ...]]:
    """The results table without wall times (they differ from run to run) and ``exclude``."""
    return [tuple(r.model_dump(exclude={"wall_s", *exclude}).values()) for r in results]


def assert_one_whole_episode_per_row(run_dir: RunDir) -> None:
    rows = run_dir.results_path.read_text().splitlines()
    for row in run_dir.read_results().values():
        if row.status == "not_run":
            continue
        events = list(iter_events(run_dir.root / row.episode_file))
        assert sum(isinstance(e, EpisodeStart) for e in events) == 1, row.task_id
        assert isinstance(events[-1], EpisodeEnd), row.task_id
        assert sum(isinstance(e, EpisodeEnd) for e in events) == 1, row.task_id
    assert len(rows) == len({(r.task_id, r.sample_index, r.status) for r in map(
        EpisodeResult.model_validate_json, rows)})  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("executor", EXECUTORS, indirect=True)
def test_every_executor_resumes_caps_and_records_errors_as_threads_do(
    tmp_path: Path, executor: str
) -> None:
    reference = run_suite(walk_cfg(), RunDir(tmp_path / "ref"), factory=walk_components)
    run_dir = RunDir(tmp_path / executor)
    capped = walk_cfg(executor=executor, limits={"run_max_calls": 7})
    first = run_suite(capped, run_dir, factory=walk_components, workers=1)
    # walk/0, walk/1, walk/2 take 3 calls each: the cap (7) is passed during walk/2.
    assert [r.status for r in first] == ["done"] * 3 + ["not_run"] * 3
    again = run_suite(walk_cfg(executor=executor), run_dir, factory=walk_components, workers=3)
    assert table(again) == table(reference)
    assert [r.status for r in again] == ["done"] * 3 + ["error"] + ["done"] * 2
    exploded = again[3]
    assert exploded.task_id == EXPLODING_TASK
    assert exploded.error == "RuntimeError: the walk env exploded at step 2"
    assert all(r.episode_file == f"episodes/walk__{i}.jsonl" for i, r in enumerate(again))
    assert_one_whole_episode_per_row(run_dir)
    assert len(read_episodes([run_dir.root])) == 6


# -- the same 8 ALFWorld games, 1 worker and 8 ----------------------------------------------


@pytest.fixture(scope="module")
def fast_server() -> Iterator[str]:
    """harecap's simulated LLM behind the local OpenAI-compatible server: instant replies."""
    from harecap.llm.testserver import OpenAICompatServer
    from harecap.sim import SimConfig, make_sim

    model = make_sim(SimConfig(seed=3))
    with OpenAICompatServer(responder=model.responder, model=model.name) as server:
        yield server.base_url


@pytest.fixture(scope="module")
def eight_games(alfworld_data: Path) -> list[str]:
    from harecap.envs.alfworld import load_suite

    tasks = load_suite("alfworld/eval_out_of_distribution", alfworld_data)
    smallest = sorted(tasks, key=lambda t: (alfworld_data / str(t.meta["game"])).stat().st_size)
    return sorted(t.id for t in smallest[:8])


def alfworld_cfg(base_url: str, data: Path, games: list[str], **more: Any) -> RunConfig:
    return config_from_data(
        {
            "env": {"kind": "alfworld", "data_dir": str(data)},
            "suite": {"name": "alfworld/eval_out_of_distribution", "tasks": games,
                      "max_steps": 8},
            "model": {"kind": "openai", "base_url": base_url, "model": "sim", "tokenizer": "none",
                      "api_key_env": "HARECAP_NO_KEY", "cache": False},
            "agent": {"kind": "react", "prompt_pack": "alfworld"},
            **more,
        }
    )  # fmt: skip


def played(run_dir: RunDir) -> dict[str, tuple[object, ...]]:
    """Per episode: its actions and its termination."""
    return {
        e.start.episode_id: (
            tuple(a.action for a in e.of_kind(Action)),
            e.end.termination if e.end else None,
        )
        for e in read_episodes([run_dir.root])
    }


@pytest.fixture(scope="module")
def one_worker(
    tmp_path_factory: pytest.TempPathFactory, fast_server: str, alfworld_data: Path,
    eight_games: list[str],
) -> tuple[list[EpisodeResult], dict[str, tuple[object, ...]]]:  # fmt: skip
    run_dir = RunDir(tmp_path_factory.mktemp("one") / "run")
    cfg = alfworld_cfg(fast_server, alfworld_data, eight_games, executor="thread")
    results = run_suite(cfg, run_dir, workers=1)
    return results, played(run_dir)


@pytest.mark.slow
@pytest.mark.parametrize("executor", EXECUTORS, indirect=True)
def test_eight_workers_play_the_same_alfworld_episodes_as_one(
    tmp_path: Path,
    executor: str,
    fast_server: str,
    alfworld_data: Path,
    eight_games: list[str],
    one_worker: tuple[list[EpisodeResult], dict[str, tuple[object, ...]]],
) -> None:
    results, episodes = one_worker
    assert len(results) == 8
    assert all(r.status == "done" for r in results)
    assert any(actions for actions, _ in episodes.values())
    run_dir = RunDir(tmp_path / "run")
    cfg = alfworld_cfg(fast_server, alfworld_data, eight_games, executor=executor)
    eight = run_suite(cfg, run_dir, workers=8)
    assert played(run_dir) == episodes
    # The served sim reports cached tokens as a prefix-caching server does, from the requests it
    # served last: how many it finds cached depends on the order concurrent requests arrive in.
    assert all(r.cached_tokens is not None for r in eight)
    timing = frozenset({"cached_tokens"})
    assert table(eight, exclude=timing) == table(results, exclude=timing)


# -- Ray: a worker killed mid-run ---------------------------------------------------------


def _actor_pids() -> list[int]:
    """The Ray actors playing episodes (Ray names their processes ``ray::EpisodeWorker...``)."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            cmdline = (proc / "cmdline").read_bytes()
        except OSError:
            continue
        if proc.name.isdigit() and cmdline.startswith(b"ray::EpisodeWorker"):
            pids.append(int(proc.name))
    return pids


@pytest.mark.slow
def test_a_ray_worker_killed_mid_run_loses_and_duplicates_nothing(
    tmp_path: Path, ray_cluster: None
) -> None:
    run_dir = RunDir(tmp_path / "run")
    cfg = walk_cfg(
        executor="ray",
        suite={"name": "robotouille/walk", "limit": 12, "exclude": [EXPLODING_TASK]},
        model={"kind": "sim", "latency_s": 0.15},
    )
    killed: list[int] = []

    def kill_one_when_two_finished() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            rows = run_dir.read_results() if run_dir.results_path.exists() else {}
            pids = _actor_pids()
            if len(rows) >= 2 and pids:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one_when_two_finished)
    killer.start()
    results = run_suite(cfg, run_dir, factory=walk_components, workers=4)
    killer.join()
    assert killed, "no Ray actor was found to kill"
    assert len(results) == 11
    assert [r.status for r in results] == ["done"] * 11
    assert all(r.success for r in results)
    assert len(run_dir.results_path.read_text().splitlines()) == 11
    assert_one_whole_episode_per_row(run_dir)


# -- Ctrl-C with worker processes -------------------------------------------------------------

INTERRUPTED_RUN = r"""
import signal
import sys
from pathlib import Path

# As a terminal starts it: a process started from a test run may inherit SIGINT blocked or
# ignored, and then Ctrl-C never reaches the run.
signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
signal.signal(signal.SIGINT, signal.default_int_handler)
from harecap.config import config_from_data
from harecap.testing import walk_components
from harecap.runs.layout import RunDir
from harecap.runs.runner import run_suite

cfg = config_from_data({
    "method": "recap", "env": {"kind": "robotouille"},
    "suite": {"name": "robotouille/walk", "limit": 8, "exclude": ["walk/3"]},
    # 1 s a call: the episodes after the first leave seconds for the interrupt to land in.
    "model": {"kind": "sim", "latency_s": 1.0},
    "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"}, "grounder": {"kind": "exact"},
    "executor": "process",
})
try:
    run_suite(cfg, RunDir(Path(sys.argv[1])), factory=walk_components, workers=2)
except KeyboardInterrupt:
    sys.exit(130)
print("DONE", flush=True)
"""


@pytest.mark.slow
def test_ctrl_c_stops_worker_processes_at_once_and_a_resume_finishes_the_run(
    tmp_path: Path,
) -> None:
    import subprocess
    import sys

    run_dir = RunDir(tmp_path / "run")
    proc = subprocess.Popen([sys.executable, "-c", INTERRUPTED_RUN, str(run_dir.root)])
    deadline = time.monotonic() + 120
    while not (run_dir.results_path.exists() and run_dir.read_results()):
        assert proc.poll() is None, "the run ended before it could be interrupted"
        assert time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    inherited = (signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, []))
    assert proc.wait(timeout=30) == 130, f"SIGINT handler and blocked signals here: {inherited}"
    finished = run_dir.read_results()
    assert 1 <= len(finished) < 7
    cfg = walk_cfg(
        executor="process",
        suite={"name": "robotouille/walk", "limit": 8, "exclude": [EXPLODING_TASK]},
        model={"kind": "sim"},  # the interrupted run's, without its latency
    )
    results = run_suite(cfg, run_dir, factory=walk_components, workers=2)
    assert [r.status for r in results] == ["done"] * 7
    assert all(results[i] == row for i, row in enumerate(results) if row.key in finished)
    assert_one_whole_episode_per_row(run_dir)


def _children(pid: int) -> set[int]:
    """The processes whose parent is ``pid`` (read from /proc)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGKILL])
def test_worker_processes_end_when_the_driver_is_killed(tmp_path: Path, how: int) -> None:
    import subprocess
    import sys

    run_dir = RunDir(tmp_path / "run")
    proc = subprocess.Popen([sys.executable, "-c", INTERRUPTED_RUN, str(run_dir.root)])
    deadline = time.monotonic() + 120
    while not (run_dir.results_path.exists() and run_dir.read_results()):
        assert proc.poll() is None, "the run ended before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.05)
    workers = {
        p for p in _children(proc.pid) if "spawn_main" in Path(f"/proc/{p}/cmdline").read_text()
    }
    assert workers, "no worker process was found"
    proc.send_signal(how)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 20
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [p for p in workers if _alive(p)], "worker processes outlived their driver"
