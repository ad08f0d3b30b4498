"""The plots stay readable at the demo's size and at the paper protocol's (8+ groups).

Readable, measured on the drawn figure: the title and every label lie inside the image, the
legend covers neither the title nor a panel title, and neighbouring x labels do not overlap.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text
from matplotlib.transforms import Bbox

from harecap.report.build import build_report
from harecap.report.plots import figures, write_plots
from harecap.trajectory import EpisodeEnd, EpisodeStart, JsonlRecorder, LLMCall, UsageRecord

DEMO = (["alfworld/tiny", "robotouille/tiny"],
        ["recap", "harecap s=1", "harecap s=2", "harecap s=4", "harecap s=2 held-out"])  # fmt: skip
PAPER = (["robotouille/synchronous", "robotouille/asynchronous", "alfworld/eval_ood"],
         ["cot", "react", "recap", "harecap s=1", "harecap s=2", "harecap s=4",
          "harecap s=2 held-out"])  # fmt: skip


def write_runs(root: Path, suites: list[str], labels: list[str]) -> list[Path]:
    """Six episodes per (suite, label); HaReCAP makes fewer calls than ReCAP."""
    runs = []
    for suite, label in itertools.product(suites, labels):
        method = label.split()[0]
        run = root / suite.replace("/", "_") / label.replace(" ", "_").replace("=", "")
        runs.append(run)
        for t in range(6):
            rec = JsonlRecorder(run / "episodes" / f"t{t}.jsonl")
            settings = {"label": label, "grounder": {"min_support": 2}}
            rec.record(EpisodeStart(episode_id=f"t{t}", task_id=f"t{t}", env="robotouille",
                                    suite=suite, goal="g", max_steps=50, method=method,
                                    model="sim:default", simulated_model=True,
                                    settings=settings))  # fmt: skip
            n = 8 - 2 * (method == "harecap") + t % 3
            for i in range(n):
                rec.record(LLMCall(call_id=i + 1, prompt_kind="down", messages=[], raw="x",
                                   grounding=i % 2 == 0,
                                   usage=UsageRecord(prompt_tokens=100 + 10 * t,
                                                     completion_tokens=10)))  # fmt: skip
            rec.record(EpisodeEnd(success=t != 5, steps=n, termination="goal"))
            rec.close()
    return runs


def extent(artist: Text, figure: Figure) -> Bbox:
    return artist.get_window_extent(figure.canvas.get_renderer())  # type: ignore[attr-defined]


def overlap(a: Bbox, b: Bbox) -> bool:
    return bool(a.x0 < b.x1 - 1 and b.x0 < a.x1 - 1 and a.y0 < b.y1 - 1 and b.y0 < a.y1 - 1)


def problems(name: str, figure: Figure) -> list[str]:
    FigureCanvasAgg(figure).draw()  # type: ignore[no-untyped-call]
    page = figure.bbox.padded(1)
    found = []
    (title,) = [t for t in figure.texts if t.get_text() == figure.get_suptitle()]
    heads = [extent(title, figure), *(extent(a.title, figure) for a in figure.axes)]
    legends = [leg.get_window_extent() for leg in figure.legends]
    for box in [*heads, *legends]:
        if not page.contains(box.x0, box.y0) or not page.contains(box.x1, box.y1):
            found.append(f"{name}: a title or legend is cut off")
    for leg, head in itertools.product(legends, heads):
        if head.width and overlap(leg, head):
            found.append(f"{name}: the legend covers a title")
    for axes in figure.axes:
        (x0, x1), (y0, y1) = sorted(axes.get_xlim()), sorted(axes.get_ylim())
        ticks = [t for t in axes.get_xticklabels() if x0 <= t.get_position()[0] <= x1]
        ticks += [t for t in axes.get_yticklabels() if y0 <= t.get_position()[1] <= y1]
        for t in (t for t in ticks if t.get_text()):
            box = extent(t, figure)
            if not page.contains(box.x0, box.y0) or not page.contains(box.x1, box.y1):
                found.append(f"{name}: label {t.get_text()!r} is cut off")
        xs = [extent(t, figure) for t in axes.get_xticklabels() if t.get_text() and t in ticks]
        for a, b in itertools.pairwise(xs):
            if overlap(a, b):
                found.append(f"{name}: neighbouring x labels overlap")
    found += axis_label_problems(name, figure, page, legends)
    return found


def axis_label_problems(name: str, figure: Figure, page: Bbox, legends: list[Bbox]) -> list[str]:
    """Axis labels lie inside the image and clear of the legend and of other panels' text."""
    found = []
    panels = []
    for axes in figure.axes:
        (x0, x1), (y0, y1) = sorted(axes.get_xlim()), sorted(axes.get_ylim())
        texts = [axes.xaxis.label, axes.yaxis.label]
        texts += [t for t in axes.get_xticklabels() if x0 <= t.get_position()[0] <= x1]
        texts += [t for t in axes.get_yticklabels() if y0 <= t.get_position()[1] <= y1]
        panels.append([extent(t, figure) for t in texts if t.get_text()])
        for label in (axes.xaxis.label, axes.yaxis.label):
            if not label.get_text():
                continue
            box = extent(label, figure)
            if not page.contains(box.x0, box.y0) or not page.contains(box.x1, box.y1):
                found.append(f"{name}: axis label {label.get_text()!r} is cut off")
            if any(overlap(box, leg) for leg in legends):
                found.append(f"{name}: the legend covers axis label {label.get_text()!r}")
    for a, b in itertools.combinations(panels, 2):
        if any(overlap(x, y) for x in a for y in b):
            found.append(f"{name}: the text of two panels overlaps")
    return found


@pytest.mark.parametrize("size", [DEMO, PAPER], ids=["demo", "paper"])
def test_every_plot_is_readable(tmp_path: Path, size: tuple[list[str], list[str]]) -> None:
    report = build_report(write_runs(tmp_path, *size))
    assert len(report.groups) == len(size[0]) * len(size[1])
    drawn = figures(report)
    assert set(drawn) == {"success", "call_composition", "reductions"}
    assert [p for name, figure in drawn.items() for p in problems(name, figure)] == []
    for path in write_plots(report, tmp_path):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_risk_coverage_plot_is_readable_and_shows_every_curve(tmp_path: Path) -> None:
    from harecap.report.risk_curve import RiskCurve
    from harecap.report.risk_table import with_risk
    from harecap.stats import RiskPoint, ShadowTally

    def curve(label: str, pool: str, fired: list[int], run_at: float | None = None) -> RiskCurve:
        sweep = (0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
        points = tuple(
            RiskPoint(max_error=e, leaf_calls=331, fired=f, agree=f - (f > 100) - (f > 250),
                      certified_rules=f // 20)
            for e, f in zip(sweep, fired, strict=True)
        )  # fmt: skip
        return RiskCurve(label=label, suite="robotouille/synchronous", library="lib.json",
                         confidence=0.95, pool=pool, episodes=50, points=points,
                         live=ShadowTally(checks=40, verdicts=38, agree=37),
                         max_error=run_at)  # fmt: skip

    report = build_report(write_runs(tmp_path, *DEMO))
    seeds, train = "harecap s=2 seeds-library certified", "harecap s=2 train-library, a long label"
    curves = [
        curve(seeds, "rule", [0, 0, 0, 0, 259, 288, 290, 290, 290], run_at=0.05),
        curve(seeds, "library", [0, 0, 0, 290, 290, 290, 290, 290, 290]),
        curve(train, "action_key", [0, 0, 0, 0, 50, 91, 108, 115, 115]),
    ]
    report = with_risk(report, curves, ["'x' on s: no risk-coverage curve (missing)"])
    drawn = figures(report)
    assert "risk_coverage" in drawn
    figure = drawn["risk_coverage"]
    assert problems("risk_coverage", figure) == []
    left, middle, _ = figure.axes
    assert len(left.get_lines()) == 3
    # One line per curve, the line disagreement = max_error, the live star of the certified run.
    assert len(middle.get_lines()) == 5
    star = middle.get_lines()[1]
    assert (list(star.get_xdata()), list(star.get_ydata())) == ([0.05], [100 / 38])  # type: ignore[arg-type]
    coverage = [list(line.get_ydata()) for line in left.get_lines()]  # type: ignore[arg-type]
    assert coverage[1][3] == pytest.approx(100 * 290 / 331)
    table = report.table("risk_coverage")
    assert len(table.rows) == 27
    assert table.rows[4][7] == pytest.approx(259 / 331)
    assert table.rows[4][8] == pytest.approx(2 / 259)
    assert any("live shadow checks: 40" in note for note in table.notes)
    assert "no risk-coverage curve (missing)" in report.to_markdown()
    assert (tmp_path / "risk_coverage.png") in write_plots(report, tmp_path)


def test_every_bar_carries_its_value_so_a_zero_bar_is_seen(tmp_path: Path) -> None:
    runs = write_runs(tmp_path, ["robotouille/tiny"], ["recap", "harecap s=2", "harecap s=4"])
    for path in (runs[2] / "episodes").glob("*.jsonl"):  # s=4 solves nothing
        path.write_text(path.read_text().replace('"success":true', '"success":false'))
    drawn = figures(build_report(runs))
    success = [t.get_text() for t in drawn["success"].axes[0].texts]
    assert sorted(success) == ["0", "83", "83"]  # recap and s=2 5/6, s=4 0/6
    reductions = [t.get_text() for a in drawn["reductions"].axes for t in a.texts]
    assert len(reductions) == 4  # tokens and calls of s=2 and of s=4
    assert reductions.count("0.0") == 2  # s=4: no task both solved, a bar of 0 that says so
