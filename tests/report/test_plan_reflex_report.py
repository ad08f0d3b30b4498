"""Plan reflexes in the report: DOWN calls they saved are their own category of the call
composition (table, plot, CSV, summary), computed from ``plan_reflex`` events.

Fixture: the hand-computed ReCAP and HaReCAP runs of ``test_report_build`` plus a HaReCAP run
with plan reflexes: the HaReCAP episodes again, with ``plan_reflex`` events (t1: 2, t2: 1,
t3: 0, t4: 3) and one DOWN call fewer per reflex where it has calls to spare.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.patches import Rectangle

from harecap.report.build import build_report, episodes_csv
from harecap.report.plots import figures
from harecap.report.summary import summary_lines
from harecap.trajectory import PlanReflex, read_episode
from tests.report.test_plots import problems
from tests.report.test_report_build import HARECAP, write_episode, write_runs

REFLEXES = {"t1": 2, "t2": 1, "t3": 0, "t4": 3}


def write_planned(root: Path) -> Path:
    run = root / "planned"
    settings = {
        "label": "harecap s=2 +plans",
        "grounder": {"min_support": 2, "plan_reflexes": True},
    }
    for task, (success, calls, prompt, completion, grounding, fires) in HARECAP.items():
        spec = (success, calls - 1, prompt, completion, grounding, fires)
        write_episode(run, task, spec, method="harecap", settings=settings)
        path = run / "episodes" / f"{task}.jsonl"
        lines = path.read_text().splitlines(keepends=True)
        text = "".join(lines[:-1])  # the reflexes go before the episode_end
        for i in range(REFLEXES[task]):
            event = PlanReflex(node_id=f"n{i + 1}", task="bring x", planner="plans",
                               subtasks=["a", "b"], rule_id="p1", support=2)  # fmt: skip
            text += event.model_dump_json() + "\n"
        path.write_text(text + lines[-1])
    return run


def test_plan_reflexes_are_counted_from_the_events(tmp_path: Path) -> None:
    episode = read_episode(write_planned(tmp_path) / "episodes" / "t4.jsonl")
    assert sum(isinstance(e, PlanReflex) for e in episode.events) == 3


def test_composition_table_has_a_plan_reflex_category(tmp_path: Path) -> None:
    recap, harecap = write_runs(tmp_path)
    plain = build_report([recap, harecap])
    columns = [c.name for c in plain.table("call_composition").columns]
    assert "DOWN calls saved by plan reflexes (succ.)" not in columns  # none fired: as before
    report = build_report([recap, harecap, write_planned(tmp_path)])
    table = report.table("call_composition")
    names = [c.name for c in table.columns]
    by_label = {row[2]: dict(zip(names, row, strict=True)) for row in table.rows}
    planned = by_label["harecap s=2 +plans"]
    # Successes t1, t2, t4: 1 + 3 + 4 = 8 LLM calls and 2 + 1 + 3 = 6 plan reflexes.
    assert planned["Calls (succ.)"] == 8
    assert planned["DOWN calls saved by plan reflexes (succ.)"] == 6
    assert planned["Plan reflex share (succ.)"] == pytest.approx(6 / 14)
    assert by_label["recap"]["DOWN calls saved by plan reflexes (succ.)"] == 0
    assert by_label["recap"]["Plan reflex share (succ.)"] == 0.0
    assert any("plan reflex" in note for note in table.notes)


def test_call_composition_plot_draws_the_saved_calls(tmp_path: Path) -> None:
    recap, harecap = write_runs(tmp_path)
    report = build_report([recap, harecap, write_planned(tmp_path)])
    figure = figures(report)["call_composition"]
    FigureCanvasAgg(figure).draw()  # type: ignore[no-untyped-call]
    (axes,) = figure.axes
    (legend,) = figure.legends
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels[-1] == "DOWN calls saved by plan reflexes"
    # Bars come in three series of one bar per group (recap, harecap, planned); the planned
    # group's saved share is 6 of 14 decisions.
    bars = [p for p in axes.patches if isinstance(p, Rectangle)]
    assert len(bars) == 9
    saved = bars[6:]
    assert [b.get_width() for b in saved] == pytest.approx([0.0, 0.0, 100 * 6 / 14])
    grounding = bars[3:6]
    assert grounding[2].get_width() == pytest.approx(100 * 2 / 14)  # 2 grounding of 8 calls
    assert "plans 42.9%" in " ".join(t.get_text() for t in axes.texts)
    assert problems("call_composition", figure) == []
    plain = figures(build_report([recap, harecap]))["call_composition"]
    assert len(plain.axes[0].patches) == 4  # no plan reflex anywhere: the paper's two series


def test_csv_and_summary_count_plan_reflexes(tmp_path: Path) -> None:
    recap, harecap = write_runs(tmp_path)
    report = build_report([recap, harecap, write_planned(tmp_path)])
    table = list(csv.DictReader(io.StringIO(episodes_csv(report.groups))))
    planned = {r["task_id"]: int(r["n_plan_reflexes"]) for r in table if "plans" in r["label"]}
    assert planned == REFLEXES
    assert "6 plan reflexes" in "\n".join(summary_lines(report, folder=tmp_path))
