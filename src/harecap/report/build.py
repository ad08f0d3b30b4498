"""Build a report from run directories: the paper's tables, better statistics, files and plots.

``build_report(paths)`` reads trajectories only (:func:`harecap.trajectory.read_episodes`) and
returns a :class:`Report`; ``write_report`` saves it as Markdown, CSV, LaTeX and PNG files.
See ``docs/report.md`` for every table and how to read it.
"""

from __future__ import annotations

import csv
import io
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from harecap.report.episodes import Comparison, EpisodeRow, Group, compare, group_episodes
from harecap.report.metrics import (
    bootstrap_reduction,
    mcnemar_exact,
    mean,
    mean_se,
    paired_reduction,
    proportion,
    ratio,
)
from harecap.report.tables import Cell, Column, Table
from harecap.trajectory import read_episodes

SIMULATED_BANNER = (
    "SIMULATED MODEL: rows marked [SIMULATED] come from harecap's simulated LLM, not from a "
    "language model. They exercise the pipeline; never report them as a model's results."
)

Metric = Callable[[EpisodeRow], float]


def _tokens(row: EpisodeRow) -> float:
    return row.total_tokens


def _calls(row: EpisodeRow) -> float:
    return row.n_calls


@dataclass(frozen=True, slots=True, kw_only=True)
class Report:
    """The tables of a report and the groups and comparisons they were computed from."""

    tables: tuple[Table, ...]
    groups: tuple[Group, ...]
    comparisons: tuple[Comparison, ...]
    simulated: bool
    """True when any group comes from the simulated model."""
    notes: tuple[str, ...] = ()
    seed: int = 0
    resamples: int = 2000

    def table(self, key: str) -> Table:
        """The table with this key."""
        return next(t for t in self.tables if t.key == key)

    def to_markdown(self) -> str:
        """The whole report as one Markdown document."""
        parts = ["# harecap report", ""]
        if self.simulated:
            parts += [f"> **{SIMULATED_BANNER}**", ""]
        parts += [f"- {note}" for note in self.notes]
        if self.notes:
            parts.append("")
        parts += [part for t in self.tables for part in (t.to_markdown(), "")]
        return "\n".join(parts).rstrip() + "\n"


def build_report(
    paths: Sequence[Path],
    *,
    baselines: Sequence[Path] = (),
    seed: int = 0,
    resamples: int = 2000,
) -> Report:
    """Read the episodes under ``paths`` (and ``baselines``) and compute every table.

    Args:
        paths: Run directories or episode files.
        baselines: Run directories whose groups are the baselines; by default the ``recap``
            groups are.
        seed: Seed of the bootstrap resampling (the report is deterministic given it).
        resamples: Bootstrap resamples per interval.
    """
    episodes = read_episodes(run_dirs([*paths, *baselines]))
    groups = group_episodes(episodes, baseline_paths=baselines)
    comparisons = compare(groups)
    simulated = any(g.key.simulated for g in groups)

    def ci(pairs: Sequence[tuple[EpisodeRow, EpisodeRow]], metric: Metric) -> Cell:
        return bootstrap_reduction(
            [metric(b) for b, _ in pairs],
            [metric(m) for _, m in pairs],
            resamples=resamples,
            seed=seed,
        )

    tables: tuple[Table, ...] = (
        success_table(groups),
        cost_table(comparisons, both_success=True, ci=ci),
        cost_table(comparisons, both_success=False, ci=ci),
        composition_table(groups),
        per_success_table(groups),
        cache_table(groups, comparisons),
        paired_tests_table(comparisons),
        endings_table(groups),
    )
    if simulated:
        tables = tuple(_with_note(t, SIMULATED_BANNER) for t in tables)
    notes = _notes(groups, comparisons, seed=seed, resamples=resamples)
    return Report(
        tables=tables,
        groups=tuple(groups),
        comparisons=tuple(comparisons),
        simulated=simulated,
        notes=notes,
        seed=seed,
        resamples=resamples,
    )


def run_dirs(paths: Sequence[Path]) -> list[Path]:
    """Expand folders of run directories (an experiment folder) into the run directories.

    A run directory (it holds ``episodes/``) and a file are kept as given; any other folder
    is replaced by the run directories below it, so the moved-aside files in ``interrupted/``
    and ``replaced/`` and the ``results.jsonl`` tables are never read as trajectories. A folder
    with no run directory below it is kept (it may hold bare episode files).
    """
    expanded: list[Path] = []
    for path in paths:
        if path.is_dir() and not (path / "episodes").is_dir():
            found = sorted(p.parent for p in path.rglob("episodes") if p.is_dir())
            expanded.extend(found or [path])
        else:
            expanded.append(path)
    return expanded


def _with_note(table: Table, note: str) -> Table:
    return Table(
        key=table.key,
        title=table.title,
        columns=table.columns,
        rows=table.rows,
        notes=(*table.notes, note),
    )


def _notes(
    groups: Sequence[Group], comparisons: Sequence[Comparison], *, seed: int, resamples: int
) -> tuple[str, ...]:
    notes = [
        f"{sum(len(g.rows) for g in groups)} finished episodes in {len(groups)} groups "
        "(method x suite x model).",
        f"Intervals: paired percentile bootstrap over tasks, {resamples} resamples, seed {seed}.",
    ]
    for group in groups:
        if group.unfinished:
            notes.append(
                f"'{group.label}' on {group.key.suite}: {group.unfinished} unfinished episodes "
                "(killed before episode_end) are left out; resume the run to finish them."
            )
    compared = {id(c.method) for c in comparisons}
    for group in groups:
        if not group.baseline and id(group) not in compared:
            notes.append(
                f"'{group.label}' on {group.key.suite} has no baseline run of the same suite and "
                "model, so it appears in no paired table."
            )
    return tuple(notes)


# -- tables ------------------------------------------------------------------------------------


def success_table(groups: Sequence[Group]) -> Table:
    """Paper Table 1: success rate per method (rows) and suite (columns), mean ± SE (n)."""
    suites = sorted({g.key.suite for g in groups})
    lines: dict[tuple[str, int, str], dict[str, Cell]] = {}
    for g in groups:
        line = lines.setdefault((g.model_label, g.key.rank, g.label), {})
        line[g.key.suite] = proportion(sum(r.success for r in g.rows), len(g.rows))
    rows = tuple(
        (model, label, *(cells.get(s) for s in suites))
        for (model, _, label), cells in sorted(lines.items())
    )
    return Table(
        key="success",
        title="Success rate (all tasks)",
        columns=(Column("Model"), Column("Method"), *(Column(s, "pct") for s in suites)),
        rows=rows,
        notes=("Mean ± binomial standard error, n = finished episodes.",),
    )


def cost_table(
    comparisons: Sequence[Comparison],
    *,
    both_success: bool,
    ci: Callable[[Sequence[tuple[EpisodeRow, EpisodeRow]], Metric], Cell],
) -> Table:
    """Paper Tables 2 and 4 (``both_success``) or the same cost table on all shared tasks.

    Two rows per comparison: the baseline's averages and the method's, with the reduction of
    average tokens and calls and its paired bootstrap interval.
    """
    rows: list[tuple[Cell, ...]] = []
    ordered = sorted(comparisons, key=_comparison_order)
    for c in ordered:
        pairs = c.both_success if both_success else c.pairs
        base = [b for b, _ in pairs]
        meth = [m for _, m in pairs]
        support: Cell = c.method.support if c.method.support is not None else ""
        shared: tuple[Cell, ...] = (c.method.model_label, c.method.key.suite, support)
        count: Cell = len(pairs)
        accuracy: tuple[Cell, ...] = ()
        if not both_success:
            accuracy = (proportion(sum(r.success for r in base), len(base)),)
        rows.append(
            (
                *shared,
                c.baseline.label,
                count,
                *accuracy,
                mean_se([_tokens(r) for r in base]),
                "",
                "",
                mean_se([_calls(r) for r in base]),
                "",
                "",
            )
        )
        if not both_success:
            accuracy = (proportion(sum(r.success for r in meth), len(meth)),)
        rows.append(
            (
                *shared,
                c.method.label,
                count,
                *accuracy,
                mean_se([_tokens(r) for r in meth]),
                paired_reduction([_tokens(r) for r in base], [_tokens(r) for r in meth]),
                ci(pairs, _tokens),
                mean_se([_calls(r) for r in meth]),
                paired_reduction([_calls(r) for r in base], [_calls(r) for r in meth]),
                ci(pairs, _calls),
            )
        )
    columns = (
        Column("Model"),
        Column("Suite"),
        Column("Support"),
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
        columns=columns,
        rows=tuple(rows),
        notes=(
            "Tokens are prompt plus completion tokens per episode, mean ± SE. Reduction = "
            "1 - mean(method) / mean(baseline) over the same tasks.",
            note,
        ),
    )


def _comparison_order(c: Comparison) -> tuple[str, str, int, str]:
    key = c.method.key
    return (key.suite, key.model, c.method.support or 0, c.method.label)


def composition_table(groups: Sequence[Group]) -> Table:
    """Paper Figure 1: the share of strict leaf grounding calls, on successes and on all."""
    rows: list[tuple[Cell, ...]] = []
    for g in groups:
        wins = [r for r in g.rows if r.success]
        calls_won = sum(r.n_calls for r in wins)
        grounding_won = sum(r.n_grounding_calls for r in wins)
        rows.append(
            (
                g.model_label,
                g.key.suite,
                g.label,
                len(wins),
                calls_won,
                grounding_won,
                ratio(grounding_won, calls_won),
                ratio(sum(r.n_grounding_calls for r in g.rows), sum(r.n_calls for r in g.rows)),
                mean([r.n_rule_fires for r in g.rows]) if g.rows else None,
                mean([r.n_shortcuts for r in g.rows]) if g.rows else None,
            )
        )
    return Table(
        key="call_composition",
        title="Call composition: strict leaf grounding calls",
        columns=(
            Column("Model"),
            Column("Suite"),
            Column("Method"),
            Column("Successes", "int"),
            Column("Calls (succ.)", "int"),
            Column("Grounding calls (succ.)", "int"),
            Column("Grounding share (succ.)", "pct"),
            Column("Grounding share (all)", "pct"),
            Column("Rule fires / episode", "num"),
            Column("Shortcuts / episode", "num"),
        ),
        rows=tuple(rows),
        notes=(
            "A strict leaf grounding call is a down/init call whose reply is one valid action "
            "(llm_call.grounding). Shares pool the calls of all episodes of the group.",
        ),
    )


def per_success_table(groups: Sequence[Group]) -> Table:
    """Tokens and calls spent per solved task, over all episodes (failures included)."""
    rows: list[tuple[Cell, ...]] = []
    for g in groups:
        wins = sum(r.success for r in g.rows)
        tokens = sum(r.total_tokens for r in g.rows)
        calls = sum(r.n_calls for r in g.rows)
        rows.append(
            (g.model_label, g.key.suite, g.label, len(g.rows), wins, tokens,
             ratio(tokens, wins), ratio(calls, wins))
        )  # fmt: skip
    return Table(
        key="per_success",
        title="Tokens per success",
        columns=(
            Column("Model"),
            Column("Suite"),
            Column("Method"),
            Column("Episodes", "int"),
            Column("Successes", "int"),
            Column("Tokens", "int"),
            Column("Tokens / success", "int"),
            Column("Calls / success", "num"),
        ),
        rows=tuple(rows),
        notes=("All tokens of all episodes (failures included) over the number of successes.",),
    )


def cache_table(groups: Sequence[Group], comparisons: Sequence[Comparison]) -> Table:
    """Prompt tokens split into cached and uncached where the server reports cached tokens."""
    base_of = {id(c.method): c for c in comparisons}
    rows: list[tuple[Cell, ...]] = []
    for g in groups:
        prompt = sum(r.prompt_tokens for r in g.rows)
        calls = sum(r.n_calls for r in g.rows)
        reporting = sum(r.calls_reporting_cache for r in g.rows)
        cached_values = [r.cached_tokens for r in g.rows if r.cached_tokens is not None]
        cached = sum(cached_values) if cached_values else None
        uncached = prompt - cached if cached is not None else None
        comparison = base_of.get(id(g))
        reduction_cell: Cell = None
        if comparison is not None and cached is not None:
            pairs = comparison.both_success
            reported = all(b.cached_tokens is not None and m.cached_tokens is not None
                           for b, m in pairs)  # fmt: skip
            if pairs and reported:
                reduction_cell = paired_reduction(
                    [_billable(b) for b, _ in pairs], [_billable(m) for _, m in pairs]
                )
        rows.append(
            (g.model_label, g.key.suite, g.label, prompt, cached, uncached,
             ratio(cached, prompt) if cached is not None else None,
             f"{reporting}/{calls}", reduction_cell)
        )  # fmt: skip
    return Table(
        key="cached_tokens",
        title="Prompt tokens: cached and uncached",
        columns=(
            Column("Model"),
            Column("Suite"),
            Column("Method"),
            Column("Prompt tokens", "int"),
            Column("Cached", "int"),
            Column("Uncached", "int"),
            Column("Cached share", "pct"),
            Column("Calls reporting cache"),
            Column("Uncached+completion reduction (both succ.)", "pct"),
        ),
        rows=tuple(rows),
        notes=(
            "n/a: the server reported no cached tokens. Calls that report none count as "
            "uncached. The last column is the paired reduction of tokens net of the prefix "
            "cache (uncached prompt plus completion) on both-success tasks.",
        ),
    )


def _billable(row: EpisodeRow) -> float:
    return row.prompt_tokens - (row.cached_tokens or 0) + row.completion_tokens


def paired_tests_table(comparisons: Sequence[Comparison]) -> Table:
    """McNemar's exact test on success over the tasks both runs played."""
    rows: list[tuple[Cell, ...]] = []
    for c in comparisons:
        counts = Counter((b.success, m.success) for b, m in c.pairs)
        only_base, only_method = counts[(True, False)], counts[(False, True)]
        n = len(c.pairs)
        delta = (counts[(False, True)] - counts[(True, False)]) / n if n else None
        rows.append(
            (c.method.model_label, c.method.key.suite, f"{c.method.label} vs {c.baseline.label}",
             n, counts[(True, True)], only_base, only_method, counts[(False, False)], delta,
             mcnemar_exact(only_base, only_method))
        )  # fmt: skip
    return Table(
        key="paired_tests",
        title="Success on the same tasks: McNemar's exact test",
        columns=(
            Column("Model"),
            Column("Suite"),
            Column("Comparison"),
            Column("Pairs", "int"),
            Column("Both solve", "int"),
            Column("Only baseline", "int"),
            Column("Only method", "int"),
            Column("Neither", "int"),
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


_ENDINGS = ("goal", "max_steps", "agent_done", "max_calls", "max_tokens", "parse_error", "error")


def endings_table(groups: Sequence[Group]) -> Table:
    """How episodes ended, per group, and how many never finished."""
    rows: list[tuple[Cell, ...]] = []
    for g in groups:
        counts = Counter(r.termination for r in g.rows)
        other = sum(n for t, n in counts.items() if t not in _ENDINGS)
        rows.append(
            (g.model_label, g.key.suite, g.label, len(g.rows), *(counts[t] for t in _ENDINGS),
             other, g.unfinished)
        )  # fmt: skip
    return Table(
        key="endings",
        title="How episodes ended",
        columns=(
            Column("Model"),
            Column("Suite"),
            Column("Method"),
            Column("Finished", "int"),
            *(Column(t, "int") for t in _ENDINGS),
            Column("other", "int"),
            Column("unfinished", "int"),
        ),
        rows=tuple(rows),
    )


# -- files -------------------------------------------------------------------------------------


def episodes_csv(groups: Sequence[Group]) -> str:
    """Every finished episode as one CSV row (for analyses of your own)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(
        ["suite", "model", "simulated", "method", "label", "support", "task_id", "sample_index",
         "success", "termination", "steps", "n_calls", "n_grounding_calls", "n_rule_fires",
         "n_shortcuts", "prompt_tokens", "completion_tokens", "cached_tokens", "path"]
    )  # fmt: skip
    for g in groups:
        for r in g.rows:
            writer.writerow(
                [r.suite, r.model, r.simulated, r.method, r.label,
                 "" if r.support is None else r.support, r.task_id, r.sample_index, r.success,
                 r.termination, r.steps, r.n_calls, r.n_grounding_calls, r.n_rule_fires,
                 r.n_shortcuts, r.prompt_tokens, r.completion_tokens,
                 "" if r.cached_tokens is None else r.cached_tokens, r.path]
            )  # fmt: skip
    return out.getvalue()


def write_report(report: Report, out_dir: Path, *, plots: bool = True) -> list[Path]:
    """Write ``report.md``, a CSV and a LaTeX file per table, ``episodes.csv`` and PNG plots.

    Returns:
        The files written.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def put(name: str, text: str) -> None:
        path = out_dir / name
        path.write_text(text, encoding="utf-8")
        written.append(path)

    put("report.md", report.to_markdown())
    for table in report.tables:
        put(f"{table.key}.csv", table.to_csv())
        put(f"{table.key}.tex", table.to_latex())
    put("episodes.csv", episodes_csv(report.groups))
    if plots:
        from harecap.report.plots import write_plots  # matplotlib loads only when plotting

        written.extend(write_plots(report, out_dir))
    return written
