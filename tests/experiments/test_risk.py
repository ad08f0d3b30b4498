"""The report's risk-coverage curves: calibrated or certified HaReCAP runs replayed on ReCAP's."""

from __future__ import annotations

import json
from pathlib import Path

from harecap.experiments.risk import risk_curves
from harecap.report.build import build_report
from harecap.rules import LibrarySettings, Rule, RuleLibrary
from harecap.trajectory import read_episodes
from tests.rules.conftest import RT, Leaf, write_episode_file

PICK = "pick up bread# from table# using robot#"
VALID = ["Pick up bread1 from table2 using robot1", "Move robot1 from table2 to table1"]


def _library(path: Path, checks: int, agree: int) -> Path:
    rule = Rule(task_key="pick up bread#", action_key=PICK, support=3, checks=checks, agree=agree)
    settings = LibrarySettings(env="robotouille", id_pattern=RT.pattern)
    RuleLibrary([rule], settings=settings).save(path)
    return path


def _runs(tmp_path: Path, library: Path, certify: dict[str, object] | None) -> list[Path]:
    """Ten ReCAP episodes (one disagreeing leaf) and the HaReCAP run of the same tasks."""
    agree: Leaf = ("pick up bread1", VALID[0], "llm", VALID)
    wrong: Leaf = ("pick up bread1", VALID[1], "llm", VALID)
    for i in range(10):
        write_episode_file(tmp_path / "recap" / "episodes" / f"t{i}.jsonl", episode_id=f"t{i}",
                           success=True, leaves=[agree, wrong if i == 0 else agree])  # fmt: skip
        path = write_episode_file(tmp_path / "harecap" / "episodes" / f"t{i}.jsonl",
                                  episode_id=f"t{i}", success=True, leaves=[agree])  # fmt: skip
        lines = path.read_text().splitlines()
        start = json.loads(lines[0])
        grounder = {"library": str(library), "min_support": 2, "certify": certify}
        start.update(method="harecap", settings={"label": "harecap cal", "grounder": grounder})
        path.write_text("\n".join([json.dumps(start), *lines[1:]]) + "\n")
    return [tmp_path / "recap", tmp_path / "harecap"]


def test_a_calibrated_library_gets_its_curve_on_the_baseline_calls(tmp_path: Path) -> None:
    library = _library(tmp_path / "cal.json", checks=100, agree=100)  # bound 2.95 % at 95 %
    runs = _runs(tmp_path, library, certify=None)
    curves, notes = risk_curves(read_episodes(runs), max_errors=(0.01, 0.05, 1.0))
    assert notes == []
    (curve,) = curves
    assert (curve.label, curve.pool, curve.episodes) == ("harecap cal", "rule", 10)
    assert [(p.leaf_calls, p.fired, p.agree) for p in curve.points] == [
        (20, 0, 0),
        (20, 20, 19),
        (20, 20, 19),
    ]
    assert curve.live is None
    report = build_report(runs, risk=lambda e: risk_curves(e, max_errors=(0.01, 0.05)))
    table = report.table("risk_coverage")
    assert [row[3] for row in table.rows] == [0.01, 0.05]
    assert table.rows[1][8] == 1 / 20
    assert "| harecap cal | robotouille/test | rule | 0.05 | 1 | 20 | 20 | 100.00% | 5.00% |" in (
        report.to_markdown()
    )


def test_runs_without_calibration_or_certify_get_no_curve_and_a_lost_library_a_note(
    tmp_path: Path,
) -> None:
    plain = _library(tmp_path / "plain.json", checks=0, agree=0)
    assert risk_curves(read_episodes(_runs(tmp_path / "a", plain, None))) == ([], [])
    episodes = read_episodes(_runs(tmp_path / "b", tmp_path / "gone.json", {"max_error": 0.01}))
    curves, notes = risk_curves(episodes)
    assert curves == []
    assert len(notes) == 1
    assert "'harecap cal' on robotouille/test: no risk-coverage curve" in notes[0]
    assert "gone.json" in notes[0]
    # A certified run with an uncalibrated library: a curve where nothing is certified.
    certified = read_episodes(_runs(tmp_path / "c", plain, {"max_error": 0.5, "pool": "library"}))
    (curve,) = risk_curves(certified, max_errors=(0.5,))[0]
    assert (curve.pool, curve.points[0].fired) == ("library", 0)
