"""Build a report from run directories: the paper's tables, better statistics, files and plots.

``build_report(paths)`` reads trajectories only (:func:`harecap.trajectory.read_episodes`) and
returns a :class:`~harecap.report.document.Report`; ``write_report`` saves it as Markdown, CSV,
LaTeX and PNG files. The tables are built in :mod:`harecap.report.group_tables` (one row per
group) and :mod:`harecap.report.paired_tables` (a group against its baseline). See
``docs/report.md`` for every table and how to read it.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from pathlib import Path

from harecap.errors import ConfigError, HarecapError
from harecap.escape import csv_cell
from harecap.files import write_atomic
from harecap.report.billing import Prices, billing_table
from harecap.report.document import SIMULATED_BANNER, Report
from harecap.report.episodes import Comparison, Group, Metric, compare, group_episodes
from harecap.report.group_tables import (
    cache_table,
    composition_table,
    endings_table,
    per_success_table,
    success_table,
)
from harecap.report.links import episodes_table
from harecap.report.metrics import bootstrap_reduction
from harecap.report.paired_tables import Pairs, cost_table, paired_tests_table
from harecap.report.published import PAPER_MODELS, scoreboard_table
from harecap.report.risk_curve import RiskCurve
from harecap.report.risk_table import with_risk
from harecap.report.tables import Cell, Table
from harecap.trajectory import Episode, UsageSources, read_episodes

RiskHook = Callable[[Sequence[Episode]], tuple[Sequence[RiskCurve], Sequence[str]]]
"""Risk-coverage curves (and notes on runs left out) from a report's episodes."""


def build_report(
    paths: Sequence[Path],
    *,
    baselines: Sequence[Path] = (),
    seed: int = 0,
    resamples: int = 2000,
    prices: Prices | None = None,
    view: str | None = None,
    risk: RiskHook | None = None,
    paper_model: str | None = None,
) -> Report:
    """Read the episodes under ``paths`` (and ``baselines``) and compute every table.

    Args:
        paths: Run directories or episode files.
        baselines: Run directories whose groups are the baselines; by default the ``recap``
            groups are.
        seed: Seed of the bootstrap resampling (the report is deterministic given it).
        resamples: Bootstrap resamples per interval.
        prices: A price table; adds cost columns to the billable-tokens table.
        view: The ``index.html`` of a ``harecap view`` site, as the report folder links to it
            (e.g. ``../view/index.html``); adds a table of episodes linking into it.
        risk: Computes risk-coverage curves from the episodes read
            (:func:`harecap.experiments.risk.risk_curves`: it replays libraries, which a report
            does not read itself); adds their table and plot.
        paper_model: The paper's model to hold every group against (one of
            :data:`~harecap.report.published.PAPER_MODELS`); by default each group is held
            against the paper's model its own model's name matches, if any.

    Raises:
        ConfigError: ``paper_model`` is not one of the paper's models.
    """
    if paper_model is not None and paper_model not in PAPER_MODELS:
        raise ConfigError(
            f"--paper-model {paper_model}: the paper's models are {', '.join(PAPER_MODELS)}"
        )
    episodes = read_episodes(run_dirs([*paths, *baselines]))
    groups = group_episodes(episodes, baseline_paths=baselines)
    comparisons = compare(groups)
    simulated = any(g.key.simulated for g in groups)
    tables = _tables(groups, comparisons, resamples=resamples, seed=seed, prices=prices,
                     paper_model=paper_model, view=view)  # fmt: skip
    if simulated:
        tables = tuple(t.with_note(SIMULATED_BANNER) for t in tables)
    notes = _notes(groups, comparisons, seed=seed, resamples=resamples)
    report = Report(
        tables=tables,
        groups=tuple(groups),
        comparisons=tuple(comparisons),
        simulated=simulated,
        notes=notes,
        seed=seed,
        resamples=resamples,
    )
    return report if risk is None else with_risk(report, *risk(episodes))


def _tables(
    groups: Sequence[Group],
    comparisons: Sequence[Comparison],
    *,
    resamples: int,
    seed: int,
    prices: Prices | None,
    paper_model: str | None,
    view: str | None,
) -> tuple[Table, ...]:
    """Every table of a report, in the order the report shows them."""

    def ci(pairs: Pairs, metric: Metric) -> Cell:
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
        billing_table(groups, comparisons, ci=ci, prices=prices),
        paired_tests_table(comparisons),
        endings_table(groups),
    )
    scoreboard = scoreboard_table(
        groups, comparisons, model=paper_model, resamples=resamples, seed=seed
    )
    if scoreboard is not None:
        tables = (*tables, scoreboard)
    if view is not None:
        tables = (*tables, episodes_table(comparisons, view))
    return tables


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


def comparisons_in(paths: Sequence[Path]) -> tuple[list[Group], list[Comparison]]:
    """The groups of the runs under ``paths``, and every method paired with its baseline.

    Raises:
        HarecapError: A folder is not a run, an episode appears twice, or two baselines share
            a suite and model (each message says what to fix).
    """
    groups = group_episodes(read_episodes(run_dirs(paths)))
    return groups, compare(groups)


def _usage_notes(group: Group) -> list[str]:
    """Notes on a group's calls whose tokens are not the server's own count."""
    used = UsageSources.of(group.rows)
    where = f"'{group.label}' on {group.key.suite}"
    notes = []
    if used.local_calls:
        share = f"{100 * used.local_tokens / used.tokens:.1f}%" if used.tokens else "0%"
        notes.append(f"{where}: " + used.local_clause(f"{share} of the group's tokens") + ".")
    if used.unmetered:
        notes.append(f"{where}: {used.unmetered_clause()} and no local count; they add 0 tokens.")
    return notes


def _notes(
    groups: Sequence[Group], comparisons: Sequence[Comparison], *, seed: int, resamples: int
) -> tuple[str, ...]:
    notes = [
        f"{sum(len(g.rows) for g in groups)} finished episodes in {len(groups)} "
        f"group{'' if len(groups) == 1 else 's'} (method x suite x model).",
        f"Intervals: paired percentile bootstrap over tasks, {resamples} resamples, seed {seed}.",
    ]
    for group in groups:
        if group.unfinished:
            notes.append(
                f"'{group.label}' on {group.key.suite}: {group.unfinished} unfinished episodes "
                "(killed before episode_end) are left out; resume the run to finish them."
            )
    for group in groups:
        notes.extend(_usage_notes(group))
    compared = {id(c.method) for c in comparisons}
    for group in groups:
        if not group.rows:
            what = "finished episodes" if not group.errored else "episodes that count"
            errored = f" ({group.errored} ended in an error)" if group.errored else ""
            notes.append(
                f"'{group.label}' on {group.key.suite} has no {what}{errored}, so it appears "
                "in no figure and no paired table."
            )
        elif not group.baseline and id(group) not in compared:
            notes.append(
                f"'{group.label}' on {group.key.suite} has no baseline run of the same suite and "
                "model, so it appears in no paired table."
            )
    return tuple(notes)


# -- files -------------------------------------------------------------------------------------


def episodes_csv(groups: Sequence[Group]) -> str:
    """Every finished episode as one CSV row (for analyses of your own).

    Text cells a spreadsheet would evaluate are neutralised (:func:`harecap.escape.csv_cell`).
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(
        ["suite", "model", "simulated", "method", "label", "support", "task_id", "sample_index",
         "success", "termination", "steps", "n_calls", "n_grounding_calls", "n_rule_fires",
         "n_shortcuts", "n_plan_reflexes", "prompt_tokens", "completion_tokens", "cached_tokens",
         "path"]
    )  # fmt: skip
    for g in groups:
        for r in g.rows:
            cells = [r.suite, r.model, r.simulated, r.method, r.label,
                 "" if r.support is None else r.support, r.task_id, r.sample_index, r.success,
                 r.termination, r.steps, r.n_calls, r.n_grounding_calls, r.n_rule_fires,
                 r.n_shortcuts, r.n_plan_reflexes, r.prompt_tokens, r.completion_tokens,
                 "" if r.cached_tokens is None else r.cached_tokens, str(r.path)]  # fmt: skip
            writer.writerow(csv_cell(c) if isinstance(c, str) else c for c in cells)
    return out.getvalue()


PlotWriter = Callable[[Report, Path], list[Path]]
"""Draws a report's plots into a folder and returns the files written."""

PLOTS_NEED_MATPLOTLIB = (
    "the report's plots need matplotlib, which is not installed: install the plots extra "
    "(pip install 'harecap[plots]') or leave the plots out (harecap report --no-plots)"
)


def write_report(report: Report, out_dir: Path, *, plots: bool = True) -> list[Path]:
    """Write ``report.md``, a CSV and a LaTeX file per table, ``episodes.csv`` and PNG plots.

    Returns:
        The files written.

    Raises:
        HarecapError: ``plots`` is True and matplotlib is not installed (checked before any
            file is written).
    """
    write_plots = plot_writer() if plots else None
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def put(name: str, text: str) -> None:
        path = out_dir / name
        write_atomic(path, text)
        written.append(path)

    put("report.md", report.to_markdown())
    for table in report.tables:
        put(f"{table.key}.csv", table.to_csv())
        put(f"{table.key}.tex", table.to_latex())
    put("episodes.csv", episodes_csv(report.groups))
    if write_plots is not None:
        written.extend(write_plots(report, out_dir))
    return written


def plot_writer() -> PlotWriter:
    """The plot writer; matplotlib (the ``plots`` extra) loads only when plotting.

    Commands that write a report after long work call it first, so a missing matplotlib stops
    them before the work, not after.

    Raises:
        HarecapError: matplotlib is not installed.
    """
    try:
        from harecap.report.plots import write_plots
    except ModuleNotFoundError as e:
        if e.name is not None and e.name.split(".")[0] == "matplotlib":
            raise HarecapError(PLOTS_NEED_MATPLOTLIB) from e
        raise
    return write_plots
