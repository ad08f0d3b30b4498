"""The paper's design as one command: three baselines, pooled libraries, HaReCAP, one report."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from harecap.cli import app
from harecap.errors import ConfigError
from harecap.rules import load_library
from harecap.trajectory import read_episodes

SIM = "model: {kind: sim, profile: default, seed: 0}\n"
PRESETS = {  # small stand-ins for configs/recap-*.yaml: the simulated LLM on tiny tasks
    "recap-robotouille-sync.yaml": "env: {kind: robotouille}\n"
    "suite: {name: robotouille/tiny, seeds: [42]}\n" + SIM
    + "agent: {kind: recap, prompt_pack: robotouille_sync}\ngrounder: {kind: exact}\n",
    "recap-robotouille-async.yaml": "env: {kind: robotouille}\n"
    "suite: {name: robotouille/tiny, seeds: [84]}\n" + SIM
    + "agent: {kind: recap, prompt_pack: robotouille_async}\ngrounder: {kind: exact}\n",
    "recap-alfworld.yaml": "env: {kind: alfworld}\nsuite: {name: alfworld/tiny}\n" + SIM
    + "agent: {kind: recap, prompt_pack: alfworld}\ngrounder: {kind: none}\n",
}  # fmt: skip


PAPER = Path(__file__).resolve().parents[2] / "configs" / "experiments" / "paper.yaml"


def _presets(folder: Path) -> Path:
    """The paper's plan beside stand-ins for the three ReCAP presets it names."""
    (folder / "experiments").mkdir(parents=True)
    for name, text in PRESETS.items():
        (folder / name).write_text(text, encoding="utf-8")
    plan = folder / "experiments" / "paper.yaml"
    plan.write_text(PAPER.read_text(encoding="utf-8"), encoding="utf-8")
    return plan


def _successes(run_dir: Path) -> int:
    return sum(1 for e in read_episodes([run_dir]) if e.end is not None and e.end.success)


@pytest.mark.slow
def test_protocol_paper_plays_the_whole_design(tmp_path: Path) -> None:
    plan, out = _presets(tmp_path / "configs"), tmp_path / "paper"
    args = ["experiment", str(plan), "--limit", "2", "-o", str(out)]
    result = CliRunner().invoke(app, [*args, "--quiet"])
    assert result.exit_code == 0, result.output
    suites = ("robotouille-sync", "robotouille-async", "alfworld")
    for suite in suites:
        for stage in ("recap", "harecap-s1", "harecap-s2", "harecap-s4"):
            assert (out / suite / stage / "results.jsonl").is_file()
        assert not list((out / suite).glob("*heldout*"))  # the paper has no held-out variant
    # One Robotouille library pooled over both splits' successes; ALFWorld's own.
    sync = load_library(out / "robotouille-sync" / "rules" / "all.json")
    pooled = _successes(out / "robotouille-sync" / "recap") + _successes(
        out / "robotouille-async" / "recap"
    )
    assert sync.stats["successful_episodes"] == pooled
    other = load_library(out / "robotouille-async" / "rules" / "all.json")
    assert [(r.id, r.support) for r in other] == [(r.id, r.support) for r in sync]
    report = (out / "report" / "report.md").read_text(encoding="utf-8")
    first_tables = [line for line in report.splitlines() if line.startswith("### ")][:3]
    assert first_tables[:2] == ["### Rule libraries", "### Success rate (all tasks)"]
    row = f"| robotouille (robotouille-sync + robotouille-async) | robotouille | {pooled} |"
    assert row in report
    assert "| alfworld | alfworld |" in report
    assert "Rules at m=4" in report


def test_protocol_paper_needs_the_presets(tmp_path: Path) -> None:
    plan = _presets(tmp_path / "configs")
    (tmp_path / "configs" / "recap-alfworld.yaml").unlink()
    result = CliRunner().invoke(app, ["experiment", str(plan), "--dry-run"])
    assert isinstance(result.exception, ConfigError)  # the entry point exits 2 with the line
    assert "recap-alfworld.yaml: cannot read the config" in str(result.exception)
