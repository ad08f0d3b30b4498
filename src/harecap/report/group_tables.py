"""The tables with one row per group (method x suite x model): success, calls, tokens, endings.

Each table is a list of columns, each with the function that computes its cell from a group, so
a new column is one line (see :func:`per_group_table`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

from harecap.report.episodes import Comparison, EpisodeRow, Group, billable_tokens
from harecap.report.metrics import mean, paired_reduction, proportion
from harecap.report.tables import Cell, Column, Table, texts
from harecap.stats import ratio

GroupValue = Callable[[Group], Cell]
"""Computes one cell of a group's row."""

Count = Literal["n_calls", "n_grounding_calls", "n_rule_fires", "n_shortcuts", "n_plan_reflexes",
                "prompt_tokens", "calls_reporting_cache"]  # fmt: skip
"""An integer field of :class:`EpisodeRow` that the tables add up."""

GROUP_COLUMNS = texts("Model", "Suite", "Method")
"""The columns that name the group; every per-group table starts with them."""


def per_group_table(
    *,
    key: str,
    title: str,
    groups: Sequence[Group],
    columns: Sequence[tuple[Column, GroupValue]],
    notes: tuple[str, ...] = (),
) -> Table:
    """One row per group: its model, suite and method, then one cell per entry of ``columns``."""
    return Table(
        key=key,
        title=title,
        columns=(*GROUP_COLUMNS, *(column for column, _ in columns)),
        rows=tuple(
            (g.model_label, g.key.suite, g.label, *(value(g) for _, value in columns))
            for g in groups
        ),
        notes=notes,
    )


def success_table(groups: Sequence[Group]) -> Table:
    """Paper Table 1: success rate per method (rows) and suite (columns), mean ± SE (n)."""
    suites = sorted({g.key.suite for g in groups})
    lines: dict[tuple[str, int, str], dict[str, Cell]] = {}
    errored: dict[tuple[str, int, str], int] = {}
    for g in groups:
        line = lines.setdefault((g.model_label, g.key.rank, g.label), {})
        line[g.key.suite] = proportion(_successes(g), len(g.rows)) if g.rows else None
        errored[g.model_label, g.key.rank, g.label] = (
            errored.get((g.model_label, g.key.rank, g.label), 0) + g.errored
        )
    rows = tuple(
        (model, label, *(cells.get(s) for s in suites), errored[model, rank, label])
        for (model, rank, label), cells in sorted(lines.items())
    )
    return Table(
        key="success",
        title="Success rate (all tasks)",
        columns=(
            *texts("Model", "Method"),
            *(Column(s, "pct") for s in suites),
            Column("Errored (not scored)", "int"),
        ),
        rows=rows,
        notes=(
            "Mean ± binomial standard error, n = scored episodes.",
            ERRORED_NOTE,
        ),
    )


def composition_table(groups: Sequence[Group]) -> Table:
    """Paper Figure 1: the share of strict leaf grounding calls, on successes and on all.

    When a group used plan reflexes, two more columns count the DOWN calls they saved.
    """
    planned = any(r.n_plan_reflexes for g in groups for r in g.rows)
    plans: tuple[tuple[Column, GroupValue], ...] = (
        (
            Column("DOWN calls saved by plan reflexes (succ.)", "int"),
            lambda g: _total(_wins(g), "n_plan_reflexes"),
        ),
        (Column("Plan reflex share (succ.)", "pct"), lambda g: plan_reflex_share(_wins(g))),
    )
    return per_group_table(
        key="call_composition",
        title="Call composition: strict leaf grounding calls",
        groups=groups,
        columns=(
            (Column("Successes", "int"), _successes),
            (Column("Calls (succ.)", "int"), lambda g: _total(_wins(g), "n_calls")),
            (
                Column("Grounding calls (succ.)", "int"),
                lambda g: _total(_wins(g), "n_grounding_calls"),
            ),
            (Column("Grounding share (succ.)", "pct"), lambda g: grounding_share(_wins(g))),
            (Column("Grounding share (all)", "pct"), lambda g: grounding_share(g.rows)),
            (Column("Rule fires / episode", "num"), lambda g: _per_episode(g, "n_rule_fires")),
            (Column("Shortcuts / episode", "num"), lambda g: _per_episode(g, "n_shortcuts")),
            *(plans if planned else ()),
        ),
        notes=(
            "A strict leaf grounding call is a down/init call whose reply is one valid action "
            "(llm_call.grounding). Shares pool the calls of all episodes of the group.",
            *((PLAN_NOTE,) if planned else ()),
        ),
    )


PLAN_NOTE = (
    "A plan reflex reuses a learned decomposition at a non-leaf node instead of its DOWN call "
    "(grounder.plan_reflexes); its share is over LLM calls plus plan reflexes."
)


def reporting_cache(g: Group) -> Cell:
    """``reporting/calls``: how many of the group's calls reported cached tokens."""
    return f"{_total(g.rows, 'calls_reporting_cache')}/{_total(g.rows, 'n_calls')}"


def per_success_table(groups: Sequence[Group]) -> Table:
    """Tokens and calls spent per solved task, over all episodes (failures included)."""
    return per_group_table(
        key="per_success",
        title="Tokens per success",
        groups=groups,
        columns=(
            (Column("Episodes", "int"), lambda g: len(g.rows)),
            (Column("Successes", "int"), _successes),
            (Column("Tokens", "int"), _all_tokens),
            (Column("Tokens / success", "int"), lambda g: ratio(_all_tokens(g), _successes(g))),
            (
                Column("Calls / success", "num"),
                lambda g: ratio(_total(g.rows, "n_calls"), _successes(g)),
            ),
        ),
        notes=("All tokens of all episodes (failures included) over the number of successes.",),
    )


def cache_table(groups: Sequence[Group], comparisons: Sequence[Comparison]) -> Table:
    """Prompt tokens split into cached and uncached where the server reports cached tokens."""
    base_of = {id(c.method): c for c in comparisons}

    def reduction(g: Group) -> Cell:
        comparison = base_of.get(id(g))
        if comparison is None or _cached(g) is None:
            return None
        pairs = comparison.both_success
        reported = all(b.cached_tokens is not None and m.cached_tokens is not None
                       for b, m in pairs)  # fmt: skip
        if not (pairs and reported):
            return None
        return paired_reduction(
            [billable_tokens(b) for b, _ in pairs], [billable_tokens(m) for _, m in pairs]
        )

    return per_group_table(
        key="cached_tokens",
        title="Prompt tokens: cached and uncached",
        groups=groups,
        columns=(
            (Column("Prompt tokens", "int"), _prompt),
            (Column("Cached", "int"), _cached),
            (Column("Uncached", "int"), _uncached),
            (Column("Cached share", "pct"), _cached_share),
            (Column("Calls reporting cache"), reporting_cache),
            (Column("Uncached+completion reduction (both succ.)", "pct"), reduction),
        ),
        notes=(
            "n/a: the server reported no cached tokens. Calls that report none count as "
            "uncached. The last column is the paired reduction of tokens net of the prefix "
            "cache (uncached prompt plus completion) on both-success tasks.",
        ),
    )


ENDINGS = (
    "goal",
    "max_steps",
    "agent_done",
    "max_calls",
    "max_tokens",
    "parse_error",
    "invalid_action",
)
"""The terminations the endings table counts in columns of their own (besides ``error``, whose
episodes are not rows)."""

ERRORED_NOTE = (
    "Errored episodes (termination error: the model server or the harness failed, not the "
    "agent) are not scored: they are counted in their own column and left out of success, "
    "cost and every paired table; `harecap run --retry-errors` plays them again."
)


def endings_table(groups: Sequence[Group]) -> Table:
    """How episodes ended, per group, and how many never finished."""
    counts: tuple[tuple[str, GroupValue], ...] = (
        ("Scored", lambda g: len(g.rows)),
        *((t, _ending_count(t)) for t in ENDINGS),
        ("error", lambda g: g.errored),
        ("other", _other_endings),
        ("failed calls", lambda g: g.failed_calls),
        ("unfinished", lambda g: g.unfinished),
    )
    return per_group_table(
        key="endings",
        title="How episodes ended",
        groups=groups,
        columns=[(Column(name, "int"), count) for name, count in counts],
    )


def grounding_share(rows: Sequence[EpisodeRow]) -> float | None:
    """Strict leaf grounding calls over all calls, pooled over ``rows``."""
    return ratio(_total(rows, "n_grounding_calls"), _total(rows, "n_calls"))


def plan_reflex_share(rows: Sequence[EpisodeRow]) -> float | None:
    """DOWN calls saved by plan reflexes over LLM calls plus plan reflexes, pooled over ``rows``.

    ``0.0`` when no plan reflex fired; ``None`` without any call or reflex.
    """
    saved = _total(rows, "n_plan_reflexes")
    return ratio(saved, _total(rows, "n_calls") + saved)


# -- cells -------------------------------------------------------------------------------------


def _wins(g: Group) -> list[EpisodeRow]:
    return [r for r in g.rows if r.success]


def _successes(g: Group) -> int:
    return sum(r.success for r in g.rows)


def _total(rows: Sequence[EpisodeRow], field: Count) -> int:
    return sum(int(getattr(r, field)) for r in rows)


def _per_episode(g: Group, field: Count) -> float | None:
    return mean([float(getattr(r, field)) for r in g.rows]) if g.rows else None


def _all_tokens(g: Group) -> int:
    return sum(r.total_tokens for r in g.rows)


def _prompt(g: Group) -> int:
    return _total(g.rows, "prompt_tokens")


def _cached(g: Group) -> int | None:
    values = [r.cached_tokens for r in g.rows if r.cached_tokens is not None]
    return sum(values) if values else None


def _uncached(g: Group) -> int | None:
    cached = _cached(g)
    return _prompt(g) - cached if cached is not None else None


def _cached_share(g: Group) -> float | None:
    cached = _cached(g)
    return ratio(cached, _prompt(g)) if cached is not None else None


def _ending_count(termination: str) -> GroupValue:
    return lambda g: sum(r.termination == termination for r in g.rows)


def _other_endings(g: Group) -> int:
    return sum(r.termination not in ENDINGS for r in g.rows)
