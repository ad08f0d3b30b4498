"""Writing replies the way each protocol expects them, and the malformed ones of the error model.

ReCAP wants one JSON object ``{"think": ..., "subtasks": [...]}``; the flat baselines want a
``Reasoning: ...`` line and an ``Action: ...`` line. A malformed reply is one of the mistakes
real models make: a missing comma between the keys, a cut-off object, prose around the JSON, or
(flat) no ``Action:`` line at all.
"""

from __future__ import annotations

import json
import random
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class PlanAnswer:
    """A ReCAP reply before rendering."""

    think: str
    subtasks: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class StepAnswer:
    """A flat baseline's reply before rendering (``action=None``: no action line)."""

    reasoning: str
    action: str | None


def render_plan(answer: PlanAnswer) -> str:
    """The JSON text of a plan reply.

    >>> render_plan(PlanAnswer("go", ("Do nothing",)))
    '{"think": "go", "subtasks": ["Do nothing"]}'
    """
    return json.dumps({"think": answer.think, "subtasks": list(answer.subtasks)})


def malformed_plan(answer: PlanAnswer, draw: random.Random) -> str:
    """A reply a JSON parser rejects, in one of the ways models get it wrong.

    >>> text = malformed_plan(PlanAnswer("t", ("a",)), random.Random(0))
    >>> try:
    ...     json.loads(text)
    ... except json.JSONDecodeError:
    ...     print("rejected")
    rejected
    """
    think = json.dumps(answer.think)
    subtasks = json.dumps(list(answer.subtasks))
    forms = (
        f'{{"think": {think} "subtasks": {subtasks}}}',
        f'{{"think": {think}, "subtasks": {subtasks}',
        f'Here is my plan:\n{{"think": {think}, "subtasks": {subtasks}}}',
        f"{{'think': {think}, 'subtasks': {subtasks}}}",
        f'{{"think": {think}, "subtasks": {subtasks},}}',
    )
    return forms[draw.randrange(len(forms))]


def render_step(answer: StepAnswer) -> str:
    r"""The ``Reasoning:``/``Action:`` text of a flat step.

    >>> render_step(StepAnswer("Go.", "look"))
    'Reasoning: Go.\nAction: look'
    """
    if answer.action is None:
        return answer.reasoning
    return f"Reasoning: {answer.reasoning}\nAction: {answer.action}"


def malformed_step(answer: StepAnswer, draw: random.Random) -> str:
    """A flat reply without an ``Action:`` line."""
    if draw.random() < 0.5 or answer.action is None:
        return f"Reasoning: {answer.reasoning}"
    action = answer.action[:1].lower() + answer.action[1:]
    return f"Reasoning: {answer.reasoning}\nNext I will {action}."
