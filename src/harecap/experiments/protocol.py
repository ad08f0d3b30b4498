"""The paper's whole design as one resumable function (``harecap experiment --protocol paper``).

The HaReCAP paper plays ReCAP on Robotouille's synchronous and asynchronous suites and on
ALFWorld, learns one Robotouille library pooled over the successful trajectories of both
splits and one ALFWorld library, and plays HaReCAP at m = 1, 2, 4 on each suite.
:func:`run_paper` does that from the three ReCAP presets: it plays the baselines first (each
into ``out/<suite>/recap``), then one :func:`~.experiment.run_experiment` per suite
whose library pools the other baselines of the same environment (no held-out variant: the
paper has none). Every step is a run directory, so rerunning resumes it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from harecap.config import RunConfig
from harecap.errors import ConfigError
from harecap.experiments.experiment import Experiment, ProgressFactory, run_experiment
from harecap.rules import load_library
from harecap.runs.layout import RunDir
from harecap.runs.progress import Progress
from harecap.runs.runner import run_suite

PAPER_PRESETS: Mapping[str, str] = {
    "robotouille-sync": "recap-robotouille-sync.yaml",
    "robotouille-async": "recap-robotouille-async.yaml",
    "alfworld": "recap-alfworld.yaml",
}
"""The paper's suites and the ReCAP preset (in ``configs/``) each starts from, in its order."""

PAPER_SUPPORTS: tuple[int, ...] = (1, 2, 4)
"""The support thresholds the paper evaluates."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PaperRun:
    """What :func:`run_paper` played: one experiment per suite, and the libraries it used."""

    out: Path
    experiments: Mapping[str, Experiment]
    libraries: tuple[tuple[str, Path], ...]
    """One ``(name, path)`` per environment: the library every suite of it used."""

    @property
    def run_dirs(self) -> list[Path]:
        """Every run directory, suite by suite in the paper's order, baseline first."""
        return [d for e in self.experiments.values() for d in e.run_dirs]


def run_paper(
    baselines: Mapping[str, RunConfig],
    out: Path,
    *,
    supports: Sequence[int] = PAPER_SUPPORTS,
    pooled: bool = True,
    workers: int | None = None,
    progress: ProgressFactory | None = None,
) -> PaperRun:
    """Play the paper's design: the baselines, pooled libraries, HaReCAP at each m.

    Args:
        baselines: The ReCAP config of each suite, by suite name, in the paper's order.
        out: The protocol folder (``<suite>/`` per suite).
        supports: The support thresholds (the paper: 1, 2, 4).
        pooled: Pool each library over the baselines of the same environment (the paper's
            choice for Robotouille); ``False`` learns each suite's library from its own run.
        workers: Episodes at once in each stage (default: each config's).
        progress: Makes a progress display per stage.

    Raises:
        ConfigError: A baseline is not a ReCAP config.
    """
    for name, cfg in baselines.items():
        if cfg.method != "recap":
            raise ConfigError(f"{name}: the protocol starts from ReCAP configs, got {cfg.method!r}")
    show = progress or (lambda label, run_dir: None)
    base_dirs: dict[str, Path] = {}
    for name, cfg in baselines.items():
        base_dirs[name] = out / name / "recap"
        run_suite(
            cfg,
            RunDir(base_dirs[name]),
            workers=workers,
            progress=show(f"{name}: recap", base_dirs[name]),
        )
    experiments: dict[str, Experiment] = {}
    libraries: dict[str, tuple[str, Path]] = {}
    for name, cfg in baselines.items():
        pool = [
            base_dirs[other]
            for other, other_cfg in baselines.items()
            if pooled and other != name and other_cfg.env.kind == cfg.env.kind
        ]

        def stage(label: str, run_dir: Path, name: str = name) -> Progress | None:
            return show(f"{name}: {label}", run_dir)

        experiments[name] = run_experiment(
            cfg,
            out / name,
            supports=supports,
            heldout_supports=(),
            workers=workers,
            progress=stage,
            pool=pool,
        )
        # Pooled suites learn the same library: list it once per environment.
        key = cfg.env.kind if pool else name
        members = " + ".join([name, *(p.parent.name for p in pool)])
        label = f"{cfg.env.kind} ({members})" if pool else name
        libraries.setdefault(key, (label, out / name / "rules" / "all.json"))
    return PaperRun(out=out, experiments=experiments, libraries=tuple(libraries.values()))


def library_rows(
    libraries: Sequence[tuple[str, Path]], supports: Sequence[int]
) -> list[tuple[str, str, int | None, int, tuple[int, ...]]]:
    """Per library: name, env, source trajectories, rules and rules at each threshold.

    The rows of the report's library table
    (:func:`harecap.report.library_table.library_table`).

    Raises:
        ConfigError: A library file is missing or invalid.
    """
    rows = []
    for name, path in libraries:
        library = load_library(path)
        at = tuple(sum(r.support >= m for r in library.rules) for m in supports)
        sources = library.stats.get("successful_episodes")
        rows.append((name, library.settings.env, sources, len(library), at))
    return rows
