"""The files of a run folder: no write through a link, whole rows only, a stop on a full disk,
and a damaged results table rebuilt from the trajectories."""

from __future__ import annotations

import errno
import json
import logging
import os
import threading
from pathlib import Path

import pytest

from harecap.errors import LinkRefused, WriteFailed
from harecap.files import append_whole, open_inside, write_atomic
from harecap.llm.cache import ResponseCache
from harecap.runs.layout import RunDir
from harecap.runs.runner import run_suite
from harecap.testing import WalkModel, walk_components, walk_tasks
from harecap.trajectory import JsonlRecorder
from tests.runs.failing_writes import fail_writes
from tests.runs.test_executors import walk_cfg
from tests.runs.test_runner import components, make_cfg

SECRET = b"first line of a file outside the run\nsecond line\n"


@pytest.fixture
def outside(tmp_path: Path) -> Path:
    """A file outside the run folder that a planted link points to."""
    path = tmp_path / "outside.txt"
    path.write_bytes(SECRET)
    return path


def played(tmp_path: Path, n: int = 2) -> RunDir:
    run_dir = RunDir(tmp_path / "run")
    run_suite(make_cfg(), run_dir, components=components(walk_tasks(n)))
    return run_dir


def replace_by_link(path: Path, target: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)
    path.symlink_to(target)


# -- links -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name", ["results.jsonl", "manifest.json", "run.lock", "episodes/walk__1.jsonl"]
)
def test_a_file_of_the_run_that_is_a_link_is_refused_and_not_followed(
    tmp_path: Path, outside: Path, name: str
) -> None:
    run_dir = played(tmp_path)
    replace_by_link(run_dir.root / name, outside)
    with pytest.raises(LinkRefused) as refused:
        run_suite(make_cfg(), run_dir, components=components(walk_tasks(3)))
    message = str(refused.value)
    assert f"{run_dir.root / name} is a symbolic link inside the run directory" in message
    assert "first line" not in message
    assert "\n" not in message
    assert outside.read_bytes() == SECRET
    assert (run_dir.root / name).is_symlink()


@pytest.mark.parametrize("folder", ["episodes", "interrupted", "replaced", "damaged"])
def test_a_folder_of_the_run_that_is_a_link_is_refused(tmp_path: Path, folder: str) -> None:
    run_dir = played(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    if folder == "episodes":
        run_dir.episodes_dir.rename(elsewhere / "episodes")
        target = elsewhere / "episodes"
    else:
        target = elsewhere
    (run_dir.root / folder).symlink_to(target)
    before = sorted(p.name for p in elsewhere.rglob("*"))
    with pytest.raises(LinkRefused, match=f"{run_dir.root / folder} is a symbolic link"):
        run_suite(make_cfg(), run_dir, components=components(walk_tasks(3)), resume=False)
    assert sorted(p.name for p in elsewhere.rglob("*")) == before


def test_an_episode_file_that_becomes_a_link_is_not_written_through(
    tmp_path: Path, outside: Path
) -> None:
    run_dir = RunDir(tmp_path / "run")
    replace_by_link(run_dir.root / "episodes" / "x.jsonl", outside)
    with pytest.raises(OSError, match="symbolic link") as refused:
        run_dir.recorder("x")
    assert refused.value.errno == errno.ELOOP
    assert refused.value.filename == str(run_dir.episode_path("x"))
    assert run_dir.failure is refused.value  # the run stops scheduling
    assert outside.read_bytes() == SECRET


def test_a_recorder_refuses_a_link_on_the_way_from_its_root(tmp_path: Path) -> None:
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "episodes").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(OSError, match="symbolic link") as refused:
        JsonlRecorder(tmp_path / "run" / "episodes" / "x.jsonl", root=tmp_path / "run")
    assert refused.value.errno == errno.ELOOP
    assert list((tmp_path / "elsewhere").iterdir()) == []


def test_an_atomic_write_and_a_cache_entry_replace_a_link_not_its_target(
    tmp_path: Path, outside: Path
) -> None:
    manifest = tmp_path / "manifest.json"
    manifest.symlink_to(outside)
    write_atomic(manifest, "{}\n")
    assert (manifest.is_symlink(), manifest.read_text()) == (False, "{}\n")
    cache = ResponseCache(tmp_path / "cache")
    entry = cache.path("ab" + "0" * 62)
    entry.parent.mkdir(parents=True)
    tmp = entry.with_name(f".{entry.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.symlink_to(outside)  # a link planted where the temporary file goes
    with pytest.raises(OSError, match="symbolic link") as refused:
        write_atomic(entry, "{}")
    assert refused.value.errno == errno.ELOOP
    assert outside.read_bytes() == SECRET


# -- whole rows, and a stop on a full disk ----------------------------------------------------


def test_a_failed_append_leaves_the_file_as_it_was(tmp_path: Path) -> None:
    fd = open_inside(tmp_path, "t.jsonl", os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    try:
        append_whole(fd, b'{"a": 1}\n')
        with pytest.MonkeyPatch.context() as patch:
            full = OSError(errno.ENOSPC, "No space left on device")
            fail_writes(patch, full, to=lambda path, _: True, after_bytes=4)
            with pytest.raises(OSError, match="No space left"):
                append_whole(fd, b'{"b": 2222222}\n')
        append_whole(fd, b'{"c": 3}\n')  # space came back
    finally:
        os.close(fd)
    assert (tmp_path / "t.jsonl").read_bytes() == b'{"a": 1}\n{"c": 3}\n'


def test_a_full_disk_stops_the_run_and_the_resume_finishes_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    run_dir = RunDir(tmp_path / "run")
    full = OSError(errno.ENOSPC, "No space left on device")

    def row_of_walk_2(path: str, data: bytes) -> bool:
        return path.endswith("results.jsonl") and b'"task_id":"walk/2"' in data

    failed = fail_writes(monkeypatch, full, to=row_of_walk_2, after_bytes=30)
    model = WalkModel()
    with pytest.raises(WriteFailed) as stopped, caplog.at_level(logging.WARNING):
        run_suite(make_cfg(), run_dir, workers=1, components=components(walk_tasks(8), model))
    assert stopped.value.exit_code == 3
    assert str(stopped.value).startswith(
        f"stopped: writing {run_dir.results_path} failed (No space left on device); "
        "5 episodes not started."
    )
    assert failed  # the short write happened, then the real error
    assert "was not written (none of it is in the file)" in caplog.text
    assert model.calls == 9  # walk/0..2, three steps each: nothing scheduled after the failure
    lines = run_dir.results_path.read_bytes().split(b"\n")
    assert lines[-1] == b""  # whole rows only
    assert [json.loads(line)["task_id"] for line in lines[:-1]] == ["walk/0", "walk/1"]
    monkeypatch.undo()  # space came back
    again = run_suite(make_cfg(), run_dir, workers=1, components=components(walk_tasks(8), model))
    assert [r.status for r in again] == ["done"] * 8
    assert model.calls == 9 + 15  # walk/2 was rebuilt from its trajectory, not replayed
    assert len(run_dir.read_results()) == 8


@pytest.mark.parametrize("executor", ["thread", "process"])
def test_a_full_disk_while_recording_a_trajectory_stops_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, executor: str
) -> None:
    run_dir = RunDir(tmp_path / "run")
    full = OSError(errno.EFBIG, "File too large")
    fail_writes(monkeypatch, full, to=lambda path, _: path.endswith("walk__1.jsonl"))
    with pytest.raises(WriteFailed, match=f"writing {run_dir.episode_path('walk/1')} failed"):
        run_suite(walk_cfg(executor=executor), run_dir, workers=1, factory=walk_components)
    assert sorted(p.name for p in run_dir.episodes_dir.iterdir()) == [
        "walk__0.jsonl",
        "walk__1.jsonl",
    ]  # and none of the four episodes after it was started


# -- a damaged results table ------------------------------------------------------------------


def damage(run_dir: RunDir, line: int, text: bytes) -> bytes:
    rows = run_dir.results_path.read_bytes().split(b"\n")
    rows[line] = text
    data = b"\n".join(rows)
    run_dir.results_path.write_bytes(data)
    return data


@pytest.mark.parametrize(
    ("bad", "problem"),
    [
        (b'{"task_id": "walk/1", "sta', "line 2 is not JSON"),
        (b'{"task_id": "walk/1", \xff\xfe}', "line 2 is not UTF-8 text"),
        (b'{"task_id": 7, "status": "done"}', "line 2 is not a results row (field 'task_id'"),
        (b"[1e999999]", "line 2 is not a results row (field 'the row'"),
    ],
)
def test_a_damaged_middle_row_is_rebuilt_from_the_trajectories(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, bad: bytes, problem: str
) -> None:
    run_dir = played(tmp_path, 3)
    healthy = run_dir.read_results()
    damaged = damage(run_dir, 1, bad)
    model = WalkModel()
    with caplog.at_level(logging.WARNING):
        results = run_suite(make_cfg(), run_dir, components=components(walk_tasks(3), model))
    assert model.calls == 0  # nothing replayed: every row came back from its trajectory
    assert {r.key: r for r in results} == healthy
    assert run_dir.read_results() == healthy
    (warning,) = [r.getMessage() for r in caplog.records if "Rebuilt" in r.getMessage()]
    assert warning.startswith(f"{run_dir.results_path}: {problem}")
    assert "\n" not in warning
    assert (run_dir.root / "damaged" / "results.1.jsonl").read_bytes() == damaged


def test_a_torn_last_row_is_rebuilt_and_the_run_counts_what_the_trajectories_say(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    run_dir = played(tmp_path, 2)
    # walk/1 errored, then --retry-errors played it again: its new row was torn mid-write.
    erred = run_dir.read_results()[("walk/1", 0)].model_copy(
        update={"status": "error", "success": False, "termination": "error"}
    )
    good = run_dir.results_path.read_bytes()
    run_dir.results_path.write_bytes(
        good + (erred.model_dump_json() + "\n").encode() + good.split(b"\n")[1][:40]
    )
    with caplog.at_level(logging.WARNING):
        results = run_suite(make_cfg(), run_dir, components=components(walk_tasks(2)))
    assert [r.status for r in results] == ["done", "done"]  # as the trajectory says
    assert "line 4 (the last) is torn (no end of line)" in caplog.text
    assert all(r.success for r in run_dir.read_results().values())


def test_rows_without_a_finished_trajectory_are_dropped_and_not_run_rows_kept(
    tmp_path: Path,
) -> None:
    run_dir = played(tmp_path, 2)
    run_dir.episode_path("walk/1").unlink()
    not_run = '{"task_id":"walk/5","status":"not_run","termination":"run_budget"}\n'
    with run_dir.results_path.open("a") as f:
        f.write(not_run + "garbage\n")
    message = run_dir.rebuild_results(run_dir.scan_results())
    assert "line 4 is not JSON" in message
    assert "1 rows without a finished trajectory dropped" in message
    assert sorted(run_dir.read_results()) == [("walk/0", 0), ("walk/5", 0)]
    assert run_dir.scan_results().problems == ()


def test_a_full_disk_when_the_manifest_is_written_stops_before_any_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run_dir = played(tmp_path, 1)
    before = run_dir.manifest_path.read_bytes()
    full = OSError(errno.ENOSPC, "No space left on device")
    fail_writes(monkeypatch, full, to=lambda path, _: ".manifest.json." in path)
    model = WalkModel()
    with pytest.raises(WriteFailed) as stopped:
        run_suite(make_cfg(), run_dir, components=components(walk_tasks(3), model))
    assert str(stopped.value).startswith(
        f"stopped: writing {run_dir.manifest_path} failed (No space left on device); none played."
    )
    assert model.calls == 0
    assert run_dir.manifest_path.read_bytes() == before
    assert not (run_dir.root / "run.lock").exists()
