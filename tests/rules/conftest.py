"""Builders of small trajectories for the rules tests (written with the real JsonlRecorder)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import pytest

from harecap.core import ActionSource, IdSyntax
from harecap.trajectory import (
    Action,
    EpisodeEnd,
    EpisodeStart,
    JsonlRecorder,
    LLMCall,
    NodePush,
    UsageRecord,
)

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
AW = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b")

Leaf = tuple[str, str, ActionSource, Sequence[str]]
"""(leaf task, executed action, source, valid actions at that step)."""

WriteEpisode = Callable[..., Path]


def write_episode_file(
    path: Path,
    *,
    episode_id: str,
    success: bool,
    leaves: Sequence[Leaf],
    env: str = "robotouille",
    syntax: IdSyntax | None = RT,
    finished: bool = True,
) -> Path:
    """One episode: per leaf a node push, a strict grounding call (source llm) and the action."""
    recorder = JsonlRecorder(path)
    recorder.record(
        EpisodeStart(
            episode_id=episode_id,
            task_id=episode_id,
            env=env,
            suite=f"{env}/test",
            goal="make lunch",
            max_steps=50,
            method="recap",
            model="scripted",
            id_pattern=syntax.pattern if syntax else "",
            id_type_group=syntax.type_group if syntax else 1,
        )
    )
    recorder.record(NodePush(node_id="n0", parent_id=None, depth=0, task="make lunch"))
    for t, (task, action, source, valid) in enumerate(leaves, start=1):
        node_id = f"n{t}"
        recorder.record(NodePush(node_id=node_id, parent_id="n0", depth=1, task=task, call_id=0))
        call_id = None
        if source == "llm":
            call_id = t
            recorder.record(
                LLMCall(
                    call_id=t,
                    node_id=node_id,
                    depth=1,
                    prompt_kind="down",
                    down=True,
                    messages=[],
                    raw=f'{{"think": "", "subtasks": ["{action}"]}}',
                    parsed={"think": "", "subtasks": [action]},
                    grounding=True,
                    usage=UsageRecord(prompt_tokens=10, completion_tokens=5),
                )
            )
        recorder.record(
            Action(
                t=t,
                action=action,
                source=source,
                node_id=node_id,
                node_task=task,
                depth=1,
                call_id=call_id,
                valid_actions=list(valid),
                observation="ok",
            )
        )
    if finished:
        recorder.record(
            EpisodeEnd(
                success=success,
                steps=len(leaves),
                termination="goal" if success else "max_steps",
            )
        )
    recorder.close()
    return path


@pytest.fixture
def write_episode(tmp_path: Path) -> WriteEpisode:
    """``write_episode(name, **kw)`` writes ``tmp_path/run/episodes/<name>.jsonl``."""

    def write(name: str, **kwargs: object) -> Path:
        path = tmp_path / "run" / "episodes" / f"{name}.jsonl"
        return write_episode_file(path, **kwargs)  # type: ignore[arg-type]

    return write
