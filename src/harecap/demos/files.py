"""Build the demo files from the envs and write them (``harecap demos build``)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

from harecap.core import Task
from harecap.demos import DEMO_NAMES, read_record
from harecap.demos.build import demo_record, dumps
from harecap.demos.sources import Planner, alfworld_traces, robotouille_trace
from harecap.errors import ConfigError


def build_files(
    *,
    robotouille_dir: Path | None = None,
    alfworld_dir: Path | None = None,
    only: Iterable[str] = ("robotouille", "alfworld"),
    robotouille_planner: Planner | None = None,
    alfworld_planner: Planner | None = None,
) -> dict[str, str]:
    """The text of each demo file, by name, built from fresh expert runs.

    Args:
        robotouille_dir: the Robotouille data folder (default: found as the env finds it).
        alfworld_dir: the ALFWorld data folder (default: found as the env finds it).
        only: which envs to build: ``robotouille``, ``alfworld`` or both.
        robotouille_planner: gives the actions instead of the Robotouille expert search.
        alfworld_planner: gives the actions instead of the ALFWorld walkthrough.
    """
    wanted = set(only)
    unknown = wanted - {"robotouille", "alfworld"}
    if unknown:
        raise ConfigError(f"unknown demo env(s) {sorted(unknown)}; use robotouille or alfworld")
    files: dict[str, str] = {}
    if "robotouille" in wanted:
        trace = robotouille_trace(robotouille_dir, planner=robotouille_planner)
        files["robotouille_cheese_onion_sandwich"] = dumps(demo_record(trace, "robotouille_sync"))
    if "alfworld" in wanted:
        traces = alfworld_traces(alfworld_dir, planner=alfworld_planner)
        for task_type, trace in traces.items():
            files[f"alfworld_{task_type}"] = dumps(demo_record(trace, "alfworld"))
    assert set(files) <= set(DEMO_NAMES)
    return files


def stored_planner(task: Task) -> list[str]:
    """The expert actions stored in the current demo file of ``task`` (for ``--replay``).

    Raises:
        ConfigError: no stored demo comes from ``task``.
    """
    for name in DEMO_NAMES:
        source = read_record(name)["source"]
        if source["task_id"] == task.id:
            return list(source["expert_actions"])
    raise ConfigError(f"no stored demo comes from task {task.id!r}; build without --replay")


def write_files(files: Mapping[str, str], out_dir: Path) -> list[Path]:
    """Write demo files into ``out_dir``; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in sorted(files.items()):
        path = out_dir / f"{name}.json"
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return paths
