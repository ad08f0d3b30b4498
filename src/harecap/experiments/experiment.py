"""One baseline's experiment as one resumable function: the paper's protocol and beyond.

``run_experiment(baseline_cfg, out, design)`` carries out the steps of
:func:`~harecap.experiments.stages.experiment_steps` in order: it plays the ReCAP baseline into
``out/recap``, learns the design's libraries (``out/rules/``), plays HaReCAP with each at every
support threshold m, and, with a calibration, calibrates one library away from the evaluation
and plays it certified. Every stage is a normal run directory, so rerunning the experiment
resumes it. The report is written by :func:`~harecap.experiments.folder.write_folder_report`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

from harecap import rules
from harecap.config import RunConfig
from harecap.core import Task
from harecap.errors import ConfigError
from harecap.experiments.plan import Design
from harecap.experiments.stages import AwayTasks, Calibrate, Learn, Play, Step, experiment_steps
from harecap.experiments.training import calibration_tasks, source_tasks
from harecap.rules.calibrate import calibrate
from harecap.runs.components import Components
from harecap.runs.executors import ComponentFactory
from harecap.runs.layout import RunDir
from harecap.runs.progress import Progress
from harecap.runs.results import EpisodeResult
from harecap.runs.runner import run_suite
from harecap.runs.tasks import suite_tasks
from harecap.trajectory import read_episodes

ProgressFactory = Callable[[str, Path], Progress | None]
"""Makes the progress display of one stage from its label and run folder (the CLI's bar)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Stage:
    """One run of an experiment."""

    label: str
    run_dir: Path
    results: tuple[EpisodeResult, ...]
    library: Path | None = None
    min_support: int | None = None
    """The support threshold the stage's rule grounder used (stages with a library)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Experiment:
    """What :func:`run_experiment` played, in order; every stage is a run directory."""

    out: Path
    stages: tuple[Stage, ...]

    @property
    def run_dirs(self) -> list[Path]:
        """The run directories, baseline first (what ``harecap report`` takes)."""
        return [s.run_dir for s in self.stages]


@dataclass(frozen=True, slots=True, kw_only=True)
class Players:
    """How an experiment's stages are played (the same for every stage)."""

    workers: int | None = None
    """Episodes at once in each stage (default: the config's)."""
    retry_errors: bool = False
    progress: ProgressFactory | None = None
    build: Callable[[RunConfig], Components] | None = None
    """Builds each stage's parts from its config (default: the composition root; tests pass
    doubles)."""


def plan_steps(
    baseline: RunConfig,
    out: Path,
    design: Design,
    *,
    tasks: Sequence[Task] | None = None,
    build: Callable[[RunConfig], Components] | None = None,
) -> list[Step]:
    """The steps of the experiment, checked before anything is played.

    Raises:
        ConfigError: ``baseline`` is not a ReCAP config, or a library source or calibration set
            cannot be chosen away from the evaluation.
    """
    if baseline.method != "recap":
        raise ConfigError(
            f"an experiment starts from a ReCAP config (method: recap), got {baseline.method!r}"
        )
    if tasks is not None:
        selected = list(tasks)
    else:
        selected = list(build(baseline).tasks) if build is not None else suite_tasks(baseline)
    return experiment_steps(baseline, out, design, selected, away_tasks(baseline, design, selected))


def away_tasks(baseline: RunConfig, design: Design, selected: Sequence[Task]) -> AwayTasks:
    """The tasks of the library-source runs and of the calibration run of a design."""
    sources: dict[str, tuple[Task, ...]] = {
        lib.source: tuple(source_tasks(baseline, lib.source, lib.size, evaluation=selected))
        for lib in design.libraries
        if lib.source in ("seeds", "train")
    }
    calibration: tuple[Task, ...] = ()
    if design.calibration is not None:
        away = [t for tasks in sources.values() for t in tasks]
        calibration = tuple(
            calibration_tasks(baseline, design.calibration.size, evaluation=selected, source=away)
        )
    return AwayTasks(sources=sources, calibration=calibration)


def run_experiment(
    baseline: RunConfig,
    out: Path,
    design: Design | None = None,
    *,
    players: Players | None = None,
    tasks: Sequence[Task] | None = None,
) -> Experiment:
    """Play the ReCAP baseline, learn the design's libraries, play HaReCAP with each.

    Args:
        baseline: A ReCAP config (``method: recap``); its suite, model and agent are used by
            every stage.
        out: The experiment folder (one run directory per stage, libraries in ``rules/``).
        design: The libraries, grounder settings and calibration (default: the paper's
            in-sample library at m = 1, 2, 4 and the held-out variant at m = 2).
        players: Workers, retries, progress displays and the parts of every stage.
        tasks: The baseline's selected tasks, when already loaded (default: from the config).

    Raises:
        ConfigError: See :func:`plan_steps` (checked before anything is played).
    """
    players = players or Players()
    design = design or Design()
    steps = plan_steps(baseline, out, design, tasks=tasks, build=players.build)
    stages: list[Stage] = []
    for step in steps:
        if isinstance(step, Play):
            stages.append(_play(step, out, players))
        elif isinstance(step, Learn):
            _learn(out / step.run, step, design)
        else:
            _calibrate(step, out, baseline)
    return Experiment(out=out, stages=tuple(stages))


def _play(step: Play, out: Path, players: Players) -> Stage:
    run_dir = out / step.name
    show = players.progress or (lambda label, run_dir: None)
    parts, factory = _parts(step.config, players.build, step.tasks)
    results = run_suite(
        step.config,
        RunDir(run_dir),
        workers=players.workers,
        retry_errors=players.retry_errors,
        progress=show(step.shown, run_dir),
        components=parts,
        factory=factory,
    )
    return Stage(
        label=step.label,
        run_dir=run_dir,
        results=tuple(results),
        library=step.library,
        min_support=step.min_support,
    )


def _calibrate(step: Calibrate, out: Path, baseline: RunConfig) -> None:
    played = [e for e in read_episodes([out / step.run]) if e.finished]
    grounder = baseline.grounder
    calibrate(
        rules.load_library(step.library),
        played,
        settings=replace(grounder.settings, min_support=step.min_support),
    ).save(step.target)


def _parts(
    cfg: RunConfig, build: Callable[[RunConfig], Components] | None, tasks: Sequence[Task] | None
) -> tuple[Components | None, ComponentFactory | None]:
    """A stage's parts (``build``'s, with ``tasks`` if given), or the factory that builds them.

    Without ``build`` the runner builds the parts: with ``tasks``, through a factory that
    selects them, which the ``process`` and ``ray`` executors can call in every worker.
    """
    if build is None:
        if tasks is None:
            return None, None
        from harecap.runs.compose import build_components  # imports every component package

        return None, partial(build_components, tasks=tuple(tasks))
    parts = build(cfg)
    return (parts if tasks is None else replace(parts, tasks=tuple(tasks))), None


def _learn(run_dir: Path, step: Learn, design: Design) -> None:
    """Learn a library from the successful episodes of ``run_dir`` (of ``task_ids`` only).

    The episodes of the ``pool`` run directories join them (all of their tasks).
    """
    episodes = [
        e
        for e in read_episodes([run_dir])
        if e.finished and (step.task_ids is None or e.start.task_id in step.task_ids)
    ]
    episodes += [e for e in read_episodes(list(step.pool)) if e.finished]
    sources = (run_dir.name, *(f"{p.parent.name}/{p.name}" for p in step.pool))
    keys = design.library
    settings = rules.LearningSettings(typed_ids=keys.typed_ids, type_words=keys.type_words)
    library = rules.learn_library(episodes, settings, source_runs=sources)
    library.save(step.path)
