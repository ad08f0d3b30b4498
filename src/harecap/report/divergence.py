"""Why a method lost a task its baseline solved: the first point where two episodes part.

Two episodes of one task (paired by ``(task_id, sample_index)``) are compared action by action.
The first executed action that differs says what happened:

* ``same_actions``: there is none; the method's actions are a prefix of the baseline's, so it
  stopped on the baseline's path (e.g. a false "done" at the root). No grounding decision made
  it lose: the env saw the same steps.
* ``rule_action``: a rule firing chose another action than the baseline's model at the same
  node task after the same steps: a grounding the rules got wrong, or the model slipped in the
  baseline (read the case).
* ``other_action``: the model, the exact shortcut or a rule at another node acted differently
  after the same steps: the plans had already parted (different wording gives a model other
  choices).

Pure functions over trajectories; ``benchmarks/success_divergence.py`` prints them for an
experiment folder.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

from harecap.trajectory import Action, Episode

DivergenceKind = Literal["same_actions", "rule_action", "other_action"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Divergence:
    """Where an episode first parts from its baseline twin."""

    kind: DivergenceKind
    step: int
    """Actions the two episodes share before they part (the method's length for same_actions)."""
    node_task: str = ""
    """The method's node task at the parting action (empty for same_actions)."""
    action: str = ""
    """The method's action there."""
    source: str = ""
    """Who chose it: ``llm``, ``exact_shortcut``, ``rule``..."""
    baseline_action: str = ""
    """The baseline's action at that step (empty when the baseline had stopped)."""
    termination: str = ""
    """How the method's episode ended."""


def first_divergence(baseline: Episode, other: Episode) -> Divergence:
    """The first executed action at which ``other`` parts from ``baseline``.

    Only actions the env accepted count (rejected ones change nothing).
    """
    mine, theirs = _accepted(other), _accepted(baseline)
    shared = 0
    while shared < min(len(mine), len(theirs)) and mine[shared].action == theirs[shared].action:
        shared += 1
    ending = other.end.termination if other.end is not None else "unfinished"
    if shared == len(mine):
        return Divergence(kind="same_actions", step=shared, termination=ending)
    act = mine[shared]
    base = theirs[shared] if shared < len(theirs) else None
    same_node = base is not None and base.node_task == act.node_task
    kind: DivergenceKind = "rule_action" if act.source == "rule" and same_node else "other_action"
    return Divergence(
        kind=kind,
        step=shared,
        node_task=act.node_task or "",
        action=act.action,
        source=act.source,
        baseline_action=base.action if base is not None else "",
        termination=ending,
    )


def lost_tasks(
    baseline: Iterable[Episode], other: Iterable[Episode]
) -> list[tuple[str, Divergence]]:
    """``(task_id, divergence)`` for each paired task the baseline solved and ``other`` did not.

    Unfinished episodes are left out; pairs are ``(task_id, sample_index)``, in task order.
    """
    solved = _by_key(e for e in baseline if e.finished)
    found: list[tuple[str, Divergence]] = []
    for key, episode in sorted(_by_key(e for e in other if e.finished).items()):
        twin = solved.get(key)
        if twin is not None and twin.success and not episode.success:
            found.append((key[0], first_divergence(twin, episode)))
    return found


def _accepted(episode: Episode) -> list[Action]:
    return [a for a in episode.of_kind(Action) if a.valid]


def _by_key(episodes: Iterable[Episode]) -> Mapping[tuple[str, int], Episode]:
    return {(e.start.task_id, e.start.sample_index): e for e in episodes}
