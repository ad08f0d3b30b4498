"""Savings as a user pays for them: billable tokens and cost under a price table.

Servers with prefix caching (and hosted APIs) charge cached prompt tokens less, or nothing, so a
skipped call saves less than its raw tokens when the calls that remain share its prefix. The
*billable tokens* of an episode are its uncached prompt tokens plus its completion tokens; its
*cost* under :class:`Prices` is ``(uncached x input + cached x cached + completion x output) / 1e6``
(prices per million tokens). Calls that report no cached tokens count as uncached.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from harecap.errors import ConfigError
from harecap.report.episodes import Comparison, EpisodeRow, Group, Metric, tokens
from harecap.report.episodes import billable_tokens as billable_tokens
from harecap.report.group_tables import GroupValue, per_group_table, reporting_cache
from harecap.report.metrics import mean_se, paired_reduction
from harecap.report.paired_tables import Pairs, ReductionInterval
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
    metrics: list[tuple[str, Metric]] = [("Raw token", tokens), ("Billable token", billable_tokens)]
    columns: list[tuple[Column, GroupValue]] = [
        (Column("Episodes", "int"), lambda g: len(g.rows)),
        (Column("Calls reporting cache"), reporting_cache),
        (Column("Raw tokens / episode", "int"), _per_episode(tokens)),
        (Column("Billable tokens / episode", "int"), _per_episode(billable_tokens)),
    ]
    if prices is not None:
        cost = prices.cost
        columns.append(
            (Column("Cost / 1k episodes", "num"), _per_episode(lambda r: 1000 * cost(r)))
        )
        metrics.append(("Cost", cost))
    for name, metric in metrics:
        reduced, interval = _reduction(base_of, metric, ci)
        columns += [(Column(f"{name} red. (both succ.)", "pct"), reduced),
                    (Column(f"{name} red. 95% CI", "pct"), interval)]  # fmt: skip
    notes = (
        "Billable tokens = uncached prompt tokens + completion tokens, per episode (mean ± SE). "
        "Calls that report no cached tokens count as uncached. Reductions are paired, on "
        "tasks both the method and its baseline solve, with 95% bootstrap intervals.",
        f"Cost under the price table: {prices.describe()}."
        if prices is not None
        else "Give --prices input=...,cached=...,output=... to add cost columns.",
    )
    return per_group_table(
        key="billable", title="Billable tokens and cost", groups=groups, columns=columns,
        notes=notes,
    )  # fmt: skip


def _per_episode(metric: Metric) -> GroupValue:
    return lambda g: mean_se([metric(r) for r in g.rows])


def _reduction(
    base_of: Mapping[int, Comparison], metric: Metric, ci: ReductionInterval
) -> tuple[GroupValue, GroupValue]:
    """The cells of a metric's paired reduction against the group's baseline, and its interval."""

    def pairs(g: Group) -> Pairs:
        comparison = base_of.get(id(g))
        return comparison.both_success if comparison is not None else ()

    def reduced(g: Group) -> Cell:
        p = pairs(g)
        return paired_reduction([metric(b) for b, _ in p], [metric(m) for _, m in p]) if p else None

    def interval(g: Group) -> Cell:
        p = pairs(g)
        return ci(p, metric) if p else None

    return reduced, interval
