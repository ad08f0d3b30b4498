"""The tables that compare a group with its baseline on the same tasks: cost and success tests."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence

from harecap.report.episodes import Comparison, EpisodeRow, Metric, calls, tokens
from harecap.report.metrics import mcnemar_exact, mean_se, paired_reduction, proportion
from harecap.report.tables import Cell, Column, Table, ints, texts
from harecap.stats import ratio

Pairs = Sequence[tuple[EpisodeRow, EpisodeRow]]
"""(baseline, method) episodes of the same task and sample index."""

ReductionInterval = Callable[[Pairs, Metric], Cell]
"""The confidence interval of a metric's reduction over pairs (the paired bootstrap)."""

COST_METRICS: tuple[Metric, ...] = (tokens, calls)
"""What the cost tables compare, in column order."""


def cost_table(
    comparisons: Sequence[Comparison], *, both_success: bool, ci: ReductionInterval
) -> Table:
    """Paper Tables 2 and 4 (``both_success``) or the same cost table on all shared tasks.

    Two rows per comparison: the baseline's averages and the method's, with the reduction of
    average tokens and calls and its paired bootstrap interval.
    """
    rows = [
        row
        for c in sorted(comparisons, key=_comparison_order)
        for row in _cost_rows(c, c.both_success if both_success else c.pairs,
                              with_success=not both_success, ci=ci)
    ]  # fmt: skip
    if both_success:
        title = "Cost on tasks both methods solve (paired)"
        note = (
            "Both-success tasks condition on success: a method that fails hard tasks looks "
            "cheaper here. Read it with the success table and the all-tasks cost table."
        )
    else:
        title = "Cost on all tasks both runs played (paired)"
        note = "Averages over every task both runs finished, solved or not."
    return Table(
        key="cost_both_success" if both_success else "cost_all_tasks",
        title=title,
        columns=_cost_columns(both_success=both_success),
        rows=tuple(rows),
        notes=(
            "Tokens are prompt plus completion tokens per episode, mean ± SE. Reduction = "
            "1 - mean(method) / mean(baseline) over the same tasks. m: HaReCAP's support "
            "threshold (labels write it s=m, as the paper does).",
            note,
        ),
    )


def _cost_columns(*, both_success: bool) -> tuple[Column, ...]:
    return (
        Column("Model"),
        Column("Suite"),
        Column("m"),
        Column("Method"),
        Column("Both succ." if both_success else "Tasks", "int"),
        *((Column("Success", "pct"),) if not both_success else ()),
        Column("Avg. tokens", "int"),
        Column("Token reduction", "pct"),
        Column("Token red. 95% CI", "pct"),
        Column("Avg. calls", "num"),
        Column("Call reduction", "pct"),
        Column("Call red. 95% CI", "pct"),
    )


def _cost_rows(
    c: Comparison, pairs: Pairs, *, with_success: bool, ci: ReductionInterval
) -> tuple[tuple[Cell, ...], tuple[Cell, ...]]:
    """The baseline's row (averages only) and the method's (averages, reductions, intervals)."""
    base = [b for b, _ in pairs]
    meth = [m for _, m in pairs]
    support: Cell = c.method.support if c.method.support is not None else ""
    lead: tuple[Cell, ...] = (c.method.model_label, c.method.key.suite, support)

    def row(label: str, rows: Sequence[EpisodeRow], *, reduced: bool) -> tuple[Cell, ...]:
        cells: list[Cell] = [*lead, label, len(pairs)]
        if with_success:
            cells.append(proportion(sum(r.success for r in rows), len(rows)))
        for metric in COST_METRICS:
            cells.append(mean_se([metric(r) for r in rows]))
            if reduced:
                cells += [
                    paired_reduction([metric(r) for r in base], [metric(r) for r in meth]),
                    ci(pairs, metric),
                ]
            else:
                cells += ["", ""]
        return tuple(cells)

    return row(c.baseline.label, base, reduced=False), row(c.method.label, meth, reduced=True)


def _comparison_order(c: Comparison) -> tuple[str, str, int, str]:
    key = c.method.key
    return (key.suite, key.model, c.method.support or 0, c.method.label)


def paired_tests_table(comparisons: Sequence[Comparison]) -> Table:
    """McNemar's exact test on success over the tasks both runs played."""
    rows: list[tuple[Cell, ...]] = []
    for c in comparisons:
        counts = Counter((b.success, m.success) for b, m in c.pairs)
        only_base, only_method = counts[(True, False)], counts[(False, True)]
        n = len(c.pairs)
        delta = ratio(only_method - only_base, n)
        rows.append(
            (c.method.model_label, c.method.key.suite, f"{c.method.label} vs {c.baseline.label}",
             n, counts[(True, True)], only_base, only_method, counts[(False, False)], delta,
             mcnemar_exact(only_base, only_method))
        )  # fmt: skip
    return Table(
        key="paired_tests",
        title="Success on the same tasks: McNemar's exact test",
        columns=(
            *texts("Model", "Suite", "Comparison"),
            *ints("Pairs", "Both solve", "Only baseline", "Only method", "Neither"),
            Column("Success difference", "pct"),
            Column("McNemar p", "p"),
        ),
        rows=tuple(rows),
        notes=(
            "Pairs are episodes with the same task id and sample index. p is two-sided; a large "
            "p means the runs' success rates are not distinguishable on these tasks, not that "
            "they are equal.",
        ),
    )
