"""The progress line: whole when written to a pipe or a log file (not cut at 80 columns), and
counting done, solved, errored and left episodes apart; a resume says what it found."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LABEL = "robotouille harecap s=2 held-out fold 1/2 (rules of fold 2)"  # as the demo labels


def run_tiny(out: Path, *flags: str) -> subprocess.CompletedProcess[str]:
    argv = [
        sys.executable, "-c", "from harecap.cli import main; main()",
        "run", str(REPO / "configs" / "demo-robotouille.yaml"), "--model", "sim",
        "--set", "suite.name=robotouille/tiny", "--set", 'suite.tasks=["tiny/*"]',
        "--set", f"label={LABEL}", "-o", str(out), *flags,
    ]  # fmt: skip
    return subprocess.run(  # stderr is a pipe here, as in a log or CI job
        argv, capture_output=True, text=True, timeout=300, cwd=out.parent, check=False
    )


def test_progress_written_to_a_pipe_keeps_its_whole_line(tmp_path: Path) -> None:
    done = run_tiny(tmp_path / "run", "--limit", "1")
    assert done.returncode == 0, done.stderr
    bar = [line for line in done.stderr.splitlines() if line.startswith(LABEL)]
    assert len(bar) == 1, done.stderr
    assert "…" not in bar[0]
    assert "done 1/1 · solved 1 (100.0%) · errors 0 · left 0" in bar[0]
    assert " calls " in bar[0]
    assert " tokens " in bar[0]
    assert "resuming" not in done.stderr


def test_a_resume_says_what_it_found_and_what_is_left(tmp_path: Path) -> None:
    assert run_tiny(tmp_path / "run", "--limit", "1", "-q").returncode == 0
    again = run_tiny(tmp_path / "run", "--limit", "3")
    assert again.returncode == 0, again.stderr
    assert "resuming: 1 episodes already done (1 solved, 0 errors); 2 left to play" in (
        again.stderr
    )
    assert "done 3/3 · solved 3 (100.0%) · errors 0 · left 0" in again.stdout
    quiet = run_tiny(tmp_path / "run", "--limit", "4", "-q")
    assert "resuming: 3 episodes already done (3 solved, 0 errors); 1 left to play" in (
        quiet.stderr
    )
