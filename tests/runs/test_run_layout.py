"""The run directory: file names, results rows, torn lines, atomic manifest, moving files aside."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from harecap.errors import ConfigError
from harecap.runs.layout import RunDir, check_unique_filenames, episode_filename
from harecap.runs.results import EpisodeResult, Manifest


def row(task_id: str, status: str = "done", **extra: object) -> EpisodeResult:
    return EpisodeResult.model_validate(
        {"task_id": task_id, "status": status, "termination": "goal", **extra}
    )


@given(st.lists(st.text(min_size=1, max_size=40), min_size=2, max_size=6, unique=True))
def test_episode_filenames_are_safe_and_distinct_for_distinct_plain_ids(ids: list[str]) -> None:
    names = [episode_filename(i) for i in ids]
    for name in names:
        assert "/" not in name
        assert "\0" not in name
        assert not name.startswith(".")
        assert len(name.encode()) <= 255
    plain = [i for i in ids if "__" not in i and "%" not in i]
    assert len({episode_filename(i) for i in plain}) == len(plain)


def test_check_unique_filenames_rejects_colliding_ids() -> None:
    check_unique_filenames([("a/b", 0), ("a/b", 1)])
    with pytest.raises(ConfigError, match="same episode file"):
        check_unique_filenames([("a/b", 0), ("a__b", 0)])


def test_results_latest_row_wins_and_torn_tail_is_ignored_then_repaired(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path)
    run_dir.append_result(row("t1", "not_run", termination="run_budget"))
    run_dir.append_result(row("t2"))
    run_dir.append_result(row("t1", success=True))
    with run_dir.results_path.open("a") as f:
        f.write('{"task_id": "t3", "sta')
    results = run_dir.read_results()
    assert sorted(results) == [("t1", 0), ("t2", 0)]
    assert results[("t1", 0)].success
    assert results[("t1", 0)].finished
    run_dir.repair_results()
    assert run_dir.results_path.read_text().endswith("}\n")
    run_dir.append_result(row("t3"))
    assert len(run_dir.read_results()) == 3


def test_manifest_round_trip_is_atomic(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "r")
    assert run_dir.read_manifest() is None
    manifest = Manifest(config={"method": "recap"}, config_hash="abc", started_at="now")
    run_dir.write_manifest(manifest)
    assert run_dir.read_manifest() == manifest
    assert [p.name for p in run_dir.root.iterdir()] == ["manifest.json"]  # no temporary left
    run_dir.manifest_path.write_text("{}")
    with pytest.raises(ConfigError, match="not a harecap run manifest"):
        run_dir.read_manifest()


def test_set_aside_numbers_files_and_never_overwrites(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path)
    path = run_dir.episode_path("a/b")
    path.parent.mkdir(parents=True)
    for content in ("one", "two"):
        path.write_text(content)
        run_dir.set_aside(path, folder="interrupted")
    folder = tmp_path / "interrupted"
    assert (folder / "a__b.1.jsonl").read_text() == "one"
    assert (folder / "a__b.2.jsonl").read_text() == "two"
    assert not path.exists()
