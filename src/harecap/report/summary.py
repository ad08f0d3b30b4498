"""A short plain-text summary of a report for the console.

``demo``, ``report`` and ``experiment`` print it (``--markdown`` prints the whole report). What
ran, success side by side per suite, the call reduction with its paired bootstrap
interval, how often rules fired, and where the full report is. The full report stays in its
files.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from harecap.report.document import Report
from harecap.report.episodes import Comparison, Group
from harecap.report.metrics import Interval, bootstrap_reduction, paired_reduction

SIMULATED_LINE = (
    "[SIMULATED] every number below comes from harecap's simulated LLM, not a language model"
)
MIXED_LINE = "[SIMULATED] models marked so are harecap's simulated LLM, not a language model"


MAX_LINES = 30
"""The most lines a summary prints; the full report is in its files."""


def summary_lines(
    report: Report, *, folder: Path, files: Sequence[Path] = (), limit: int = MAX_LINES
) -> list[str]:
    """At most ``limit`` lines: what ran, success, call reductions, rule fires, files.

    With more methods than fit, the grids show the first ones and say how many more the full
    report has.
    """
    labels = list(dict.fromkeys(g.label for g in report.groups))
    shown = len(labels)
    cells: dict[int, str] = {}  # each comparison's bootstrap, computed once over the retries
    while True:
        lines = _summary(report, folder, files, labels[:shown], len(labels) - shown, cells)
        if len(lines) <= limit or shown <= 1:
            return lines[:limit]
        shown -= 1


def _summary(
    report: Report,
    folder: Path,
    files: Sequence[Path],
    labels: Sequence[str],
    hidden: int,
    cells: dict[int, str],
) -> list[str]:
    groups = list(report.groups)
    suites = list(dict.fromkeys(g.key.suite for g in groups))
    by = {(g.key.suite, g.label): g for g in groups}
    all_simulated = all(g.key.simulated for g in groups)
    lines = [SIMULATED_LINE if all_simulated else MIXED_LINE] if report.simulated else []
    for suite in suites:
        runs = [g for g in groups if g.key.suite == suite]
        tasks = len({r.task_id for g in runs for r in g.rows})
        models = ", ".join(
            dict.fromkeys(g.key.model if all_simulated else g.model_label for g in runs)
        )
        lines.append(f"ran {suite}: {tasks} tasks x {len(runs)} methods, model {models}")
    comparisons = {(c.method.key.suite, c.method.label): c for c in report.comparisons}

    def grid(title: str, names: Sequence[str], cell: Callable[[Group], str]) -> None:
        rows = [
            [label, *(cell(by[s, label]) if (s, label) in by else "-" for s in suites)]
            for label in names
        ]
        lines.extend(["", title, *_aligned([["", *suites], *rows])])

    def saved(group: Group) -> str:
        c = comparisons.get((group.key.suite, group.label))
        fires = f", {sum(r.n_rule_fires for r in group.rows)} fires"
        plans = sum(r.n_plan_reflexes for r in group.rows)
        fires += f", {plans} plan reflexes" if plans else ""
        if c is None:
            return "-"
        if id(c) not in cells:
            cells[id(c)] = _reduction(c, report.seed, report.resamples)
        return cells[id(c)] + fires

    grid("success (solved/scored)", labels, _success)
    compared = [label for label in labels if any(k[1] == label for k in comparisons)]
    if compared:
        title = "LLM calls saved vs the baseline on tasks both solved [95% CI], rule fires"
        grid(title, compared, saved)
    if hidden:
        lines.append(f"  ... and {hidden} more methods: see the full report")
    errored = sum(g.errored for g in groups)
    if errored:
        lines += ["", f"{errored} errored episodes are not scored (own column in the report)"]
    plots = sorted(p.name for p in files if p.suffix == ".png")
    lines += ["", f"full report: {folder / 'report.md'} ({len(files)} files: Markdown, CSV, LaTeX)"]
    if plots:
        lines.append(f"plots: {folder}/{{{','.join(plots)}}}")
    return lines


def _success(group: Group) -> str:
    solved = sum(r.success for r in group.rows)
    scored = len(group.rows)
    pct = f"{100 * solved / scored:.0f}%" if scored else "-"
    return f"{pct} ({solved}/{scored})"


def _reduction(c: Comparison, seed: int, resamples: int) -> str:
    pairs = c.both_success
    base = [float(b.n_calls) for b, _ in pairs]
    meth = [float(m.n_calls) for _, m in pairs]
    value = paired_reduction(base, meth) if pairs else None
    if value is None:
        return "n/a (no task both solved)"
    iv: Interval | None = bootstrap_reduction(base, meth, resamples=resamples, seed=seed)
    ci = f" [{100 * iv.low:.1f}, {100 * iv.high:.1f}]" if iv is not None else ""
    return f"{100 * value:.1f}%{ci} n={len(pairs)}"


def _aligned(rows: Sequence[Sequence[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return [
        "  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows
    ]
