"""PNG plots of a report, drawn with matplotlib's Agg canvas (no display, no pyplot state)."""

from __future__ import annotations

import io
import textwrap
from collections.abc import Sequence
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from harecap.files import write_atomic_bytes
from harecap.report.document import Report
from harecap.report.episodes import Comparison, Metric, calls, tokens
from harecap.report.group_tables import grounding_share, plan_reflex_share
from harecap.report.metrics import Interval, bootstrap_reduction, paired_reduction

GROUNDING = "#d9822b"
"""Strict leaf grounding calls (the paper's orange)."""
OTHER = "#2b5fa8"
"""The other calls: decomposition, refinement, judging (the paper's blue)."""
PLANNED = "#8fb3e0"
"""DOWN calls saved by plan reflexes (a light blue: decompositions reused, not asked for)."""


def write_plots(report: Report, out_dir: Path) -> list[Path]:
    """Draw every plot of ``report`` into ``out_dir``; return the files written."""
    return [_save(figure, out_dir / f"{name}.png") for name, figure in figures(report).items()]


def figures(report: Report) -> dict[str, Figure]:
    """The plots of ``report`` by file stem.

    ``success``, ``call_composition``, ``reductions`` (with comparisons) and ``risk_coverage``
    (with risk-coverage curves).
    """
    drawn = {"success": _success(report), "call_composition": _composition(report)}
    if report.comparisons:
        drawn["reductions"] = _reductions(report)
    if report.risk:
        drawn["risk_coverage"] = _risk_coverage(report)
    return drawn


def _title(figure: Figure, report: Report, text: str) -> None:
    """The figure's title, centred over the whole figure (never cut off by long labels)."""
    if report.simulated:
        text = f"{text}\n[SIMULATED MODEL: not a language model's results]"
    figure.suptitle(text, fontsize="medium")


def _legend(figure: Figure, entries: int) -> None:
    """The legend below the plot, in up to four columns, away from the title."""
    figure.legend(fontsize="small", loc="outside lower center", ncols=min(max(entries, 1), 4))


def _save(figure: Figure, path: Path) -> Path:
    FigureCanvasAgg(figure)
    png = io.BytesIO()
    figure.savefig(png, format="png", dpi=120)
    write_atomic_bytes(path, png.getvalue())
    return path


def _success(report: Report) -> Figure:
    """Grouped bars: success rate per suite, one bar per method."""
    suites = sorted({g.key.suite for g in report.groups})
    labels = sorted({(g.model_label, g.key.rank, g.label) for g in report.groups})
    width = max(6.0, 0.3 * len(labels) * len(suites) + 2)
    figure = Figure(figsize=(width, 4.2 + 0.25 * (len(labels) // 4)), layout="constrained")
    axes = figure.add_subplot()
    bar = 0.8 / max(len(labels), 1)
    for i, (model, rank, label) in enumerate(labels):
        rates, errors = [], []
        for suite in suites:
            group = next(
                (
                    g
                    for g in report.groups
                    if (g.model_label, g.key.rank, g.label) == (model, rank, label)
                    and g.key.suite == suite
                ),
                None,
            )
            n = len(group.rows) if group else 0
            p = sum(r.success for r in group.rows) / n if group and n else 0.0
            rates.append(100 * p)
            errors.append(100 * (p * (1 - p) / n) ** 0.5 if n else 0.0)
        xs = [s + (i - (len(labels) - 1) / 2) * bar for s in range(len(suites))]
        name = label if len({m for m, _, _ in labels}) == 1 else f"{label} ({model})"
        axes.bar(xs, rates, bar, yerr=errors, capsize=2, label=name)
        _values(axes, xs, rates, errors, errors, "{:.0f}")  # a 0 bar shows "0"
    axes.set_xticks(range(len(suites)), suites)
    axes.set_ylabel("success rate (%)")
    axes.set_ylim(0, 110)
    _title(figure, report, "Success rate")
    if labels:
        _legend(figure, len(labels))
    return figure


def _values(
    axes: Axes,
    xs: Sequence[float],
    values: Sequence[float],
    low: Sequence[float],
    high: Sequence[float],
    fmt: str,
) -> None:
    """Write each bar's value past the end of its error bar (so a bar of 0 still says 0)."""
    for x, value, below, above in zip(xs, values, low, high, strict=True):
        up = value >= 0
        axes.annotate(
            fmt.format(value),
            (x, value + above if up else value - below),
            xytext=(0, 2 if up else -2),
            textcoords="offset points",
            ha="center",
            va="bottom" if up else "top",
            fontsize="x-small",
        )


def _composition(report: Report) -> Figure:
    """The paper's Figure 1: grounding share of calls in successful episodes, per group.

    When some group used plan reflexes, each bar also holds the DOWN calls they saved (its own
    category), and the shares are over LLM calls plus plan reflexes; the number printed beside
    a bar stays the grounding share of LLM calls (the table's).
    """
    groups = list(report.groups)
    planned = any(r.n_plan_reflexes for g in groups for r in g.rows)
    figure = Figure(figsize=(9.0 if planned else 7.5, 0.4 * len(groups) + 2.0),
                    layout="constrained")  # fmt: skip
    axes = figure.add_subplot()
    names, shares, plans, texts = [], [], [], []
    for g in groups:
        wins = [r for r in g.rows if r.success]
        share = grounding_share(wins) or 0.0
        plan = plan_reflex_share(wins) or 0.0
        names.append(f"{g.key.suite} · {g.label}")
        plans.append(100 * plan)
        shares.append(100 * share * (1 - plan))
        texts.append(f"{100 * share:.2f}%" + (f" · plans {100 * plan:.1f}%" if plan else ""))
    ys = range(len(groups))
    other = [100 - s - p for s, p in zip(shares, plans, strict=True)]
    axes.barh(ys, other, color=OTHER, label="recursive reasoning/refinement")
    axes.barh(ys, shares, left=other, color=GROUNDING, label="strict leaf/action grounding")
    if planned:
        axes.barh(ys, plans, left=[o + s for o, s in zip(other, shares, strict=True)],
                  color=PLANNED, hatch="//", label="DOWN calls saved by plan reflexes")  # fmt: skip
    for y, text in zip(ys, texts, strict=True):
        axes.text(101, y, text, va="center", fontsize="small")
    axes.set_yticks(list(ys), names)
    axes.invert_yaxis()
    axes.set_xlim(0, 135 if planned else 115)
    what = "LLM calls + plan reflexes" if planned else "LLM calls"
    axes.set_xlabel(f"share of {what} in successful episodes (%)")
    _title(figure, report, "Call composition")
    _legend(figure, 3 if planned else 2)
    return figure


def _reductions(report: Report) -> Figure:
    """Token and call reductions on both-success tasks, with paired bootstrap intervals.

    One panel per suite (and model, when there are several), one pair of bars per method, the
    method names wrapped under their bars.
    """
    panels: dict[tuple[str, str], list[Comparison]] = {}
    for c in report.comparisons:
        panels.setdefault((c.method.key.suite, c.method.model_label), []).append(c)
    models = {model for _, model in panels}
    widths = [max(2.4, 1.0 * len(cs) + 0.6) for cs in panels.values()]
    figure = Figure(figsize=(sum(widths) + 1.0, 4.6), layout="constrained")
    grid = figure.add_gridspec(1, len(panels), width_ratios=widths)
    metrics: tuple[tuple[str, Metric], ...] = (("tokens", tokens), ("calls", calls))
    first: Axes | None = None
    for k, ((suite, model), comparisons) in enumerate(panels.items()):
        axes = figure.add_subplot(grid[0, k], sharey=first)
        first = first or axes
        for offset, (name, metric) in enumerate(metrics):
            values, low, high = [], [], []
            for c in comparisons:
                value, interval = _reduction(report, c, metric)
                values.append(value)
                low.append(value - 100 * interval.low if interval else 0.0)
                high.append(100 * interval.high - value if interval else 0.0)
            xs = [i + (offset - 0.5) * 0.4 for i in range(len(comparisons))]
            axes.bar(xs, values, 0.4, yerr=[low, high], capsize=2, label=name if k == 0 else None,
                     color=(OTHER, GROUNDING)[offset])  # fmt: skip
            _values(axes, xs, values, low, high, "{:.1f}")
        axes.axhline(0, color="black", linewidth=0.8)
        names = [textwrap.fill(c.method.label, 11, break_long_words=False) for c in comparisons]
        axes.set_xticks(range(len(comparisons)), names, fontsize="small")
        axes.set_title(suite if len(models) == 1 else f"{suite}\n{model}", fontsize="small")
        if k == 0:
            axes.set_ylabel("reduction vs baseline (%)")
    _title(figure, report, "Cost reduction on both-success tasks (95% CI)")
    _legend(figure, 2)
    return figure


def _risk_coverage(report: Report) -> Figure:
    """Certified reflexes over the sweep of ``max_error``, one line per run.

    Left: coverage against ``max_error``; middle: measured disagreement against ``max_error``,
    under the dashed line ``disagreement = max_error``, and a star for the live shadow checks of a
    run played with ``certify`` at its own ``max_error``; right: the risk-coverage curve itself
    (measured disagreement against coverage). Points where nothing fired have no disagreement.
    """
    figure = Figure(figsize=(12.0, 4.6), layout="constrained")
    left, middle, right = (figure.add_subplot(1, 3, k) for k in (1, 2, 3))
    suites = {c.suite for c in report.risk}
    starred = False
    for c in report.risk:
        name = c.label if c.pool == "rule" or c.pool in c.label else f"{c.label} (pool {c.pool})"
        if len(suites) > 1:
            name = f"{c.suite} · {name}"
        xs = [p.max_error for p in c.points]
        (line,) = left.plot(xs, [100 * (p.coverage or 0.0) for p in c.points], marker="o",
                            markersize=4, label=textwrap.fill(name, 40))  # fmt: skip
        fired = [p for p in c.points if p.disagreement is not None]
        risk = [100 * (p.disagreement or 0.0) for p in fired]
        middle.plot([p.max_error for p in fired], risk, marker="o", markersize=4,
                    color=line.get_color())  # fmt: skip
        right.plot([100 * (p.coverage or 0.0) for p in fired], risk, marker="o", markersize=4,
                   color=line.get_color())  # fmt: skip
        live = c.live
        if c.max_error is not None and live is not None and live.verdicts:
            middle.plot([c.max_error], [100 * (live.verdicts - live.agree) / live.verdicts],
                        marker="*", markersize=11, linestyle="none", color=line.get_color(),
                        label=None if starred else "live shadow checks of the run")  # fmt: skip
            starred = True
    sweep = sorted({p.max_error for c in report.risk for p in c.points if p.max_error > 0})
    for axes in (left, middle):
        axes.set_xscale("log")
        axes.set_xlabel("max_error (log scale)")
    if sweep:
        middle.plot(sweep, [100 * e for e in sweep], linestyle="--", color="grey", linewidth=0.8,
                    label="disagreement = max_error")  # fmt: skip
    top = max([3.0] + [100 * (p.disagreement or 0.0) * 1.2 for c in report.risk for p in c.points]
              + [120 * (c.live.verdicts - c.live.agree) / c.live.verdicts for c in report.risk
                 if c.live is not None and c.live.verdicts])  # fmt: skip
    middle.set_ylim(0, top)
    right.set_ylim(0, top)
    left.set_ylim(0, 100)
    right.set_xlim(0, 100)
    left.set_ylabel("coverage of leaf grounding calls (%)")
    middle.set_ylabel("measured disagreement (%)")
    right.set_xlabel("coverage of leaf grounding calls (%)")
    right.set_ylabel("measured disagreement (%)")
    left.set_title("Coverage", fontsize="small")
    middle.set_title("Disagreement of fired rules", fontsize="small")
    right.set_title("Risk-coverage", fontsize="small")
    confidence = sorted({f"{c.confidence:g}" for c in report.risk})
    _title(figure, report, f"Certified reflexes (Clopper-Pearson at {', '.join(confidence)})")
    _legend(figure, len(report.risk) + 1 + starred)
    return figure


def _reduction(report: Report, c: Comparison, metric: Metric) -> tuple[float, Interval | None]:
    pairs = c.both_success
    base = [float(metric(b)) for b, _ in pairs]
    meth = [float(metric(m)) for _, m in pairs]
    value = 100 * (paired_reduction(base, meth) or 0.0)
    interval = bootstrap_reduction(base, meth, resamples=report.resamples, seed=report.seed)
    return value, interval
