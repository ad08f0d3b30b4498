"""The paper's protocol as one resumable function, plus the held-out variant the paper lacks.

``run_experiment(baseline_cfg, out)``:

1. plays the ReCAP baseline into ``out/recap``;
2. learns a rule library from its successful episodes (``out/rules/all.json``);
3. plays HaReCAP with that library at each support threshold m into ``out/harecap-s<m>``
   (the paper: m = 1, 2, 4);
4. the held-out variant: splits the tasks into two folds (alternating within each task type, so
   both folds hold every type), learns one library per fold from the baseline's episodes of that
   fold, and plays each fold with the *other* fold's library (``out/harecap-s<m>-heldout-<f>``).
   Every task is then evaluated with rules learned on episodes disjoint from it; the two folds
   share the label ``harecap s=<m> held-out`` and merge into one group in the report (the
   progress display names each fold: ``harecap s=2 held-out fold 1/2 (rules of fold 2)``);
5. with ``library_from`` ``train`` or ``seeds``: plays ReCAP on tasks disjoint from the
   evaluation (:mod:`harecap.runs.training`) into ``out/recap-<source>``, learns
   ``out/rules/<source>.json`` there and plays HaReCAP on the evaluation tasks with it
   (``out/harecap-s<m>-<source>``, label ``harecap s=<m> <source>-library``);
6. with ``certify`` (a ``max_error``): plays ReCAP on the evaluated recipes at seeds that are
   neither evaluated nor the library source's (:func:`harecap.runs.training.calibration_tasks`)
   into ``out/recap-calibration``, calibrates the library of step 5 (of step 2 without one) on
   it at each ``m`` (``out/rules/<name>-cal-s<m>.json``, :func:`harecap.rules.calibrate.calibrate`)
   and plays HaReCAP with ``grounder.certify`` on the evaluation tasks
   (``out/harecap-s<m>[-<source>]-certified``, label ``... certified <max_error>``), so the
   report's risk-coverage table covers it (the plan: :func:`certify_plan`).

With ``plan_reflexes`` every HaReCAP stage also reuses its library's decompositions at non-leaf
nodes; its run directory ends in ``-plans`` and its label in ``+plans``, so an experiment folder
holds the stages with and without plan reflexes side by side (one baseline, one report).

Every step is a normal run directory, so rerunning the experiment resumes it. The report is
built by the caller (``harecap experiment``) from ``out``.
"""

from __future__ import annotations

import glob
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

from harecap import rules
from harecap.config import RunConfig, config_from_data
from harecap.core import Task
from harecap.errors import ConfigError, DataNotFoundError
from harecap.rules.calibrate import calibrate
from harecap.rules.certify import CertifyPool
from harecap.runs.components import Components
from harecap.runs.executors import ComponentFactory
from harecap.runs.layout import EpisodeResult, RunDir
from harecap.runs.progress import Progress
from harecap.runs.runner import run_suite
from harecap.runs.tasks import suite_tasks
from harecap.runs.training import LibrarySource, calibration_tasks, source_tasks
from harecap.trajectory import read_episodes

DEMO_CONFIGS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "robotouille": {
            "env": {"kind": "robotouille", "goal_line": False},
            "suite": {
                "name": "robotouille/synchronous",
                "tasks": [f"synchronous/{i}_*" for i in range(6)],
                "seeds": [42, 84],
            },
            "model": {"kind": "sim", "profile": "default", "seed": 0},
            "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
            "grounder": {"kind": "exact"},
            "workers": 2,
        },
        "alfworld": {
            "env": {"kind": "alfworld"},
            "suite": {"name": "alfworld/tiny"},
            "model": {"kind": "sim", "profile": "default", "seed": 0},
            "agent": {"kind": "recap", "prompt_pack": "alfworld"},
            "grounder": {"kind": "none"},
            "workers": 2,
        },
    }
)
"""The baselines of ``harecap demo`` (also ``configs/demo-*.yaml``): the simulated LLM on a few
short Robotouille tasks and on the project's tiny ALFWorld games."""

TINY_ROBOTOUILLE_SUITE: Mapping[str, Any] = MappingProxyType(
    {"name": "robotouille/tiny", "seeds": [42, 84, 126]}
)
"""The demo's Robotouille suite when the upstream files are absent: the project's own tasks."""


@dataclass(frozen=True, slots=True)
class DemoPart:
    """One benchmark of the demo: its name, baseline config and what was substituted."""

    name: str
    config: RunConfig
    note: str = ""
    """One line saying what was skipped or substituted (empty: played as configured)."""


def demo_parts(robotouille_data: Path | None = None, only: Sequence[str] = ()) -> list[DemoPart]:
    """The demo's baselines; without the upstream Robotouille files, its own tiny tasks.

    Raises:
        ConfigError: ``only`` names no demo.
    """
    unknown = sorted(set(only) - set(DEMO_CONFIGS))
    if unknown:
        raise ConfigError(f"--only {unknown[0]}: choose from {', '.join(DEMO_CONFIGS)}")
    parts = []
    for name, data in DEMO_CONFIGS.items():
        if only and name not in only:
            continue
        settings = dict(data)
        note = ""
        if name == "robotouille":
            if robotouille_data is not None:
                settings["env"] = {**settings["env"], "data_dir": str(robotouille_data)}
            try:
                suite_tasks(config_from_data(settings, where="the robotouille demo"))
            except DataNotFoundError:
                if robotouille_data is not None:
                    raise
                settings["suite"] = dict(TINY_ROBOTOUILLE_SUITE)
                note = (
                    "robotouille: no upstream task files found, so the demo plays harecap's own "
                    "tiny tasks (suite robotouille/tiny, not the benchmark); `harecap data fetch "
                    "robotouille` gets the upstream ones"
                )
        parts.append(DemoPart(name, config_from_data(settings, where=f"the {name} demo"), note))
    return parts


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


def run_experiment(
    baseline: RunConfig,
    out: Path,
    *,
    supports: Sequence[int] = (1, 2, 4),
    heldout_supports: Sequence[int] = (2,),
    workers: int | None = None,
    retry_errors: bool = False,
    progress: ProgressFactory | None = None,
    tasks: Sequence[Task] | None = None,
    build: Callable[[RunConfig], Components] | None = None,
    library_from: LibrarySource = "eval",
    library_size: int = 10,
    typed_ids: bool = True,
    pool: Sequence[Path] = (),
    type_words: bool = False,
    plan_reflexes: bool = False,
    certify: float | None = None,
    certify_pool: CertifyPool = "rule",
    calibration_size: int = 10,
) -> Experiment:
    """Play the ReCAP baseline, learn libraries, play HaReCAP at each support threshold.

    Args:
        baseline: A ReCAP config (``method: recap``); its suite, model and agent are used by
            every stage.
        out: The experiment folder (one run directory per stage, libraries in ``rules/``).
        supports: Support thresholds of the paper protocol (library from every success).
        heldout_supports: Thresholds of the held-out variant (empty: skip it).
        workers: Episodes at once in each stage (default: the config's).
        retry_errors: Play errored episodes of every stage again.
        progress: Makes a progress display per stage.
        tasks: The baseline's selected tasks, when already loaded (default: from the config).
        build: Builds each stage's parts from its config (default: the composition root;
            tests pass doubles).
        library_from: ``eval`` (the paper's library only) or ``train`` / ``seeds``: also learn
            a library on tasks disjoint from the evaluation and play HaReCAP with it.
        library_size: Seeds per task (Robotouille) or games (ALFWorld) of the library source.
        typed_ids: Every library's keys keep the ids' types (the paper); ``False``: bare ``#``
            placeholders, so rules transfer across object types (``rules learn --untyped-ids``).
        type_words: Every library also learns id-free leaves that name objects by type word
            (``rules learn --type-words``).
        pool: Run directories of other ReCAP baselines of the same environment whose successful
            episodes also go into the library (the paper pools Robotouille's two splits).
        plan_reflexes: Every HaReCAP stage reuses learned decompositions at non-leaf nodes
            (``grounder.plan_reflexes``; beyond the paper).
        certify: ``max_error`` of a calibrated, certified HaReCAP stage at each ``m`` (step 6;
            ``None``: none).
        certify_pool: Whose calibration counts bound a rule (``grounder.certify.pool``).
        calibration_size: Seeds per evaluated recipe of the calibration run.

    Raises:
        ConfigError: ``baseline`` is not a ReCAP config, a threshold is below 1, or a library
            source or calibration set cannot be chosen away from the evaluation (checked
            before anything is played).
    """
    if baseline.method != "recap":
        raise ConfigError(
            f"an experiment starts from a ReCAP config (method: recap), got {baseline.method!r}"
        )
    _check(supports, heldout_supports, library_from)
    show = progress or (lambda label, run_dir: None)
    selected = _selected(baseline, tasks, build)
    sources, calibration = _away_tasks(
        baseline, selected, library_from, library_size, calibration_size if certify else None
    )

    def play(
        label: str,
        cfg: RunConfig,
        name: str,
        library: Path | None = None,
        shown: str = "",
        tasks: Sequence[Task] | None = None,
    ) -> Stage:
        cfg, label, name, shown = _plans_stage(plan_reflexes, library, cfg, label, name, shown)
        run_dir = out / name
        parts, factory = _parts(cfg, build, tasks)
        results = run_suite(
            cfg,
            RunDir(run_dir),
            workers=workers,
            retry_errors=retry_errors,
            progress=show(shown or label, run_dir),
            components=parts,
            factory=factory,
        )
        return Stage(
            label=label,
            run_dir=run_dir,
            results=tuple(results),
            library=library,
            min_support=cfg.grounder.min_support if library is not None else None,
        )

    stages = [play("recap", baseline, "recap")]
    base_dir = stages[0].run_dir
    everything = out / "rules" / "all.json"
    keys = _Keys(typed_ids=typed_ids, type_words=type_words)
    _learn(base_dir, everything, task_ids=None, keys=keys, pool=pool)
    for m in supports:
        cfg = harecap_config(baseline, library=everything, min_support=m)
        stages.append(play(cfg.display_label, cfg, f"harecap-s{m}", everything))

    if heldout_supports:
        folds = assign_folds(selected)
        fold_ids = [{t.id for t in selected if folds[t.id] == f} for f in (0, 1)]
        libraries = [out / "rules" / f"fold{f + 1}.json" for f in (0, 1)]
        for f in (0, 1):
            _learn(base_dir, libraries[f], task_ids=fold_ids[f], keys=keys)
        for m in heldout_supports:
            label = f"harecap s={m} held-out"
            for f in (0, 1):
                if not fold_ids[f]:
                    continue
                other = libraries[1 - f]
                cfg = harecap_config(
                    baseline, library=other, min_support=m, label=label, task_ids=fold_ids[f]
                )
                shown = f"{label} fold {f + 1}/2 (rules of fold {2 - f})"
                stages.append(play(label, cfg, f"harecap-s{m}-heldout-{f + 1}", other, shown))

    if library_from != "eval":
        stages += _from_source(play, baseline, out, library_from, sources, supports, keys)
    if certify is not None:
        stages += _certified(play, baseline, out, calibration, certify_plan(
            library_from, supports, certify, certify_pool))  # fmt: skip
    return Experiment(out=out, stages=tuple(stages))


@dataclass(frozen=True, slots=True, kw_only=True)
class CertifiedStage:
    """One certified HaReCAP stage of an experiment: its library, calibration and run."""

    label: str
    name: str
    """The run directory's name in the experiment folder."""
    library: str
    """The calibrated library's source, ``rules/<library>.json``."""
    calibrated: str
    """The calibrated copy, ``rules/<calibrated>.json``."""
    min_support: int
    certify: Mapping[str, Any]
    """The stage's ``grounder.certify`` setting."""


def certify_plan(
    source: LibrarySource, supports: Sequence[int], max_error: float, pool: CertifyPool = "rule"
) -> list[CertifiedStage]:
    """The certified stages of ``run_experiment(..., certify=max_error)``, one per ``m``.

    The library certified is the library source's (``train``, ``seeds``), else the in-sample
    one (``all``).

    >>> [(s.name, s.label, s.calibrated) for s in certify_plan("seeds", [2], 0.01)]
    [('harecap-s2-seeds-certified', 'harecap s=2 seeds-library certified 0.01', 'seeds-cal-s2')]
    >>> certify_plan("eval", [1], 0.05, "library")[0].certify
    {'max_error': 0.05, 'pool': 'library'}
    """
    library = "all" if source == "eval" else source
    named = "" if source == "eval" else f"-{source}"
    shown = "" if source == "eval" else f" {source}-library"
    return [
        CertifiedStage(
            label=f"harecap s={m}{shown} certified {max_error:g}",
            name=f"harecap-s{m}{named}-certified",
            library=library,
            calibrated=f"{library}-cal-s{m}",
            min_support=m,
            certify={"max_error": max_error, "pool": pool},
        )
        for m in supports
    ]


def _certified(
    play: Callable[..., Stage],
    baseline: RunConfig,
    out: Path,
    tasks: Sequence[Task],
    plan: Sequence[CertifiedStage],
) -> list[Stage]:
    """ReCAP on the calibration tasks, each stage's library calibrated there, HaReCAP with it."""
    cal_cfg = _source_config(baseline, "calibration", tasks)
    stages = [play(cal_cfg.display_label, cal_cfg, "recap-calibration", tasks=tasks)]
    played = [e for e in read_episodes([out / "recap-calibration"]) if e.finished]
    grounder = baseline.grounder
    for step in plan:
        calibrated = out / "rules" / f"{step.calibrated}.json"
        calibrate(
            rules.load_library(out / "rules" / f"{step.library}.json"),
            played,
            settings=replace(grounder.settings, min_support=step.min_support),
        ).save(calibrated)
        cfg = harecap_config(
            baseline,
            library=calibrated,
            min_support=step.min_support,
            label=step.label,
            certify=step.certify,
        )
        stages.append(play(step.label, cfg, step.name, calibrated))
    return stages


def _selected(
    baseline: RunConfig,
    tasks: Sequence[Task] | None,
    build: Callable[[RunConfig], Components] | None,
) -> list[Task]:
    """The baseline's evaluated tasks: ``tasks`` if given, else ``build``'s or the suite's."""
    if tasks is not None:
        return list(tasks)
    return list(build(baseline).tasks) if build is not None else suite_tasks(baseline)


def _away_tasks(
    baseline: RunConfig,
    selected: Sequence[Task],
    library_from: LibrarySource,
    library_size: int,
    calibration_size: int | None,
) -> tuple[list[Task], list[Task]]:
    """The library-source tasks and the calibration tasks (empty lists: no such stage)."""
    sources: list[Task] = []
    if library_from != "eval":
        sources = source_tasks(baseline, library_from, library_size, evaluation=selected)
    calibration: list[Task] = []
    if calibration_size is not None:
        calibration = calibration_tasks(
            baseline, calibration_size, evaluation=selected, source=sources
        )
    return sources, calibration


def _from_source(
    play: Callable[..., Stage],
    baseline: RunConfig,
    out: Path,
    source: str,
    tasks: Sequence[Task],
    supports: Sequence[int],
    keys: _Keys,
) -> list[Stage]:
    """ReCAP on the library-source tasks, its library, HaReCAP with it at each ``m``."""
    name = f"recap-{source}"
    stages = [play(f"recap ({source} tasks)", _source_config(baseline, source, tasks), name,
                   tasks=tasks)]  # fmt: skip
    library = out / "rules" / f"{source}.json"
    _learn(out / name, library, task_ids=None, keys=keys)
    for m in supports:
        label = f"harecap s={m} {source}-library"
        cfg = harecap_config(baseline, library=library, min_support=m, label=label)
        stages.append(play(label, cfg, f"harecap-s{m}-{source}", library))
    return stages


def _check(supports: Sequence[int], heldout: Sequence[int], library_from: str) -> None:
    if any(m < 1 for m in (*supports, *heldout)):
        raise ConfigError("support thresholds must be >= 1")
    if library_from not in ("eval", "train", "seeds"):
        raise ConfigError(f"unknown library source {library_from!r}: choose eval, train or seeds")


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


def _source_config(baseline: RunConfig, source: str, tasks: Sequence[Task]) -> RunConfig:
    """The baseline's config for the library-source run: its own label and task list."""
    data: dict[str, Any] = baseline.model_dump(mode="json")
    data["label"] = f"recap ({source} tasks)"
    data["suite"] = {
        **data["suite"],
        "tasks": [glob.escape(t.id) for t in tasks],
        "exclude": [],
        "limit": None,
        "shard": None,
    }
    return config_from_data(data, where=f"the {source} library-source run")


def harecap_config(
    baseline: RunConfig,
    *,
    library: Path,
    min_support: int,
    label: str = "",
    task_ids: Sequence[str] | set[str] | None = None,
    certify: Mapping[str, Any] | None = None,
) -> RunConfig:
    """The HaReCAP twin of a ReCAP config: the same everything plus a rule library.

    The library goes behind the baseline's grounder (``exact`` becomes ``exact+rules``,
    ``none`` becomes ``rules``). With ``task_ids`` the twin plays exactly those tasks (no
    limit or shard). ``certify``: its ``grounder.certify`` setting (default: off).
    """
    data: dict[str, Any] = baseline.model_dump(mode="json")
    kind = "exact+rules" if baseline.grounder.kind.startswith("exact") else "rules"
    data["method"] = "harecap"
    data["label"] = label
    data["grounder"] = {
        **data["grounder"],
        "kind": kind,
        "library": str(library),
        "min_support": min_support,
        **({"certify": dict(certify)} if certify else {}),
    }
    if task_ids is not None:
        data["suite"] = {
            **data["suite"],
            "tasks": [glob.escape(i) for i in sorted(task_ids)],
            "exclude": [],
            "limit": None,
            "shard": None,
        }
    return config_from_data(data, where=f"HaReCAP s={min_support} twin of the baseline")


def _plans_stage(
    on: bool, library: Path | None, cfg: RunConfig, label: str, name: str, shown: str
) -> tuple[RunConfig, str, str, str]:
    """A HaReCAP stage's config, label, folder name and shown label, with plan reflexes if on."""
    if not on or library is None:
        return cfg, label, name, shown
    cfg = with_plan_reflexes(cfg)
    return cfg, cfg.display_label, f"{name}-plans", shown and f"{shown} +plans"


def with_plan_reflexes(cfg: RunConfig) -> RunConfig:
    """A HaReCAP config with plan reflexes on; an explicit label gets `` +plans``.

    Raises:
        ConfigError: ``cfg`` has no rule library.
    """
    data: dict[str, Any] = cfg.model_dump(mode="json")
    data["grounder"] = {**data["grounder"], "plan_reflexes": True}
    if data.get("label"):
        data["label"] = f"{data['label']} +plans"
    return config_from_data(data, where=f"{cfg.display_label} with plan reflexes")


def assign_folds(tasks: Sequence[Task]) -> Mapping[str, int]:
    """Fold 0 or 1 per task id, alternating in suite order within each task type.

    The type is ``meta.task_name`` (Robotouille), ``meta.task_type`` (ALFWorld), else the id
    without its last part, so both folds hold every type that has two tasks or more; the
    first task of each new type goes to alternate folds.

    >>> ts = [Task(id=f"sync/0_x/{s}", env="robotouille", suite="s", goal="g", seed=s)
    ...       for s in (42, 84, 126)]
    >>> dict(assign_folds(ts))
    {'sync/0_x/42': 0, 'sync/0_x/84': 1, 'sync/0_x/126': 0}
    """
    seen: dict[str, int] = {}
    order: dict[str, int] = {}
    folds: dict[str, int] = {}
    for task in tasks:
        kind = str(task.meta.get("task_name") or task.meta.get("task_type") or "")
        kind = kind or task.id.rsplit("/", 1)[0]
        start = order.setdefault(kind, len(order))  # types with one task alternate too
        folds[task.id] = (start + seen.get(kind, 0)) % 2
        seen[kind] = seen.get(kind, 0) + 1
    return folds


class _Keys(NamedTuple):
    """How every library of an experiment makes its keys (``rules learn`` settings)."""

    typed_ids: bool
    type_words: bool


def _learn(
    run_dir: Path,
    path: Path,
    *,
    task_ids: set[str] | None,
    keys: _Keys,
    pool: Sequence[Path] = (),
) -> None:
    """Learn a library from the successful episodes of ``run_dir`` (of ``task_ids`` only).

    The episodes of the ``pool`` run directories join them (all of their tasks).
    """
    episodes = [
        e
        for e in read_episodes([run_dir])
        if e.finished and (task_ids is None or e.start.task_id in task_ids)
    ]
    episodes += [e for e in read_episodes(list(pool)) if e.finished]
    sources = (run_dir.name, *(f"{p.parent.name}/{p.name}" for p in pool))
    settings = rules.LearningSettings(typed_ids=keys.typed_ids, type_words=keys.type_words)
    library = rules.learn_library(episodes, settings, source_runs=sources)
    library.save(path)
