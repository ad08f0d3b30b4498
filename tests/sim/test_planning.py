"""The simulated LLM's planner: every evaluation instance it is given must get a plan."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.envs.robotouille import apply, is_goal, load_instance
from harecap.sim.robotouille import plan_state


@pytest.mark.slow
def test_a_hard_two_dish_instance_gets_a_plan(robotouille_data: Path) -> None:
    # The first searches give up here and reaching the second burger one literal at a time
    # corners the robot; the larger dish-by-dish search finds a plan.
    state = load_instance("synchronous/8_two_lettuce_tomato_burger", 84, robotouille_data).state
    plan = plan_state(state)
    assert plan is not None
    for action in plan:
        state = apply(state, action)
    assert is_goal(state)
