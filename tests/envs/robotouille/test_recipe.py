"""The constructive planner: a plan that replays to the goal from every instance, at once."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from harecap.envs.robotouille import (
    State,
    apply,
    is_goal,
    load_instance,
    load_suite,
    valid_actions,
)
from harecap.envs.robotouille.env import parse_task_id
from harecap.envs.robotouille.recipe import recipe_plan

TRAIN = ["synchronous_train/0_cheese_onion_sandwich", "asynchronous_train/0_chicken_onion_sandwich"]


def _reaches_goal(state: State, plan: tuple[str, ...] | None) -> bool:
    assert plan is not None, "no plan"
    for action in plan:  # apply() raises on an action that is not valid in the state
        state = apply(state, action)
    return is_goal(state)


def _instances(robotouille_data: Path) -> list[tuple[str, int]]:
    tasks = [
        task
        for split in ("synchronous", "asynchronous")
        for task in load_suite(f"robotouille/{split}", robotouille_data)
    ]
    return [parse_task_id(task) for task in tasks]


@pytest.mark.slow
def test_every_evaluation_instance_gets_a_plan_that_reaches_its_goal(
    robotouille_data: Path,
) -> None:
    instances = _instances(robotouille_data)
    assert len(instances) == 200
    missed = [
        f"{name}@{seed}"
        for name, seed in instances
        if not _reaches_goal(
            state := load_instance(name, seed, robotouille_data).state, recipe_plan(state)
        )
    ]
    assert missed == []


@pytest.mark.slow
@pytest.mark.parametrize("name", TRAIN)
def test_the_training_recipes_get_a_plan_at_any_seed(name: str, robotouille_data: Path) -> None:
    seeds = [0, 1, 2, 28, 29, 99, 1000, 4321]
    for seed in seeds:
        state = load_instance(name, seed, robotouille_data).state
        assert _reaches_goal(state, recipe_plan(state)), f"{name}@{seed}"


def test_a_crowded_kitchen_gets_a_plan(robotouille_data: Path) -> None:
    # One free table, a bun on the only board and one in the robot's hand: the expert's
    # searches give up here; the planner parks the buns and cooks on.
    state = load_instance("synchronous/8_two_lettuce_tomato_burger", 168, robotouille_data).state
    assert ("has_item", "robot1", "topbun1") in state.atoms
    assert _reaches_goal(state, recipe_plan(state))


def test_soups_fries_and_fried_items_get_plans(robotouille_data: Path) -> None:
    for name in ("asynchronous/3_tomato_burger_and_fries", "asynchronous/5_potato_soup",
                 "asynchronous/2_lettuce_tomato_fried_chicken_sandwich"):  # fmt: skip
        for seed in (42, 168):
            state = load_instance(name, seed, robotouille_data).state
            assert _reaches_goal(state, recipe_plan(state)), f"{name}@{seed}"


@pytest.mark.slow
def test_states_in_mid_episode_get_plans(robotouille_data: Path) -> None:
    # After a model's wrong turns: random valid actions from the starting state.
    rng = random.Random(7)
    instances = rng.sample(_instances(robotouille_data), 25)
    for name, seed in instances:
        state = load_instance(name, seed, robotouille_data).state
        for _ in range(rng.randint(3, 30)):
            state = apply(state, rng.choice(valid_actions(state)))
        assert _reaches_goal(state, recipe_plan(state)), f"{name}@{seed}"


def test_a_goal_state_needs_no_plan(robotouille_data: Path) -> None:
    state = load_instance("synchronous/0_cheese_sandwich", 42, robotouille_data).state
    plan = recipe_plan(state)
    assert plan
    for action in plan:
        state = apply(state, action)
    assert recipe_plan(state) == ()
