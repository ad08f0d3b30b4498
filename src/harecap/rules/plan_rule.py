"""A plan rule: a learned decomposition of a non-leaf task, as a library file stores it."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple


def plan_id(task_key: str, parents: int, keys: Sequence[str]) -> str:
    """Short content hash of a plan rule: parent task key, its id count and its subtask keys.

    >>> plan_id("bring tomato# to sink#", 2, ["move {F0} from {F1} to {P1}", "place {P0} on {P1}"])
    'dd4e715eabf8'
    """
    text = "\0".join([task_key, str(parents), *keys])
    return hashlib.sha256(f"plan\0{text}".encode()).hexdigest()[:12]


class PlanExample(NamedTuple):
    """One recorded DOWN call a plan rule was learned from."""

    episode_id: str
    task: str
    subtasks: tuple[str, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanRule:
    """A canonical decomposition: a non-leaf task key -> an ordered list of subtask templates.

    Templates name ids by slot: ``{P0}``.. are the parent task's ids in order of first mention,
    ``{F0}``.. the other ids the subtasks mention, found in a new observation by ``binders``.
    """

    task_key: str
    """Canonical key of the parent task, e.g. ``"bring tomato# to sink#"``."""
    parents: int
    """Distinct ids of the parent task (slots ``P0``..)."""
    subtasks: tuple[str, ...]
    """Output templates, the most common surface form, e.g. ``("Move {F0} from {F1} to {P1}",)``."""
    keys: tuple[str, ...]
    """Canonical key of each subtask with slot names (the decomposition's identity)."""
    binders: tuple[tuple[str, ...], ...] = ()
    """Per free slot ``F0``.., the binders common to every example (``only:robot``,
    ``fact:{F0} is at {F1}``), sorted."""
    conditions: tuple[str, ...] = ()
    """Facts over slots only that held in every example (``{F0} has no players at it``): the
    state the decomposition relied on; each must hold again for the plan to fire."""
    support: int
    """Distinct successful episodes in which this decomposition was chosen for this task key."""
    episodes: tuple[str, ...] = ()
    examples: tuple[PlanExample, ...] = ()

    @property
    def id(self) -> str:
        """Content hash of the keys (:func:`plan_id`)."""
        return plan_id(self.task_key, self.parents, self.keys)
