"""A whole plan: every baseline of it, its experiments and the report over the folder.

``run_plan(plan, baselines, out)`` plays a plan's baselines and one
:func:`~harecap.experiments.experiment.run_experiment` per baseline. A plan with one
``baseline`` plays straight into ``out``; one with ``baselines`` (the paper's protocol:
Robotouille's synchronous and asynchronous suites and ALFWorld) plays every baseline first,
each into ``out/<suite>/recap``, then each suite's experiment into ``out/<suite>/``, whose
in-sample library pools the other baselines of the same env with ``pool_suites`` (the paper
pools Robotouille's two splits). Every step is a run directory, so rerunning resumes it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from harecap.config import RunConfig, config_from_data, config_hash, load_config
from harecap.experiments.experiment import Experiment, Players, plan_steps, run_experiment
from harecap.experiments.folder import FolderReport, write_folder_report
from harecap.experiments.plan import ExperimentPlan
from harecap.experiments.stages import BASELINE, Calibrate, Learn, Play
from harecap.merge import apply_overrides, recursive_merge
from harecap.report.billing import parse_prices
from harecap.runs.layout import RunDir
from harecap.runs.progress import Progress
from harecap.runs.runner import run_suite


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanRun:
    """What :func:`run_plan` played: one experiment per baseline, in the plan's order."""

    out: Path
    experiments: Mapping[str, Experiment]
    """By suite name (``""``: the single baseline of a ``baseline:`` plan)."""

    @property
    def run_dirs(self) -> list[Path]:
        """Every run directory, suite by suite, baseline first."""
        return [d for e in self.experiments.values() for d in e.run_dirs]


def load_baselines(
    plan: ExperimentPlan, overrides: Sequence[str], updates: Mapping[str, Any]
) -> dict[str, RunConfig]:
    """The run config of every baseline of ``plan``, with the command's overrides and flags.

    Raises:
        ConfigError: A config file is missing or invalid.
    """
    baselines = {}
    for name, given in plan.named_baselines().items():
        if isinstance(given, Path):
            baselines[name] = load_config(given, overrides, updates=updates)
        else:
            data = recursive_merge(apply_overrides(given, overrides), updates)
            where = f"the plan's baseline {name}".rstrip()
            baselines[name] = config_from_data(data, where=where, overrides=overrides)
    return baselines


def default_folder(
    plan_path: Path, plan: ExperimentPlan, baselines: Mapping[str, RunConfig]
) -> Path:
    """``experiment-<config>-<hash>`` for one baseline file, else ``<plan>-<hash>``."""
    if plan.baselines is None:
        stem = plan.baseline.stem if isinstance(plan.baseline, Path) else plan_path.stem
        return Path(f"experiment-{stem}-{config_hash(baselines[''])[:8]}")
    digest = hashlib.sha256("".join(config_hash(c) for c in baselines.values()).encode())
    return Path(f"{plan_path.stem}-{digest.hexdigest()[:8]}")


def suite_folder(out: Path, name: str) -> Path:
    """Where a baseline's experiment goes: ``out`` itself, or ``out/<suite>``."""
    return out / name if name else out


def _designs(
    plan: ExperimentPlan, baselines: Mapping[str, RunConfig], out: Path
) -> dict[str, ExperimentPlan]:
    """Each suite's design: the plan, with the other baselines of its env pooled if asked."""
    designs = {}
    for name, cfg in baselines.items():
        pooled = [
            suite_folder(out, other) / BASELINE
            for other, other_cfg in baselines.items()
            if plan.pool_suites and other != name and other_cfg.env.kind == cfg.env.kind
        ]
        designs[name] = plan.model_copy(update={"pool": (*plan.pool, *pooled)})
    return designs


def run_plan(
    plan: ExperimentPlan,
    baselines: Mapping[str, RunConfig],
    out: Path,
    players: Players | None = None,
) -> PlanRun:
    """Play every baseline and experiment of ``plan`` into ``out`` (see the module docstring).

    Raises:
        ConfigError: A baseline is not a ReCAP config, or a stage cannot be chosen (checked for
            every baseline before anything is played).
    """
    players = players or Players()
    designs = _designs(plan, baselines, out)
    for name, cfg in baselines.items():  # every check before anything is played
        plan_steps(cfg, suite_folder(out, name), designs[name], build=players.build)
    if len(baselines) > 1:
        for name, cfg in baselines.items():
            folder = suite_folder(out, name) / BASELINE
            run_suite(
                cfg,
                RunDir(folder),
                workers=players.workers,
                retry_errors=players.retry_errors,
                progress=_shown(players, name)(BASELINE, folder),
            )
    experiments = {
        name: run_experiment(
            cfg,
            suite_folder(out, name),
            designs[name],
            players=replace(players, progress=_shown(players, name)),
        )
        for name, cfg in baselines.items()
    }
    return PlanRun(out=out, experiments=experiments)


def _shown(players: Players, suite: str) -> Any:
    """The progress factory of one suite: its stages' labels prefixed with the suite."""
    show = players.progress or (lambda label, run_dir: None)

    def stage(label: str, run_dir: Path) -> Progress | None:
        return show(f"{suite}: {label}" if suite else label, run_dir)

    return stage


def library_names(
    plan: ExperimentPlan, baselines: Mapping[str, RunConfig], out: Path
) -> dict[Path, str | None]:
    """With ``pool_suites``: each env's pooled library listed once, named by its suites."""
    if not plan.pool_suites:
        return {}
    names: dict[Path, str | None] = {}
    for env in dict.fromkeys(cfg.env.kind for cfg in baselines.values()):
        members = [n for n, cfg in baselines.items() if cfg.env.kind == env]
        libraries = [suite_folder(out, n) / "rules" / "all.json" for n in members]
        label = f"{env} ({' + '.join(members)})" if len(members) > 1 else members[0]
        names.update(dict.fromkeys(libraries[1:]))
        names[libraries[0]] = label
    return names


def dry_run_lines(plan: ExperimentPlan, baselines: Mapping[str, RunConfig], out: Path) -> list[str]:
    """What :func:`run_plan` would do, one line per step; plays nothing.

    Raises:
        ConfigError: As :func:`run_plan` would before playing.
    """
    lines = []
    total = 0
    for name, design in _designs(plan, baselines, out).items():
        folder = suite_folder(out, name)
        for step in plan_steps(baselines[name], folder, design):
            if isinstance(step, Play):
                total += step.episodes
                lines.append(
                    f"play  {folder / step.name}  '{step.label}'  {step.episodes} episodes"
                )
            elif isinstance(step, Learn):
                sources = " + ".join(str(p) for p in (folder / step.run, *step.pool))
                lines.append(f"learn {step.path}  from {sources}")
            elif isinstance(step, Calibrate):
                lines.append(f"calibrate {step.target}  from {step.library} on {folder / step.run}")
    lines.append(f"report {out / 'report'}  ({total} episodes in the plan's stages)")
    return lines


def report_plan(
    plan: ExperimentPlan, baselines: Mapping[str, RunConfig], done: PlanRun
) -> FolderReport:
    """Write the report over every stage of the plan's folder (see :mod:`~.folder`)."""
    prices = parse_prices(plan.report.prices) if plan.report.prices is not None else None
    return write_folder_report(
        done.out,
        list(done.experiments.values()),
        seed=plan.report.seed,
        prices=prices,
        names=library_names(plan, baselines, done.out),
        suites=list(baselines) if plan.baselines is not None else [],
    )


def errored_stages(done: PlanRun) -> list[str]:
    """The labels of the stages with an errored episode."""
    return [
        f"{name}: {s.label}" if name else s.label
        for name, experiment in done.experiments.items()
        for s in experiment.stages
        if any(r.status == "error" for r in s.results)
    ]
