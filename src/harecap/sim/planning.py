"""The simulated LLM's Robotouille planner: a plan for any state, at once."""

from __future__ import annotations

from harecap.envs.robotouille.expert import shortest_plan
from harecap.envs.robotouille.recipe import recipe_plan
from harecap.envs.robotouille.state import State
from harecap.errors import HarecapError

PLAN_NODES = 30
"""Expansions the expert's optimal A* gets (a fraction of a second; enough for most starting
states of the evaluation instances) before the constructive planner takes over."""


def plan_state(state: State) -> tuple[str, ...] | None:
    """A plan from ``state`` to its goal, in well under a second.

    The expert's optimal A* gets :data:`PLAN_NODES` expansions, so a state it solves at once gets
    a shortest plan; otherwise the constructive planner
    (:func:`~harecap.envs.robotouille.recipe.recipe_plan`) cooks the recipe one object at a
    time: a valid plan, not always a shortest one. ``None`` when neither finds one (an
    unreachable goal).
    """
    try:
        found = shortest_plan(state, max_nodes=PLAN_NODES)
    except HarecapError:  # unreachable
        return None
    return found if found is not None else recipe_plan(state)
