"""docs/trajectory.md names every event kind and every field that harecap.trajectory writes."""

from __future__ import annotations

import typing
from pathlib import Path

import pytest
from pydantic import BaseModel

from harecap.trajectory import EpisodeCounts, Event, UsageRecord

DOC = (Path(__file__).resolve().parents[1] / "docs" / "trajectory.md").read_text(encoding="utf-8")
COMMON = ("v", "kind", "ts")
"""The fields every event has; the page names them once, before the table."""


def _events() -> list[type[BaseModel]]:
    union = typing.get_args(Event)[0]
    return list(typing.get_args(union))


def _kind(event: type[BaseModel]) -> str:
    default = event.model_fields["kind"].default
    assert isinstance(default, str)
    return default


def _row(kind: str) -> str:
    rows = [line for line in DOC.splitlines() if line.startswith(f"| `{kind}` |")]
    assert len(rows) == 1, f"docs/trajectory.md needs one table row for the event {kind!r}"
    return rows[0]


def test_the_walk_finds_every_event() -> None:
    kinds = {_kind(event) for event in _events()}
    assert {"episode_start", "llm_call", "plan_reflex", "window_trim", "episode_end"} <= kinds
    assert len(kinds) == len(_events())


@pytest.mark.parametrize("event", _events(), ids=_kind)
def test_each_event_row_names_every_field(event: type[BaseModel]) -> None:
    row = _row(_kind(event))
    missing = [f for f in event.model_fields if f not in COMMON and f"`{f}`" not in row]
    assert not missing, f"the {_kind(event)!r} row of docs/trajectory.md lacks {missing}"


def test_the_common_fields_usage_records_and_counters_are_named() -> None:
    named = [*COMMON, *UsageRecord.model_fields, *EpisodeCounts.model_fields]
    assert [f for f in named if f"`{f}`" not in DOC] == []


def test_every_window_trim_reason_is_named() -> None:
    reasons = typing.get_args(typing.get_type_hints(_window_trim())["reason"])
    row = _row("window_trim")
    assert "server_context" in reasons
    assert [r for r in reasons if f"`{r}`" not in row] == []


def _window_trim() -> type[BaseModel]:
    return next(event for event in _events() if _kind(event) == "window_trim")
