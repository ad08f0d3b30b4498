"""Savings as a user pays for them: billable tokens and cost under a price table.

Servers with prefix caching (and hosted APIs) charge cached prompt tokens less, or nothing, so a
skipped call saves less than its raw tokens when the calls that remain share its prefix. The
*billable tokens* of an episode are its uncached prompt tokens plus its completion tokens; its
*cost* under :class:`Prices` is ``(uncached x input + cached x cached + completion x output) / 1e6``
(prices per million tokens). Calls that report no cached tokens count as uncached.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from harecap.errors import ConfigError
from harecap.report.episodes import Comparison, EpisodeRow, Group, Metric, tokens
from harecap.report.metrics import mean_se, paired_reduction
from harecap.report.paired_tables import ReductionInterval
from harecap.report.tables import Cell, Column, Table


@dataclass(frozen=True, slots=True, kw_only=True)
class Prices:
    """Prices per million tokens: uncached prompt (``input``), cached prompt, completion."""

    input: float
    cached: float
    output: float

    def cost(self, row: EpisodeRow) -> float:
        """What ``row``'s tokens cost."""
        cached = row.cached_tokens or 0
        uncached = row.prompt_tokens - cached
        return (
            uncached * self.input + cached * self.cached + row.completion_tokens * self.output
        ) / 1e6

    def describe(self) -> str:
        """The table as the report states it."""
        return (
            f"input {self.input:g}, cached {self.cached:g}, output {self.output:g} "
            "per million tokens"
        )


def parse_prices(text: str) -> Prices:
    """Prices from ``input=X,cached=Y,output=Z`` (``cached`` defaults to ``input``).

    >>> parse_prices("input=0.5,cached=0.05,output=1.5")
    Prices(input=0.5, cached=0.05, output=1.5)
    >>> parse_prices("output=2, input=1").cached
    1.0

    Raises:
        ConfigError: a part is not ``name=number``, a name is unknown or repeated, a price is
            negative, or ``input`` or ``output`` is missing.
    """
    values: dict[str, float] = {}
    for part in (p.strip() for p in text.split(",")):
        name, sep, number = part.partition("=")
        name = name.strip()
        if not sep or name not in ("input", "cached", "output"):
            raise ConfigError(
                f"--prices: {part!r} is not input=, cached= or output= with a number "
                "(e.g. input=0.5,cached=0.05,output=1.5)"
            )
        if name in values:
            raise ConfigError(f"--prices: {name} is given twice")
        try:
            value = float(number)
        except ValueError:
            raise ConfigError(f"--prices: {name}={number.strip()!r} is not a number") from None
        if not value >= 0:
            raise ConfigError(f"--prices: {name} must be >= 0, got {number.strip()}")
        values[name] = value
    missing = [n for n in ("input", "output") if n not in values]
    if missing:
        raise ConfigError(f"--prices: {' and '.join(missing)} missing (input=...,output=...)")
    return Prices(
        input=values["input"], cached=values.get("cached", values["input"]), output=values["output"]
    )


def billable_tokens(row: EpisodeRow) -> float:
    """Uncached prompt tokens plus completion tokens of one episode."""
    return row.prompt_tokens - (row.cached_tokens or 0) + row.completion_tokens


def billing_table(
    groups: Sequence[Group],
    comparisons: Sequence[Comparison],
    *,
    ci: ReductionInterval,
    prices: Prices | None = None,
) -> Table:
    """Raw and billable tokens (and cost) per episode of each group, and their reductions.

    Reductions are paired against the group's baseline on both-success tasks.
    """
    base_of = {id(c.method): c for c in comparisons}
    cost = prices.cost if prices is not None else None
    rows = tuple(_billing_row(g, base_of.get(id(g)), cost, ci) for g in groups)
    names = ["Raw token", "Billable token", *(["Cost"] if prices is not None else [])]
    notes = [
        "Billable tokens = uncached prompt tokens + completion tokens, per episode (mean ± SE). "
        "Calls that report no cached tokens count as uncached. Reductions are paired, on "
        "tasks both the method and its baseline solve, with 95% bootstrap intervals.",
        f"Cost under the price table: {prices.describe()}."
        if prices is not None
        else "Give --prices input=...,cached=...,output=... to add cost columns.",
    ]
    return Table(
        key="billable",
        title="Billable tokens and cost",
        columns=(
            Column("Model"),
            Column("Suite"),
            Column("Method"),
            Column("Episodes", "int"),
            Column("Calls reporting cache"),
            Column("Raw tokens / episode", "int"),
            Column("Billable tokens / episode", "int"),
            *((Column("Cost / 1k episodes", "num"),) if prices is not None else ()),
            *(
                Column(f"{name} {what}", "pct")
                for name in names
                for what in ("red. (both succ.)", "red. 95% CI")
            ),
        ),
        rows=rows,
        notes=tuple(notes),
    )


def _billing_row(
    g: Group, comparison: Comparison | None, cost: Metric | None, ci: ReductionInterval
) -> tuple[Cell, ...]:
    """One group's row: tokens (and cost) per episode, then each metric's paired reduction."""
    reporting = sum(r.calls_reporting_cache for r in g.rows)
    calls = sum(r.n_calls for r in g.rows)
    cells: list[Cell] = [
        g.model_label,
        g.key.suite,
        g.label,
        len(g.rows),
        f"{reporting}/{calls}",
        mean_se([tokens(r) for r in g.rows]),
        mean_se([billable_tokens(r) for r in g.rows]),
    ]
    metrics: list[Metric] = [tokens, billable_tokens]
    if cost is not None:
        cells.append(mean_se([1000 * cost(r) for r in g.rows]))
        metrics.append(cost)
    pairs = comparison.both_success if comparison is not None else ()
    for metric in metrics:
        if pairs:
            reduced = paired_reduction([metric(b) for b, _ in pairs],
                                       [metric(m) for _, m in pairs])  # fmt: skip
            cells += [reduced, ci(pairs, metric)]
        else:
            cells += [None, None]
    return tuple(cells)
