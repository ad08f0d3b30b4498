"""Bad paths and bad files: one error line naming the file, exit code 2, no file changed."""

from __future__ import annotations

import csv
import json
import re
import resource
import shutil
import signal
import socket
import subprocess
import sys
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
    done = harecap("report", run, "-o", tmp_path / "report", "--no-plots", "--markdown")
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


# -- run folders: links, a full disk, a damaged results table ---------------------------------

DEMO = CONFIG.parent / "demo-robotouille.yaml"
TINY = ["--model", "sim", "--set", "suite.name=robotouille/tiny", "--set", 'suite.tasks=["tiny/*"]']


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A played run folder of three tiny simulated episodes (copy it before changing it)."""
    out = tmp_path_factory.mktemp("tiny") / "run"
    done = subprocess.run(harecap_argv("run", DEMO, *TINY, "--limit", "3", "-q", "-o", out),
                          capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out


def harecap_argv(*args: str | Path) -> list[str]:
    return [sys.executable, "-c", "from harecap.cli import main; main()", *map(str, args)]


def copy_of(run: Path, where: Path) -> Path:
    shutil.copytree(run, where / "run", symlinks=True)
    return where / "run"


def solved_in_report(harecap: HarecapCommand, run: Path, out: Path) -> tuple[int, int]:
    """(episodes, solved) as ``harecap report`` counts them (its episodes.csv)."""
    done = harecap("report", run, "-o", out, "--no-plots")
    assert done.code == 0, done.err
    with (out / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    return len(rows), sum(row["success"] == "True" for row in rows)


@pytest.mark.parametrize("name", ["results.jsonl", "manifest.json", "episodes"])
def test_run_refuses_a_link_in_its_run_folder_and_never_prints_its_target(
    harecap: HarecapCommand, tiny_run: Path, tmp_path: Path, name: str
) -> None:
    run = copy_of(tiny_run, tmp_path)
    outside = tmp_path / "outside"
    (run / name).rename(outside)
    (run / name).symlink_to(outside)
    before = snapshot(tmp_path)
    done = harecap("run", DEMO, *TINY, "--limit", "4", "-o", run)
    assert done.code == 2
    assert len(error_lines(done.err)) == 1
    assert f"error: {run / name} is a symbolic link inside the run directory" in done.err_line
    assert '"task_id"' not in done.err + done.out  # no line of the linked file
    assert snapshot(tmp_path) == before


def test_a_file_size_limit_mid_run_stops_it_with_exit_3_and_the_rerun_finishes(
    harecap: HarecapCommand, tmp_path: Path
) -> None:
    run = tmp_path / "run"

    def small_files() -> None:  # a write past 60 kB fails with EFBIG, as on a full disk
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))

    full = subprocess.run(harecap_argv("run", DEMO, *TINY, "--limit", "4", "-w", "1", "-o", run),
                          capture_output=True, text=True, timeout=300, check=False,
                          preexec_fn=small_files)  # fmt: skip
    assert full.returncode == 3, full.stderr
    err = " ".join(full.stderr.split())
    stopped = r"error: stopped: writing \S+/episodes/\S+\.jsonl failed \(File too large\)"
    assert re.search(stopped, err), err
    assert "episodes not started" in err
    assert "Traceback" not in full.stderr
    assert len(list((run / "episodes").iterdir())) < 4  # nothing scheduled after the failure
    again = harecap("run", DEMO, *TINY, "--limit", "4", "-q", "-o", run)
    assert again.code == 0, again.err
    rows = [json.loads(line) for line in (run / "results.jsonl").read_text().splitlines()]
    assert sorted(r["status"] for r in rows) == ["done"] * 4
    assert "done 4/4 · solved 4 (100.0%)" in again.out
    assert solved_in_report(harecap, run, tmp_path / "report") == (4, 4)


@pytest.mark.parametrize(
    ("bad", "problem"),
    [
        (b'{"task_id": "tiny/0_cheese_on_bread/42", "stat', "line 2 is not JSON"),
        (b'{"task_id": "\xff\xfe"}', "line 2 is not UTF-8 text"),
        (b'{"task_id": "x", "status": "done", "termination": "goal", "steps": "many"}',
         "line 2 is not a results row (field 'steps'"),
    ],
)  # fmt: skip
def test_a_damaged_results_row_is_rebuilt_and_run_and_report_agree(
    harecap: HarecapCommand, tiny_run: Path, tmp_path: Path, bad: bytes, problem: str
) -> None:
    run = copy_of(tiny_run, tmp_path)
    rows = (run / "results.jsonl").read_bytes().split(b"\n")
    rows[1] = bad
    (run / "results.jsonl").write_bytes(b"\n".join(rows))
    done = harecap("run", DEMO, *TINY, "--limit", "3", "-q", "-o", run)
    assert done.code == 0, done.err
    warning = " ".join(line for line in done.err.splitlines() if "Rebuilt" in line)
    assert f"{run / 'results.jsonl'}: {problem}" in " ".join(warning.split())
    assert "resuming: 3 episodes already done (3 solved, 0 errors); 0 left to play" in done.err
    assert "done 3/3 · solved 3 (100.0%)" in done.out
    assert solved_in_report(harecap, run, tmp_path / "report") == (3, 3)


def test_a_torn_last_row_of_a_replayed_episode_does_not_make_run_and_report_disagree(
    harecap: HarecapCommand, tiny_run: Path, tmp_path: Path
) -> None:
    run = copy_of(tiny_run, tmp_path)
    table = run / "results.jsonl"
    first = json.loads(table.read_text().splitlines()[0])
    erred = {**first, "status": "error", "success": False, "termination": "error"}
    # an errored row, then the row of the replay (--retry-errors), torn mid-write
    table.write_text(table.read_text() + json.dumps(erred) + "\n" + json.dumps(first)[:50])
    done = harecap("run", DEMO, *TINY, "--limit", "3", "-q", "-o", run)
    assert done.code == 0, done.err
    assert "line 5 (the last) is torn (no end of line)" in done.err_line
    assert "done 3/3 · solved 3 (100.0%) · errors 0" in done.out
    assert solved_in_report(harecap, run, tmp_path / "report") == (3, 3)
