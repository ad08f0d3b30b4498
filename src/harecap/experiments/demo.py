"""The offline demo's baselines (``harecap demo``): the simulated LLM on both benchmarks."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from harecap.config import RunConfig, config_from_data
from harecap.errors import ConfigError, DataNotFoundError
from harecap.experiments.experiment import Players, ProgressFactory, run_experiment
from harecap.report.build import build_report, write_report
from harecap.report.document import Report
from harecap.runs.tasks import suite_tasks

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


@dataclass(frozen=True, slots=True, kw_only=True)
class DemoRun:
    """What :func:`run_demo` wrote."""

    report: Report
    files: tuple[Path, ...]


def run_demo(
    out: Path,
    parts: Sequence[DemoPart],
    *,
    progress: Callable[[str], ProgressFactory],
    say: Callable[[str], None],
) -> DemoRun:
    """Play each part's experiment into ``out/<name>`` and write one report over them all.

    ``progress(name)`` makes the progress factory of a part; ``say`` prints a part's note as
    it starts (and the reason a part with no data is skipped).

    Raises:
        DataNotFoundError: No part could run.
    """
    folders: list[Path] = []
    for part in parts:
        if part.note:
            say(part.note)
        try:
            players = Players(progress=progress(part.name))
            done = run_experiment(part.config, out / part.name, players=players)
        except DataNotFoundError as e:
            say(f"skipped the {part.name} demo: {e}")
            continue
        folders.extend(done.run_dirs)
    if not folders:
        raise DataNotFoundError("no demo could run; see the messages above")
    report = build_report(folders, view="../view/index.html")
    files = write_report(report, out / "report")
    return DemoRun(report=report, files=tuple(files))
