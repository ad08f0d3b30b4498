"""The steps of one baseline's experiment: what is played, learned and calibrated, in order.

:func:`experiment_steps` turns a baseline config and a :class:`~.plan.Design` into a list of
:class:`Play`, :class:`Learn` and :class:`Calibrate` steps without playing anything, so a dry
run prints them and :func:`~.experiment.run_experiment` carries them out. Folder names and labels
(``out/`` is the experiment folder):

* ``recap/``: the baseline, label ``recap``;
* ``in_sample``: ``rules/all.json`` from every successful baseline episode (and the ``pool``
  run directories), ``harecap-s<m>/``, label ``harecap s=<m>``;
* ``heldout``: the tasks split into two folds (alternating within each task type),
  ``rules/fold<f>.json`` from each fold's episodes, ``harecap-s<m>-heldout-<f>/`` played with the
  *other* fold's library, label ``harecap s=<m> held-out``;
* ``seeds`` / ``train``: ReCAP on tasks away from the evaluation (:mod:`~.training`) into
  ``recap-<source>/``, ``rules/<source>.json``, ``harecap-s<m>-<source>/``, label
  ``harecap s=<m> <source>-library``; ``file``: ``harecap-s<m>-<name>/`` with the given file;
* ``calibration``: ReCAP on the evaluated recipes at other seeds into ``recap-calibration/``,
  ``rules/<library>-cal-s<m>.json`` and ``harecap-s<m>[-<source>]-certified/`` played with
  ``grounder.certify``, label ``harecap s=<m>[ <source>-library] certified <max_error>``.

With ``grounder.plan_reflexes`` every HaReCAP folder ends in ``-plans`` and its label in
``+plans``; with ``grounder.shadow_rate`` in ``-shadow`` and ``+shadow``, so one folder holds
the stages with and without them side by side.
"""

from __future__ import annotations

import glob
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harecap.config import RunConfig, config_from_data
from harecap.core import Task
from harecap.experiments.plan import Design, GrounderSettings, Library

BASELINE = "recap"
"""The baseline's folder and label."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Play:
    """Play one config into ``out/<name>``."""

    name: str
    label: str
    shown: str
    """The label of its progress display (names the held-out fold)."""
    config: RunConfig
    tasks: tuple[Task, ...] | None = None
    """Exactly these tasks (runs away from the evaluation); ``None``: the config's selection."""
    episodes: int
    library: Path | None = None
    min_support: int | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class Learn:
    """Learn ``path`` from the successes of ``out/<run>`` (of ``task_ids`` only) and ``pool``."""

    path: Path
    run: str
    task_ids: frozenset[str] | None = None
    pool: tuple[Path, ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class Calibrate:
    """Calibrate ``library`` on the finished episodes of ``out/<run>`` at ``min_support``."""

    library: Path
    target: Path
    run: str
    min_support: int


Step = Play | Learn | Calibrate


@dataclass(frozen=True, slots=True, kw_only=True)
class AwayTasks:
    """The tasks of the runs away from the evaluation, chosen before anything is played."""

    sources: Mapping[str, tuple[Task, ...]]
    """Per library source (``seeds``, ``train``) the tasks its ReCAP run plays."""
    calibration: tuple[Task, ...] = ()


def experiment_steps(
    baseline: RunConfig, out: Path, design: Design, selected: Sequence[Task], away: AwayTasks
) -> list[Step]:
    """Every step of the experiment of ``baseline`` into ``out``, in the order they run."""
    rules = out / "rules"
    count = len(selected) * baseline.repeats
    steps: list[Step] = [
        Play(name=BASELINE, label=BASELINE, shown=BASELINE, config=baseline, episodes=count)
    ]
    if "all" in {lib.key for lib in design.libraries} | {design.calibrated}:
        steps.append(Learn(path=rules / "all.json", run=BASELINE, pool=design.pool))
    for library in design.libraries:
        steps += _library_steps(baseline, rules, library, design.grounder, selected, away)
    if design.calibration is not None:
        steps += _calibration_steps(baseline, rules, design, away.calibration, count)
    return [_with_grounder(s, design.grounder) for s in steps]


def _library_steps(
    baseline: RunConfig,
    rules: Path,
    library: Library,
    grounder: GrounderSettings,
    selected: Sequence[Task],
    away: AwayTasks,
) -> list[Step]:
    """One library's steps: its source run and learning when it has them, then its stages."""
    supports = library.thresholds(grounder)
    if library.source == "heldout":
        return _heldout_steps(baseline, rules, supports, selected)
    count = len(selected) * baseline.repeats
    if library.source == "in_sample":
        return _stages(baseline, rules / "all.json", supports, count)
    if library.source == "file":
        assert library.path is not None  # the plan's validator saw to it
        return _stages(baseline, library.path, supports, count, name=library.key)
    source = library.source
    tasks = away.sources[source]
    run = f"recap-{source}"
    cfg = source_config(baseline, source, tasks)
    played = len(tasks) * cfg.repeats
    return [
        Play(
            name=run,
            label=cfg.display_label,
            shown=cfg.display_label,
            config=cfg,
            tasks=tuple(tasks),
            episodes=played,
        ),
        Learn(path=rules / f"{source}.json", run=run),
        *_stages(baseline, rules / f"{source}.json", supports, count, name=source),
    ]


def _stages(
    baseline: RunConfig, library: Path, supports: Sequence[int], count: int, name: str = ""
) -> list[Step]:
    """HaReCAP with ``library`` at each threshold, in ``harecap-s<m>[-<name>]``.

    Labelled ``harecap s=<m> <name>-library``; the in-sample stages keep the derived label.
    """
    return [
        _harecap(
            baseline,
            f"harecap-s{m}-{name}" if name else f"harecap-s{m}",
            library,
            m,
            episodes=count,
            label=f"harecap s={m} {name}-library" if name else "",
        )
        for m in supports
    ]


def _heldout_steps(
    baseline: RunConfig, rules: Path, supports: Sequence[int], selected: Sequence[Task]
) -> list[Step]:
    """Two fold libraries, and each fold played with the other fold's library."""
    folds = assign_folds(selected)
    fold_ids = [frozenset(t.id for t in selected if folds[t.id] == f) for f in (0, 1)]
    libraries = [rules / f"fold{f + 1}.json" for f in (0, 1)]
    steps: list[Step] = [
        Learn(path=libraries[f], run=BASELINE, task_ids=fold_ids[f]) for f in (0, 1)
    ]
    for m in supports:
        label = f"harecap s={m} held-out"
        for f in (0, 1):
            if fold_ids[f]:
                steps.append(
                    _harecap(
                        baseline,
                        f"harecap-s{m}-heldout-{f + 1}",
                        libraries[1 - f],
                        m,
                        episodes=len(fold_ids[f]) * baseline.repeats,
                        label=label,
                        shown=f"{label} fold {f + 1}/2 (rules of fold {2 - f})",
                        task_ids=fold_ids[f],
                    )
                )
    return steps


def _calibration_steps(
    baseline: RunConfig, rules: Path, design: Design, tasks: Sequence[Task], count: int
) -> list[Step]:
    """ReCAP on the calibration tasks, the library calibrated there, HaReCAP certified."""
    cfg = source_config(baseline, "calibration", tasks)
    steps: list[Step] = [
        Play(
            name="recap-calibration",
            label=cfg.display_label,
            shown=cfg.display_label,
            config=cfg,
            tasks=tuple(tasks),
            episodes=len(tasks) * cfg.repeats,
        )
    ]
    for stage in certify_plan(design, rules):
        steps.append(
            Calibrate(
                library=stage.library,
                target=stage.calibrated,
                run="recap-calibration",
                min_support=stage.min_support,
            )
        )
        steps.append(
            _harecap(
                baseline,
                stage.name,
                stage.calibrated,
                stage.min_support,
                episodes=count,
                label=stage.label,
                certify=stage.certify,
            )
        )
    return steps


@dataclass(frozen=True, slots=True, kw_only=True)
class CertifiedStage:
    """One certified HaReCAP stage: its library, calibrated copy and run."""

    label: str
    name: str
    """The run directory's name in the experiment folder."""
    library: Path
    calibrated: Path
    min_support: int
    certify: Mapping[str, Any]
    """The stage's ``grounder.certify`` setting."""


def certify_plan(design: Design, rules: Path) -> list[CertifiedStage]:
    """The certified stages of a design with a calibration, one per ``m``.

    The library certified is ``design.calibrated``: the first library learned away from the
    evaluation, else the in-sample one (``all``).

    >>> from harecap.experiments.plan import Calibration
    >>> d = Design(libraries=[Library(source="seeds")], grounder={"supports": [2]},
    ...            calibration=Calibration(max_error=0.01))
    >>> [(s.name, s.calibrated.name) for s in certify_plan(d, Path("rules"))]
    [('harecap-s2-seeds-certified', 'seeds-cal-s2.json')]
    >>> certify_plan(d, Path("rules"))[0].label
    'harecap s=2 seeds-library certified 0.01'
    """
    if design.calibration is None:
        return []
    name = design.calibrated
    library = next((lib for lib in design.libraries if lib.key == name), None)
    source = library.path if library is not None and library.path else rules / f"{name}.json"
    named = "" if name == "all" else f"-{name}"
    shown = "" if name == "all" else f" {name}-library"
    calibration = design.calibration
    return [
        CertifiedStage(
            label=f"harecap s={m}{shown} certified {calibration.max_error:g}",
            name=f"harecap-s{m}{named}-certified",
            library=source,
            calibrated=rules / f"{name}-cal-s{m}.json",
            min_support=m,
            certify={"max_error": calibration.max_error, "pool": calibration.pool},
        )
        for m in design.grounder.supports
    ]


def _harecap(
    baseline: RunConfig,
    name: str,
    library: Path,
    min_support: int,
    *,
    episodes: int,
    label: str = "",
    shown: str = "",
    task_ids: frozenset[str] | None = None,
    certify: Mapping[str, Any] | None = None,
) -> Play:
    """One HaReCAP stage: the baseline with ``library`` behind its grounder at ``min_support``."""
    cfg = harecap_config(
        baseline,
        library=library,
        min_support=min_support,
        label=label,
        task_ids=task_ids,
        certify=certify,
    )
    return Play(
        name=name,
        label=cfg.display_label,
        shown=shown or cfg.display_label,
        config=cfg,
        episodes=episodes,
        library=library,
        min_support=min_support,
    )


def _with_grounder(step: Step, grounder: GrounderSettings) -> Step:
    """A HaReCAP stage with the plan's plan reflexes and shadow checks (other steps as given)."""
    if not isinstance(step, Play) or step.library is None:
        return step
    name, cfg, shown = step.name, step.config, step.shown
    if grounder.plan_reflexes:
        cfg = with_plan_reflexes(cfg)
        name, shown = f"{name}-plans", f"{shown} +plans" if shown != step.label else ""
    if grounder.shadow_rate:
        cfg = _with_shadow(cfg, grounder.shadow_rate)
        name, shown = f"{name}-shadow", f"{shown} +shadow" if shown else ""
    label = cfg.display_label
    return Play(
        name=name,
        label=label,
        shown=shown or label,
        config=cfg,
        tasks=step.tasks,
        episodes=step.episodes,
        library=step.library,
        min_support=step.min_support,
    )


def source_config(baseline: RunConfig, source: str, tasks: Sequence[Task]) -> RunConfig:
    """The baseline's config for a run away from the evaluation: its own label and tasks."""
    data: dict[str, Any] = baseline.model_dump(mode="json")
    data["label"] = f"recap ({source} tasks)"
    data["suite"] = _exactly(data["suite"], [t.id for t in tasks])
    return config_from_data(data, where=f"the {source} library-source run")


def _exactly(suite: Mapping[str, Any], task_ids: Sequence[str]) -> dict[str, Any]:
    """A suite section that selects exactly ``task_ids`` (no exclusion, limit or shard)."""
    tasks = [glob.escape(i) for i in task_ids]
    return {**suite, "tasks": tasks, "exclude": [], "limit": None, "shard": None}


def harecap_config(
    baseline: RunConfig,
    *,
    library: Path,
    min_support: int,
    label: str = "",
    task_ids: Sequence[str] | set[str] | frozenset[str] | None = None,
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
        data["suite"] = _exactly(data["suite"], sorted(task_ids))
    return config_from_data(data, where=f"HaReCAP s={min_support} twin of the baseline")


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


def _with_shadow(cfg: RunConfig, rate: float) -> RunConfig:
    """A HaReCAP config that shadow-checks ``rate`` of its firings, labelled `` +shadow``."""
    data: dict[str, Any] = cfg.model_dump(mode="json")
    data["grounder"] = {**data["grounder"], "shadow_rate": rate}
    data["label"] = f"{cfg.display_label} +shadow"
    return config_from_data(data, where=f"{cfg.display_label} with shadow checks")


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
