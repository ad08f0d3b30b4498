"""Parse a model's reply into a plan: pure functions, no state."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any, Literal

from harecap.errors import ReplyParseError
from harecap.files import JSONTextError, loads_json

_FENCE = re.compile(r"`+(?:json)?", re.IGNORECASE)

ParseFailure = Literal["json", "schema"]
"""Why a reply was rejected: not JSON at all, or JSON of the wrong shape."""


@dataclass(frozen=True, slots=True)
class PlanReply:
    """A valid ReCAP reply: a thought and the ordered subtasks of the current node."""

    think: str
    subtasks: tuple[str, ...]


class PlanParseError(ReplyParseError):
    """A reply that is not a plan; ``failure`` says whether JSON decoding or the schema failed."""

    def __init__(self, message: str, *, failure: ParseFailure, data: Any = None) -> None:
        super().__init__(message)
        self.failure: ParseFailure = failure
        self.data = data
        """The decoded JSON value when ``failure == "schema"``."""


def strip_fences(text: str) -> str:
    r"""Remove every run of backticks and a ``json`` tag right after it, as the original does.

    >>> strip_fences('```json\n{"a": 1}\n```')
    '\n{"a": 1}\n'
    """
    return _FENCE.sub("", text)


def parse_plan_reply(text: str) -> PlanReply:
    """Decode a reply into a :class:`PlanReply`, or raise :class:`PlanParseError`.

    The reply must be a JSON object with a string ``think`` and a list of strings ``subtasks``
    (extra keys are ignored). Anything ``json.loads`` rejects, including nesting too deep for
    the decoder and integer literals past Python's digit limit, is a ``"json"`` failure, so the
    agent answers it as the official code does: the JSON error message and the same prompt.
    The original code checks no schema; the agent logs a deviation when
    this check rejects a reply that is valid JSON.

    >>> parse_plan_reply('```json {"think": "t", "subtasks": ["a", "b"]} ```')
    PlanReply(think='t', subtasks=('a', 'b'))
    >>> parse_plan_reply('{"subtasks": []}')
    Traceback (most recent call last):
    ...
    harecap.agents.replies.PlanParseError: the reply lacks the key "think" (a string)
    """
    try:
        data = loads_json(strip_fences(text))
    except JSONTextError as e:
        raise PlanParseError(f"the reply is not valid JSON ({e.msg})", failure="json") from None
    return plan_from_json(data)


def plan_from_json(data: Any) -> PlanReply:
    """Check the shape of a decoded reply; raise :class:`PlanParseError` naming what is wrong."""

    def bad(message: str) -> PlanParseError:
        return PlanParseError(message, failure="schema", data=data)

    if not isinstance(data, dict):
        raise bad(f"the reply must be a JSON object, not {type(data).__name__}")
    if "think" not in data:
        raise bad('the reply lacks the key "think" (a string)')
    if "subtasks" not in data:
        raise bad('the reply lacks the key "subtasks" (a list of strings)')
    think, subtasks = data["think"], data["subtasks"]
    if not isinstance(think, str):
        raise bad(f'"think" must be a string, not {type(think).__name__}')
    if not isinstance(subtasks, list):
        raise bad(f'"subtasks" must be a list of strings, not {type(subtasks).__name__}')
    for item in subtasks:
        if not isinstance(item, str):
            raise bad(f'every item of "subtasks" must be a string, not {type(item).__name__}')
    return PlanReply(think=think, subtasks=tuple(subtasks))


def plan_json(reply: PlanReply) -> str:
    """The JSON text of a reply, as a synthetic assistant message holds it.

    >>> plan_json(PlanReply("ok", ("Do nothing",)))
    '{"think": "ok", "subtasks": ["Do nothing"]}'
    """
    return json.dumps({"think": reply.think, "subtasks": list(reply.subtasks)})


@dataclass(frozen=True, slots=True)
class StepReply:
    """A flat baseline's reply: its reasoning and the action line (``None`` if there is none)."""

    reasoning: str
    action: str | None
    thought_only: bool = False
    """True when the reply is an ALFWorld-style ``think: ...`` step with no action."""


_ACTION_LINE = re.compile(r"^\s*Action\s*:\s*(.+?)\s*$", re.MULTILINE | re.IGNORECASE)
_THINK_STEP = re.compile(r"^\s*think\s*:", re.IGNORECASE)


def parse_step_reply(text: str) -> StepReply:
    r"""Split a ``Reasoning: ... / Action: ...`` reply; the last ``Action:`` line wins.

    >>> parse_step_reply("Reasoning: go.\nAction: Move robot1 from table1 to board1").action
    'Move robot1 from table1 to board1'
    >>> parse_step_reply("think: first find the mug.").thought_only
    True
    """
    matches = list(_ACTION_LINE.finditer(text))
    if matches:
        last = matches[-1]
        return StepReply(reasoning=text[: last.start()].strip(), action=last.group(1))
    return StepReply(
        reasoning=text.strip(), action=None, thought_only=bool(_THINK_STEP.match(text))
    )
