"""``benchmarks/savings_goals.py`` on folders it cannot read as one experiment: one line, code 2."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from tests.conftest import HarecapCommand

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "benchmarks" / "savings_goals.py"


def test_a_run_given_twice_is_one_line_not_a_traceback(
    tmp_path: Path, harecap: HarecapCommand
) -> None:
    run = tmp_path / "a" / "recap"
    done = harecap("run", REPO / "configs" / "recap-robotouille-sync.yaml", "--model", "sim",
                   "--set", "suite.name=robotouille/tiny", "--set", "model.tokenizer=none",
                   "--limit", "1", "-o", run, "-q")  # fmt: skip
    assert done.code == 0, done.err
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    got = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path / "a"), str(tmp_path / "b")],
        capture_output=True, text=True, encoding="utf-8", check=False, cwd=REPO,
    )  # fmt: skip
    assert got.returncode == 2
    assert "Traceback" not in got.stderr
    (line,) = got.stderr.strip().splitlines()
    assert line.startswith("error: ")
    assert "appears twice" in line
    assert "pass each run directory once" in line
