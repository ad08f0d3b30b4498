"""The paper's published figures beside a report's own: the reproduction scoreboard.

``published.json`` (package data) holds every number of the paper's results tables, each with
its table, model, suite, method, support threshold and scope (all tasks, both-success tasks of
a comparison at support m, or the successful episodes). Where a report's groups match rows
(same suite, method and m; the model named with ``model=`` or matched by name), the scoreboard
table gives the published value, ours with its 95% interval, the difference and whether the
published value lies inside our interval.
"""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from typing import Any

from harecap.report.episodes import Comparison, EpisodeRow, Group, calls, tokens
from harecap.report.group_tables import grounding_share
from harecap.report.metrics import (
    Interval,
    bootstrap_reduction,
    mean,
    paired_reduction,
    standard_error,
)
from harecap.report.tables import Cell, Column, Format, Shown, Table, texts
from harecap.stats import wilson_interval

PAPER_MODELS = ("qwen3.5-27b", "qwen3.5-9b", "gemma4-26b")
"""The models of the paper's tables, by their key in ``published.json``."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Published:
    """One number of the paper."""

    table: str
    model: str
    suite: str
    method: str
    support: int | None
    scope: str
    """``all`` tasks, ``both_success`` tasks of the comparison at ``support``, or the
    ``successful`` episodes."""
    metric: str
    value: float


@functools.cache
def _document() -> dict[str, Any]:
    text = resources.files("harecap.report").joinpath("published.json").read_text("utf-8")
    document: dict[str, Any] = json.loads(text)
    return document


def published() -> tuple[Published, ...]:
    """Every row of ``published.json``."""
    return tuple(Published(**row) for row in _document()["rows"])


def library_size() -> dict[str, Any]:
    """The paper's Robotouille library: its rules and the successful trajectories behind it."""
    return dict(_document()["library"])


def paper_model(name: str) -> str | None:
    """The paper's key for a served model name, if it is one of the paper's models.

    >>> paper_model("Qwen/Qwen3.5-27B-FP8"), paper_model("google/gemma-4-26b-it")
    ('qwen3.5-27b', 'gemma4-26b')
    >>> paper_model("Qwen/Qwen3.5-2B"), paper_model("sim:default")
    (None, None)

    The simulated LLM with a profile fitted to one of them (``sim:qwen3.5-27b``) matches it too;
    its rows are labelled simulated.
    """
    squeezed = _squeeze(name.removeprefix("sim:").rsplit("/", 1)[-1])
    for key in PAPER_MODELS:
        if squeezed.startswith(_squeeze(key)) and not squeezed[len(_squeeze(key)) :][:1].isdigit():
            return key
    return None


def _squeeze(name: str) -> str:
    return re.sub(r"[^a-z0-9.]", "", name.lower())


FORMATS: dict[str, Format] = {
    "success_rate": "pct",
    "token_reduction": "pct",
    "call_reduction": "pct",
    "grounding_share": "pct",
    "avg_tokens": "int",
    "both_success_n": "int",
    "avg_calls": "num",
}
"""How the scoreboard shows each metric's values: rates and shares as percentages."""

Ours = tuple[float | None, Interval | None]
"""Our value of a metric and its 95% interval (either may be missing)."""


def scoreboard_table(
    groups: Sequence[Group],
    comparisons: Sequence[Comparison],
    *,
    model: str | None = None,
    resamples: int = 2000,
    seed: int = 0,
) -> Table | None:
    """The paper's rows that the report's groups reproduce, beside ours; None if none match.

    ``model`` names the paper's model to compare with (one of :data:`PAPER_MODELS`); by
    default each group is compared with the model its name matches (:func:`paper_model`).
    """
    rows: list[tuple[Cell, ...]] = []
    simulated = False
    for figure in published():
        for ours, group in _ours(figure, groups, comparisons, model, resamples, seed):
            simulated = simulated or group.key.simulated
            rows.append(_row(figure, group, ours))
    if not rows:
        return None
    notes = [
        "The paper's published value beside ours on the same benchmark, method and support "
        "threshold m. Intervals: Wilson for success rates, mean ± 1.96 SE for averages, paired "
        "bootstrap for reductions; 'Inside' says whether the published value lies in ours. "
        "The difference of two percentages is in percentage points.",
    ]
    if simulated:
        notes.append(
            "[SIMULATED] rows compare harecap's simulated LLM with the paper's model: a check "
            "of the simulator, not a reproduction."
        )
    return Table(
        key="paper",
        title="The paper's figures beside ours",
        columns=(
            *texts("Paper table", "Paper model", "Our model", "Suite", "Method", "m", "Metric"),
            Column("Published", "num"),
            Column("Ours", "num"),
            Column("Ours 95% CI", "num"),
            Column("Difference", "num"),
            Column("Inside"),
        ),
        rows=tuple(rows),
        notes=tuple(notes),
    )


def _row(figure: Published, group: Group, ours: Ours) -> tuple[Cell, ...]:
    value, interval = ours
    inside = "n/a"
    if interval is not None:
        inside = "yes" if interval.low <= figure.value <= interval.high else "no"
    fmt = FORMATS.get(figure.metric, "num")
    return (
        figure.table,
        figure.model,
        group.model_label,
        figure.suite,
        group.label,
        figure.support,
        figure.metric,
        Shown(figure.value, fmt),
        Shown(value, fmt),
        Shown(interval, fmt),
        Shown(None if value is None else value - figure.value, fmt),
        inside,
    )


def _ours(
    figure: Published,
    groups: Sequence[Group],
    comparisons: Sequence[Comparison],
    model: str | None,
    resamples: int,
    seed: int,
) -> list[tuple[Ours, Group]]:
    """Our value of ``figure`` for every group (or comparison) that reproduces it."""

    def matches(group: Group) -> bool:
        wanted = model if model is not None else paper_model(group.key.model)
        return (
            wanted == figure.model
            and group.key.suite == figure.suite
            and group.method == figure.method
            and (figure.scope != "all" or figure.method != "harecap" or
                 group.support == figure.support)
            and "held-out" not in group.label
        )  # fmt: skip

    if figure.scope == "both_success":
        found = []
        for c in comparisons:
            side = c.baseline if figure.method == "recap" else c.method
            if (
                c.method.support == figure.support
                and c.method.method == "harecap"
                and matches(side)
            ):
                found.append((_both_success(figure, c, resamples, seed), side))
        return found
    picked = [g for g in groups if matches(g) and g.rows]
    if figure.scope == "successful":
        return [((grounding_share([r for r in g.rows if r.success]), None), g) for g in picked]
    if figure.metric in ("token_reduction", "call_reduction"):
        return [
            (_reduction(figure.metric, c.pairs, resamples, seed), c.method)
            for c in comparisons
            if any(c.method is g for g in picked)
        ]
    return [(_all_tasks(figure.metric, g.rows), g) for g in picked]


def _all_tasks(metric: str, rows: Sequence[EpisodeRow]) -> Ours:
    if metric == "success_rate":
        return _wilson(sum(r.success for r in rows), len(rows))
    measure: Callable[[EpisodeRow], float] = tokens if metric == "avg_tokens" else calls
    return _mean_interval([measure(r) for r in rows])


def _both_success(figure: Published, c: Comparison, resamples: int, seed: int) -> Ours:
    """A both-success figure of comparison ``c``: the count, a side's average, a reduction."""
    pairs = c.both_success
    if figure.metric == "both_success_n":
        return float(len(pairs)), None
    if figure.metric in ("token_reduction", "call_reduction"):
        return _reduction(figure.metric, pairs, resamples, seed)
    measure: Callable[[EpisodeRow], float] = tokens if figure.metric == "avg_tokens" else calls
    side = 0 if figure.method == "recap" else 1  # (baseline, method) pairs
    return _mean_interval([measure(pair[side]) for pair in pairs])


def _reduction(
    metric: str, pairs: Sequence[tuple[EpisodeRow, EpisodeRow]], resamples: int, seed: int
) -> Ours:
    measure: Callable[[EpisodeRow], float] = tokens if metric == "token_reduction" else calls
    base = [measure(b) for b, _ in pairs]
    meth = [measure(m) for _, m in pairs]
    if not pairs:
        return None, None
    return paired_reduction(base, meth), bootstrap_reduction(
        base, meth, resamples=resamples, seed=seed
    )


def _wilson(successes: int, n: int) -> Ours:
    found = wilson_interval(successes, n, z=1.96)
    return (None, None) if found is None else (successes / n, Interval(*found))


def _mean_interval(values: Sequence[float]) -> Ours:
    if not values:
        return None, None
    m = mean(values)
    if len(values) < 2:
        return m, None
    se = standard_error(values)
    return m, Interval(m - 1.96 * se, m + 1.96 * se)
