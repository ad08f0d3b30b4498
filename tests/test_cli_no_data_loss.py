"""Bad paths and bad files: one error line naming the file, exit code 2, no file changed."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from harecap.rules import load_library
from tests.conftest import HarecapCommand, snapshot
from tests.rules.conftest import write_episode_file

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "recap-robotouille-sync.yaml"
VALID = ["Pick up bread1 from table2 using robot1", "Do nothing"]
UNWRITABLE = Path("/proc/harecap-test-out")
"""A folder nobody can create, root included."""


@pytest.fixture
def run(tmp_path: Path) -> Path:
    """A run directory: two successful episodes, a results table and a manifest."""
    root = tmp_path / "run"
    for name in ("a", "b"):
        write_episode_file(root / "episodes" / f"{name}.jsonl", episode_id=name, success=True,
                           leaves=[("pick up bread1", VALID[0], "llm", VALID)])  # fmt: skip
    (root / "results.jsonl").write_text('{"task_id": "a"}\n{"task_id": "b"}\n')
    (root / "manifest.json").write_text("{}\n")
    return root


def error_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("error:")]


@pytest.mark.parametrize("target", ["results.jsonl", "episodes/a.jsonl", "rules.json"])
def test_rules_learn_refuses_to_write_into_a_run_directory(
    harecap: HarecapCommand, run: Path, target: str
) -> None:
    before = snapshot(run)
    done = harecap("rules", "learn", run, "-o", run / target, "--force")
    assert done.code == 2
    assert f"is inside the run directory {run}" in done.err_line
    assert snapshot(run) == before


def test_rules_learn_replaces_a_library_but_not_another_file_unless_forced(
    harecap: HarecapCommand, run: Path, tmp_path: Path
) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    done = harecap("rules", "learn", run, "-o", notes)
    assert done.code == 2
    assert f"{notes} exists and is not a rule library" in done.err_line
    assert "pass --force to replace it" in done.err_line
    assert notes.read_text() == "my notes\n"
    assert harecap("rules", "learn", run, "-o", notes, "--force").code == 0
    assert len(load_library(notes)) == 1
    assert harecap("rules", "learn", run, "-o", notes).code == 0  # a library replaces a library


def test_output_paths_of_the_wrong_kind_are_one_line_errors(
    harecap: HarecapCommand, run: Path, tmp_path: Path, robotouille_data: Path
) -> None:
    a_file = tmp_path / "taken"
    a_file.write_text("keep me\n")
    done = harecap("run", CONFIG, "--model", "sim", "--limit", "1", "-o", a_file,
                   "--set", f"env.data_dir={robotouille_data}")  # fmt: skip
    assert done.code == 2
    assert error_lines(done.err) == [
        f"error: {a_file} is a file, not a folder; choose a folder for the run with -o"
    ]
    done = harecap("report", run, "-o", a_file, "--no-plots")
    assert done.code == 2
    assert f"{a_file} is a file, not a folder" in done.err_line
    done = harecap("rules", "learn", run, "-o", tmp_path)
    assert done.code == 2
    assert f"{tmp_path} is a folder; give the rule library a file name" in done.err_line
    assert a_file.read_text() == "keep me\n"


def test_an_unwritable_output_folder_is_a_one_line_error(
    harecap: HarecapCommand, run: Path, tmp_path: Path, robotouille_data: Path
) -> None:
    lib = tmp_path / "lib.json"
    assert harecap("rules", "learn", run, "-o", lib).code == 0
    before = snapshot(run)
    commands = [
        ["run", CONFIG, "--model", "sim", "--limit", "1", "-o", UNWRITABLE / "run",
         "--set", f"env.data_dir={robotouille_data}"],
        ["report", run, "-o", UNWRITABLE / "report", "--no-plots"],
        ["rules", "learn", run, "-o", UNWRITABLE / "lib.json"],
        ["rules", "audit", lib, run, "--json", UNWRITABLE / "audit.json"],
    ]  # fmt: skip
    for command in commands:
        done = harecap(*command)
        assert done.code == 2, command
        (line,) = error_lines(done.err)
        assert line.startswith(f"error: {UNWRITABLE}"), command
        assert ": cannot create the folder" in line
        assert "choose a folder you can write to" in line
        assert "Traceback" not in done.err
    assert snapshot(run) == before


def test_serve_on_a_port_in_use_is_a_one_line_error(
    harecap: HarecapCommand, robotouille_data: Path
) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = harecap(
            "serve", "--sim", "--port", str(port), "--robotouille-dir", str(robotouille_data)
        )
    assert done.code == 2
    assert f"error: cannot listen on 127.0.0.1:{port}" in done.err_line
    assert "choose another with --port" in done.err_line


def test_non_utf8_config_and_leaf_events_are_one_line_errors(
    harecap: HarecapCommand, tmp_path: Path
) -> None:
    config = tmp_path / "conf.yaml"
    config.write_bytes(CONFIG.read_bytes() + b"# caf\xe9\n")
    done = harecap("run", config, "--model", "sim")
    assert done.code == 2
    assert f"error: {config}: not UTF-8 text" in done.err_line
    events = tmp_path / "leaves.jsonl"
    events.write_bytes(b'{"task": "caf\xe9"}\n')
    done = harecap("rules", "learn", "--leaf-events", events, "-o", tmp_path / "lib.json")
    assert done.code == 2
    assert f"error: {events}: not UTF-8 text" in done.err_line
    assert not (tmp_path / "lib.json").exists()


@pytest.mark.parametrize("bad", [b"", b'{"v": 1, "kind": "episode_start", "caf\xe9'])
def test_one_empty_or_torn_trajectory_is_skipped_with_a_warning(
    harecap: HarecapCommand, run: Path, tmp_path: Path, bad: bytes
) -> None:
    broken = run / "episodes" / "broken.jsonl"
    broken.write_bytes(bad)
    done = harecap("rules", "learn", run, "-o", tmp_path / "lib.json")
    assert done.code == 0, done.err
    assert f"warning: skipping {broken}:" in done.err
    assert "episodes: 2 (2 successful)" in done.out
    done = harecap("report", run, "-o", tmp_path / "report", "--no-plots")
    assert done.code == 0, done.err
    assert f"warning: skipping {broken}:" in done.err
    assert "(n=2)" in done.out
    named = harecap("report", broken, "-o", tmp_path / "report2", "--no-plots")
    assert named.code == 2  # a file named on the command line must be readable
    assert f"error: {broken}" in named.err_line
    assert broken.read_bytes() == bad


def test_error_text_is_printed_literally(
    harecap: HarecapCommand, tmp_path: Path, robotouille_data: Path
) -> None:
    config = tmp_path / "[bold]conf[/bold].yaml"  # a folder "[bold]conf[" and a file in it
    config.parent.mkdir()
    config.write_text("wokers: 3\n")
    done = harecap("run", config)
    assert done.code == 2
    assert "[bold]conf[/bold].yaml" in done.err_line
    done = harecap("run", CONFIG, "--model", "sim", "--tasks", "[a-z]*/[red]x",
                   "--set", f"env.data_dir={robotouille_data}")  # fmt: skip
    assert done.code == 2
    assert "error: --tasks '[a-z]*/[red]x' matches no task" in done.err_line
