"""What keeps a run's data safe: the run-directory lock, the per-episode error boundary, the
stop on repeated server errors, resume past a torn trajectory."""

from __future__ import annotations

import errno
import json
import os
import socket
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import pytest

from harecap.core import CallContext, Completion, Message
from harecap.errors import LLMError, RunStopped
from harecap.runs.layout import RunDir
from harecap.runs.lock import LOCK_NAME, RunLocked
from harecap.runs.runner import run_suite
from harecap.testing import WalkEnv, WalkModel, walk_components, walk_tasks
from tests.runs.failing_writes import fail_writes
from tests.runs.test_executors import walk_cfg
from tests.runs.test_runner import components, make_cfg


def lock_of(pid: int, host: str | None = None) -> str:
    host = host or socket.gethostname()
    return json.dumps({"pid": pid, "host": host, "started_at": "2026-01-01T00:00:00+00:00"})


def test_a_second_session_on_a_locked_run_dir_is_refused_naming_the_holder(
    tmp_path: Path,
) -> None:
    run_dir = RunDir(tmp_path / "run")
    run_suite(make_cfg(), run_dir, components=components(walk_tasks(2)))
    before = run_dir.results_path.read_bytes()
    with subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"]) as other:
        try:
            (run_dir.root / LOCK_NAME).write_text(lock_of(other.pid))
            with pytest.raises(RunLocked) as refused:
                run_suite(make_cfg(), run_dir, components=components(walk_tasks(3)))
        finally:
            other.kill()
    message = str(refused.value)
    assert f"is being played by process {other.pid} on {socket.gethostname()}" in message
    assert "play into another directory with -o" in message
    assert run_dir.results_path.read_bytes() == before  # the refused session wrote nothing
    assert (run_dir.root / LOCK_NAME).exists()  # and left the holder's lock alone


def test_a_lock_from_another_host_is_refused_and_says_how_to_clear_it(tmp_path: Path) -> None:
    root = tmp_path / "run"
    root.mkdir()
    (root / LOCK_NAME).write_text(lock_of(1, host="elsewhere.example"))
    with pytest.raises(RunLocked, match=r"process 1 on elsewhere\.example .* delete .*run\.lock"):
        run_suite(make_cfg(), RunDir(root), components=components(walk_tasks(1)))


def test_a_stale_lock_of_a_dead_process_is_taken_over(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with subprocess.Popen([sys.executable, "-c", "pass"]) as dead:
        dead.wait()
    root = tmp_path / "run"
    root.mkdir()
    (root / LOCK_NAME).write_text(lock_of(dead.pid))
    results = run_suite(make_cfg(), RunDir(root), components=components(walk_tasks(2)))
    assert [r.status for r in results] == ["done", "done"]
    assert f"taking over the lock of process {dead.pid}" in caplog.text
    assert not (root / LOCK_NAME).exists()  # released at the end


def test_the_lock_is_held_while_episodes_play_and_released_after(tmp_path: Path) -> None:
    root = tmp_path / "run"
    seen: list[dict[str, object]] = []

    def reply(messages: Sequence[Message]) -> str:
        seen.append(json.loads((root / LOCK_NAME).read_text()))
        return "forward"

    run_suite(make_cfg(), RunDir(root), components=components(walk_tasks(1), WalkModel(reply)))
    assert seen
    assert seen[0]["pid"] == os.getpid()
    assert seen[0]["host"] == socket.gethostname()
    assert not (root / LOCK_NAME).exists()


class DownModel(WalkModel):
    """A server that has gone away: every call fails as the client reports it."""

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        raise LLMError("http://127.0.0.1:9/v1: connection failed 3 time(s) (Connection refused)")


def test_repeated_server_errors_stop_the_run_and_close_every_env(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "run")
    envs: list[WalkEnv] = []
    with pytest.raises(RunStopped, match="5 episodes in a row failed") as stopped:
        run_suite(make_cfg(), run_dir, workers=1, components=components(walk_tasks(9), DownModel(),
                                                                        envs=envs))  # fmt: skip
    assert "4 episodes not started" in str(stopped.value)
    assert "--retry-errors" in str(stopped.value)
    rows = run_dir.read_results()
    assert len(rows) == 5
    assert all(r.status == "error" for r in rows.values())
    assert envs
    assert all(env.closed for env in envs)

    again = run_suite(make_cfg(), run_dir, retry_errors=True, components=components(walk_tasks(9)))
    assert [r.status for r in again] == ["done"] * 9


def test_errors_that_are_not_the_servers_do_not_stop_the_run(tmp_path: Path) -> None:
    def broken(messages: Sequence[Message]) -> str:
        raise ValueError("a bug")

    results = run_suite(make_cfg(), RunDir(tmp_path / "run"), workers=1,
                        components=components(walk_tasks(7), WalkModel(broken)))  # fmt: skip
    assert [r.status for r in results] == ["error"] * 7  # recorded, and every one was played


def test_a_file_error_while_recording_stays_within_the_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    denied = OSError(errno.EACCES, "Permission denied")  # of one file: the next one may work
    run_dir = RunDir(tmp_path / "run")

    def refused(path: str, data: bytes) -> bool:  # the trajectory of walk/2, the row of walk/1
        row_of_walk_1 = path.endswith("results.jsonl") and b'"task_id":"walk/1"' in data
        return path.endswith("walk__2.jsonl") or row_of_walk_1

    fail_writes(monkeypatch, denied, to=refused)
    results = run_suite(make_cfg(), run_dir, workers=1, components=components(walk_tasks(4)))
    assert [r.status for r in results] == ["done", "error", "error", "done"]
    assert "results row not written" in (results[1].error or "")
    assert "could not be written" in (results[2].error or "")
    assert set(run_dir.read_results()) == {("walk/0", 0), ("walk/2", 0), ("walk/3", 0)}


def test_a_torn_non_utf8_trajectory_does_not_block_resume(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "run")
    run_suite(make_cfg(), run_dir, components=components(walk_tasks(1)))
    torn = run_dir.episode_path("walk/1")
    torn.write_bytes(b'{"v": 1, "kind": "episode_start", \xff\xfe torn')
    results = run_suite(make_cfg(), run_dir, components=components(walk_tasks(2)))
    assert [r.status for r in results] == ["done", "done"]
    moved = list((run_dir.root / "interrupted").iterdir())
    assert [p.read_bytes() for p in moved] == [b'{"v": 1, "kind": "episode_start", \xff\xfe torn']


@pytest.mark.parametrize("executor", ["thread", "process"])
def test_a_trajectory_that_cannot_be_written_is_an_errored_episode_in_every_executor(
    tmp_path: Path, executor: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    run_dir = RunDir(tmp_path / "run")
    denied = OSError(errno.EACCES, "Permission denied")
    fail_writes(monkeypatch, denied, to=lambda path, _: path.endswith("walk__2.jsonl"))
    cfg = walk_cfg(executor=executor)
    results = run_suite(cfg, run_dir, factory=walk_components, workers=2)
    assert [r.status for r in results] == ["done", "done", "error", "error", "done", "done"]
    assert "could not be written" in (results[2].error or "")
    assert "exploded" in (results[3].error or "")  # the suite's own failing task
