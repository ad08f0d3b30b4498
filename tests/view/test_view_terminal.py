"""`harecap view` prints texts of runs literally: no escape sequence, no rich markup, no crash."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harecap.cli import app, main
from tests.view.hostile import TERMINAL, hostile_episode, hostile_runs

runner = CliRunner()
CONTROLS = ("\x1b", "\x07", "\x9b", "\u202e")


@pytest.mark.parametrize("payload", TERMINAL)
def test_tree_prints_hostile_text_literally(tmp_path: Path, payload: str) -> None:
    episode = tmp_path / "run" / "episodes" / "ep.jsonl"
    hostile_episode(episode, method="harecap", payload=payload)
    result = runner.invoke(app, ["view", "--tree", str(episode)], terminal_width=400)
    assert result.exit_code == 0, result.output
    assert not any(c in result.stdout for c in CONTROLS), repr(result.stdout)
    shown = (
        payload.replace("\x1b", "").replace("\x07", "").replace("\x9b", "").replace("\u202e", "")
    )
    for text in (f"root {shown}", f"leaf {shown}", f"rule r{shown}", f"task {shown}"):
        assert text in result.stdout, (text, result.stdout)
    assert "1 step, 1 call," in result.stdout


def test_warnings_print_file_names_and_problems_literally(tmp_path: Path) -> None:
    runs = hostile_runs(tmp_path / "runs", "[/x]")
    bad = tmp_path / "runs" / "bad[" / "x]\x1b[2J.jsonl"  # the path holds "bad[/x]"
    bad.parent.mkdir()
    start = (runs[0] / "episodes" / "ep.jsonl").read_text().splitlines()[0]
    bad.write_text(start + "\n{not json [/x]\n" + json.dumps({"v": 1, "kind": "x"}) + "\n")
    result = runner.invoke(app, ["view", *map(str, runs), str(bad), "-o", str(tmp_path / "site")])
    assert result.exit_code == 0, result.output
    assert "warning:" in result.stderr
    assert "bad[/x][2J.jsonl: line 2 is not valid JSON" in " ".join(result.stderr.split())
    assert "\x1b" not in result.stderr
    assert result.stdout.startswith("3 runs, 3 episodes, ")


def test_a_missing_tree_file_is_one_line_without_escape_codes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = str(tmp_path / "no\x1b[2Jpe.jsonl")
    monkeypatch.setattr(sys, "argv", ["harecap", "view", "--tree", missing])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "no[2Jpe.jsonl: no such episode file" in " ".join(err.split())
    assert "\x1b" not in err
