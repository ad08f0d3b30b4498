"""What a finished run's trajectories say beyond ``results.jsonl``, for its console summary.

Whether the model was harecap's simulated LLM (also when served over HTTP), why the rule
grounder declined the leaves it was asked about and why plan reflexes declined the non-leaf
nodes (counts per abstention reason).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from harecap.errors import HarecapError
from harecap.runs.layout import RunDir
from harecap.runs.results import EpisodeResult
from harecap.trajectory import GroundAbstain, PlanAbstain, read_episode

RULES = "rules"
"""The rule grounder's name in ``ground_abstain`` events (alone or last in a chain)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class RunFacts:
    """Facts read from a run's episode files."""

    simulated: bool = False
    """Some episode records ``simulated_model: true``."""
    abstentions: Mapping[str, int] = field(default_factory=dict)
    """The rule grounder's abstentions per reason (``no_rule``, ``below_support``...)."""
    plan_abstentions: Mapping[str, int] = field(default_factory=dict)
    """The planner's abstentions per reason (``no_plan``, ``unseen_id``...)."""


def run_facts(run_dir: RunDir, results: Sequence[EpisodeResult]) -> RunFacts:
    """Read the episode files of ``results`` (unreadable ones are left out)."""
    simulated = False
    reasons: Counter[str] = Counter()
    plans: Counter[str] = Counter()
    for result in results:
        if not result.episode_file:
            continue
        try:
            episode = read_episode(run_dir.root / result.episode_file)
        except (HarecapError, OSError, ValueError):
            continue
        simulated = simulated or episode.start.simulated_model
        reasons.update(
            e.reason for e in episode.events if isinstance(e, GroundAbstain) and e.grounder == RULES
        )
        plans.update(e.reason for e in episode.events if isinstance(e, PlanAbstain))
    return RunFacts(
        simulated=simulated,
        abstentions=dict(reasons.most_common()),
        plan_abstentions=dict(plans.most_common()),
    )


def abstention_line(fires: int, shortcuts: int, abstentions: Mapping[str, int]) -> str:
    """One line: rule fires, and why the rules did not fire on the other leaves.

    >>> print(abstention_line(0, 25, {"no_rule": 40, "below_support": 3}))
    rules fired 0 times; they declined 43 leaves: no_rule 40, below_support 3; the exact
    shortcut answered 25 leaves first
    """
    declined = sum(abstentions.values())
    line = f"rules fired {fires} times"
    if declined:
        reasons = ", ".join(f"{reason} {n}" for reason, n in abstentions.items())
        line += f"; they declined {declined} leaves: {reasons}"
    if shortcuts:
        line += f"; the exact shortcut answered {shortcuts} leaves first"
    return line


def plan_line(reused: int, abstentions: Mapping[str, int]) -> str:
    """One line: decompositions the plan reflexes reused, and why they declined the others.

    >>> print(plan_line(7, {"no_plan": 30, "unseen_id": 4}))
    plan reflexes reused 7 decompositions; declined 34: no_plan 30, unseen_id 4
    """
    declined = sum(abstentions.values())
    line = f"plan reflexes reused {reused} decomposition{'' if reused == 1 else 's'}"
    if declined:
        line += f"; declined {declined}: " + ", ".join(f"{r} {n}" for r, n in abstentions.items())
    return line
