"""The simulated LLM's planner: every state it is given gets a plan, at once."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.envs.robotouille import apply, is_goal, load_instance
from harecap.sim.planning import plan_state

GAVE_UP = [
    ("synchronous/7_two_lettuce_chicken_sandwich", 168),
    ("synchronous/8_two_lettuce_tomato_burger", 168),
    ("synchronous/8_two_lettuce_tomato_burger", 420),
    ("synchronous/8_two_lettuce_tomato_burger", 28),
    ("synchronous/8_two_lettuce_tomato_burger", 29),
]
"""Starting states on which the expert's searches ran for minutes and then gave up."""


@pytest.mark.parametrize(("name", "seed"), GAVE_UP)
def test_states_the_search_gave_up_on_get_a_plan(
    name: str, seed: int, robotouille_data: Path
) -> None:
    state = load_instance(name, seed, robotouille_data).state
    plan = plan_state(state)
    assert plan is not None
    for action in plan:
        state = apply(state, action)
    assert is_goal(state)


def test_a_state_the_search_solves_gets_a_shortest_plan(robotouille_data: Path) -> None:
    state = load_instance("synchronous/0_cheese_sandwich", 42, robotouille_data).state
    assert len(plan_state(state) or ()) == 7  # the upstream optimal_steps of this instance
