"""The report of an experiment folder: every stage in it, whichever plan played it.

A folder may hold the stages of several plans (one plan with plan reflexes, one without, one
with a library away from the evaluation): each run directory records its config in its
manifest, so :func:`folder_stages` finds every stage, the ones just played first and then the
others by folder name, and :func:`write_folder_report` writes ``report/`` and
``report/libraries.md`` over all of them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from harecap.config import config_from_data
from harecap.errors import ConfigError
from harecap.experiments.experiment import Experiment, Stage
from harecap.experiments.library_audit import audit_experiment, audit_markdown
from harecap.experiments.risk import risk_curves
from harecap.experiments.stages import BASELINE
from harecap.files import write_atomic
from harecap.report.billing import Prices
from harecap.report.build import build_report, write_report
from harecap.report.document import Report
from harecap.report.library_table import LibraryRow, with_libraries
from harecap.rules import load_library
from harecap.runs.layout import RunDir


@dataclass(frozen=True, slots=True, kw_only=True)
class FolderReport:
    """What :func:`write_folder_report` wrote."""

    report: Report
    folder: Path
    """``<out>/report``."""
    files: tuple[Path, ...]
    libraries: Path
    """``report/libraries.md``."""
    audits: str
    """Its text."""


def folder_stages(out: Path, played: Sequence[Experiment]) -> list[Experiment]:
    """The experiments of ``out`` with every stage on disk: ``played`` first, then the rest.

    Raises:
        ConfigError: A run directory's manifest is not a harecap run's.
    """
    found: list[Experiment] = []
    for done in played:
        known = {s.run_dir.resolve() for s in done.stages}
        more = [_stage(d, done.out) for d in _run_dirs(done.out) if d.resolve() not in known]
        found.append(Experiment(out=done.out, stages=(*done.stages, *more)))
    return found


def _run_dirs(out: Path) -> list[Path]:
    if not out.is_dir():
        return []
    return sorted(d for d in out.iterdir() if d.is_dir() and (d / "manifest.json").is_file())


def _stage(run_dir: Path, out: Path) -> Stage:
    """A stage of the folder read back from its run directory."""
    runs = RunDir(run_dir)
    manifest = runs.read_manifest()
    if manifest is None:
        raise ConfigError(f"{run_dir}: no run manifest")
    cfg = config_from_data(manifest.config, where=str(runs.manifest_path))
    library = cfg.grounder.library
    if library is not None and not library.is_file():
        library = out / "rules" / library.name  # recorded relative to another working folder
    return Stage(
        label=cfg.display_label,
        run_dir=run_dir,
        results=tuple(runs.read_results().values()),
        library=library,
        min_support=cfg.grounder.min_support if library is not None else None,
    )


def write_folder_report(
    out: Path,
    experiments: Sequence[Experiment],
    *,
    seed: int = 0,
    prices: Prices | None = None,
    names: Mapping[Path, str | None] | None = None,
    suites: Sequence[str] = (),
) -> FolderReport:
    """Write ``out/report/`` and ``out/report/libraries.md`` over every stage of the folder.

    Args:
        out: The experiment folder.
        experiments: What was just played, one per suite (:func:`folder_stages` adds the rest).
        seed: The bootstrap's seed.
        prices: Adds cost to the report.
        names: A library's name in the library table (``None``: not listed; default: its
            file's stem, ``<suite>: <stem>`` with ``suites``).
        suites: The suite name of each experiment (several baselines); empty: one.
    """
    everything = folder_stages(out, experiments)
    stages = [s for done in everything for s in done.stages]
    report = build_report([s.run_dir for s in stages], seed=seed, prices=prices, risk=risk_curves)
    thresholds = sorted({s.min_support for s in stages if s.min_support is not None})
    rows = library_rows(_libraries(everything, names or {}, suites), thresholds)
    report = with_libraries(report, rows, thresholds)
    folder = out / "report"
    files = write_report(report, folder)
    audits = _audits(everything, suites)
    write_atomic(folder / "libraries.md", audits)
    return FolderReport(
        report=report,
        folder=folder,
        files=tuple(files),
        libraries=folder / "libraries.md",
        audits=audits,
    )


def _libraries(
    experiments: Sequence[Experiment], names: Mapping[Path, str | None], suites: Sequence[str]
) -> list[tuple[str, Path]]:
    """Every library a stage used, once, with its name in the library table."""
    used: dict[Path, str] = {}
    for index, done in enumerate(experiments):
        for stage in done.stages:
            if stage.library is None or stage.library in used:
                continue
            default = f"{suites[index]}: {stage.library.stem}" if suites else stage.library.stem
            name = names.get(stage.library, default)
            if name is not None:
                used[stage.library] = name
    return [(name, path) for path, name in used.items()]


def _audits(experiments: Sequence[Experiment], suites: Sequence[str]) -> str:
    """``libraries.md``: each experiment's libraries on its baseline's leaf grounding calls."""
    parts = []
    for index, done in enumerate(experiments):
        if not any(s.label == BASELINE for s in done.stages):
            continue
        text = audit_markdown(audit_experiment(done))
        parts.append(f"## {suites[index]}\n\n{text}" if suites else text)
    return "\n".join(parts)


def library_rows(
    libraries: Sequence[tuple[str, Path]], supports: Sequence[int]
) -> list[LibraryRow]:
    """Per library: name, env, source trajectories, rules and rules at each threshold.

    The rows of the report's library table
    (:func:`harecap.report.library_table.library_table`).

    Raises:
        ConfigError: A library file is missing or invalid.
    """
    rows: list[LibraryRow] = []
    for name, path in libraries:
        library = load_library(path)
        at = tuple(sum(r.support >= m for r in library.rules) for m in supports)
        sources = library.stats.get("successful_episodes")
        rows.append((name, library.settings.env, sources, len(library), at))
    return rows
