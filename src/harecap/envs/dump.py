"""The step record of the environments' conformance dumps (``harecap env dump ...``)."""

from __future__ import annotations

from typing import Any

from harecap.core import Observation


def step_record(action: str | None, observation: Observation, done: bool) -> dict[str, Any]:
    """One step of a dump: the action played (``None`` for the reset) and what it showed.

    >>> step_record(None, Observation(text="hi", valid_actions=("wait",)), False)
    {'action': None, 'observation': 'hi', 'valid_actions': ['wait'], 'done': False}
    """
    return {
        "action": action,
        "observation": observation.text,
        "valid_actions": list(observation.valid_actions),
        "done": done,
    }
