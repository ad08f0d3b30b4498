"""The expert: shortest plans that replay exactly, and the facts its search relies on."""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from collections import deque
from collections.abc import Callable
from pathlib import Path

import pytest

from harecap.envs.robotouille import (
    Domain,
    RobotouilleEnv,
    State,
    apply,
    expert_plan,
    groundings,
    is_goal,
    load_instance,
    load_suite,
    plan_from,
    search_plan,
)
from harecap.envs.robotouille.expert import NoPlanError, goal_parts, moves_commute, staged_plan
from harecap.envs.robotouille.heuristic import make_heuristic
from harecap.envs.robotouille.state import apply_grounding

Kitchen = Callable[..., State]

SAMPLE = [
    ("synchronous/0_cheese_sandwich", 42, 7),
    ("synchronous/1_lettuce_sandwich", 84, None),
    ("synchronous/3_burger", 126, None),
    ("synchronous/4_cheeseburger", 420, None),
    ("asynchronous/0_cheese_chicken_sandwich", 42, None),
    ("asynchronous/5_potato_soup", 42, None),
    ("asynchronous/1_lettuce_chicken_sandwich", 168, None),
]


def _bfs_length(state: State, limit: int = 200_000) -> int:
    """Plain breadth-first search over single actions (no macros, no heuristic)."""
    seen = {state}
    frontier: deque[tuple[State, int]] = deque([(state, 0)])
    while frontier:
        node, depth = frontier.popleft()
        if is_goal(node):
            return depth
        for g in groundings(node):
            child = apply_grounding(node, g)
            if child not in seen:
                seen.add(child)
                frontier.append((child, depth + 1))
        assert len(seen) < limit, "BFS too large for a test"
    raise AssertionError("goal unreachable")


def _check_admissible(state: State, actions: tuple[str, ...]) -> None:
    heuristic = make_heuristic(state)
    for i, action in enumerate(actions):
        bound = heuristic(state)
        assert bound is not None, (i, action)
        assert bound <= len(actions) - i, (i, action, bound)
        state = apply(state, action)
    assert is_goal(state)
    assert heuristic(state) == 0


def test_domain_lets_moves_commute_with_effects(domain: Domain) -> None:
    assert moves_commute(domain)


@pytest.mark.parametrize(("task", "seed", "known"), SAMPLE)
def test_plans_are_optimal_replay_exactly_and_the_bound_holds_along_them(
    robotouille_data: Path, task: str, seed: int, known: int | None
) -> None:
    state = load_instance(task, seed, robotouille_data).state
    result = search_plan(state)
    assert result.optimal
    assert result.weight == 1.0
    assert result.lower_bound == len(result.actions)
    if known is not None:
        assert len(result.actions) == known  # the upstream BFS-optimal plan has 7 steps
    env = RobotouilleEnv(robotouille_data)
    tasks = load_suite(f"robotouille/{task.split('/')[0]}", robotouille_data)
    (suite_task,) = [t for t in tasks if t.id == f"{task}/{seed}"]
    env.reset(suite_task)
    results = [env.step(a) for a in result.actions]
    assert all(r.info["valid_action"] for r in results)
    assert [r.terminated for r in results] == [False] * (len(results) - 1) + [True]
    _check_admissible(state, result.actions)


@pytest.mark.parametrize(("task", "seed"), [("synchronous/0_cheese_sandwich", 42),
                                            ("synchronous/0_cheese_sandwich", 210),
                                            ("synchronous/0_cheese_sandwich", 294),
                                            ("synchronous/3_burger", 42)])  # fmt: skip
def test_macro_search_finds_the_breadth_first_optimum(
    robotouille_data: Path, task: str, seed: int
) -> None:
    state = load_instance(task, seed, robotouille_data).state
    assert len(plan_from(state)) == _bfs_length(state)


def test_timed_plans_match_breadth_first_search(kitchen: Kitchen) -> None:
    # Cook a patty and serve it with a bun: the plan must use the cooking time well.
    state = kitchen(
        [("table", 0, 1), ("stove", 1, 1), ("table", 2, 1), ("table", 3, 1)],
        [("patty", 0, 1, ["iscookable"]), ("bottombun", 2, 1, []), ("topbun", 3, 1, [])],
        goal=[
            {"predicate": "item_on", "args": ["bottombun", "table"], "ids": [1, 2]},
            {"predicate": "iscooked", "args": ["patty"], "ids": [3]},
            {"predicate": "atop", "args": ["patty", "bottombun"], "ids": [3, 1]},
            {"predicate": "atop", "args": ["topbun", "patty"], "ids": [4, 3]},
        ],
    )
    plan = search_plan(state)
    assert plan.optimal
    assert len(plan.actions) == _bfs_length(state)
    _check_admissible(state, plan.actions)


def test_a_small_node_budget_falls_back_to_a_staged_plan(robotouille_data: Path) -> None:
    # Two sandwiches: with 40 expansions A* cannot finish, but each sandwich alone can.
    state = load_instance("synchronous/7_two_lettuce_chicken_sandwich", 126, robotouille_data).state
    assert len(goal_parts(state.goal)) == 2
    staged = staged_plan(state, max_nodes=40)
    assert staged is not None
    best = search_plan(state, max_nodes=40)  # staged or weighted A*, whichever is shorter
    assert best.weight in (0.0, 1.25)  # not the optimal search (weight 1)
    assert best.optimal == (len(best.actions) == best.lower_bound)
    assert 30 < best.lower_bound <= len(best.actions) <= len(staged)
    for actions in (staged, best.actions):
        end = state
        for action in actions:
            end = apply(end, action)
        assert is_goal(end)


def test_no_plan_within_a_tiny_budget_raises_with_the_bound(robotouille_data: Path) -> None:
    state = load_instance(
        "synchronous/9_onion_cheese_burger_and_lettuce_tomato_chicken_sandwich",
        42,
        robotouille_data,
    ).state
    with pytest.raises(NoPlanError, match=r"no plan found within 10 expansions \(proved lower"):
        search_plan(state, max_nodes=10)


def test_expert_plan_takes_a_suite_task(robotouille_data: Path) -> None:
    (task,) = load_suite("robotouille/synchronous_train", robotouille_data)
    plan = expert_plan(task, robotouille_data)
    assert len(plan) <= 22


def test_unreachable_goal_raises(kitchen: Kitchen) -> None:
    state = kitchen(
        [("table", 0, 1), ("board", 1, 1)],
        [("cheese", 0, 1, [])],
        goal=[{"predicate": "iscut", "args": ["cheese"], "ids": [1]}],
    )
    with pytest.raises(NoPlanError, match="unreachable"):
        search_plan(state)


def test_plan_from_a_goal_state_is_empty(kitchen: Kitchen) -> None:
    on_table = [{"predicate": "item_on", "args": ["bread", "table"], "ids": [1, 2]}]
    state = kitchen([("table", 0, 1)], [("bread", 0, 1, [])], goal=on_table)
    assert plan_from(state) == []


SOUP_GOAL = [
    {"predicate": "in", "args": ["water", "bowl"], "ids": [1, 2]},
    {"predicate": "addedto", "args": ["potato", "water"], "ids": [3, 1]},
    {"predicate": "isboiling", "args": ["water"], "ids": [1]},
    {"predicate": "container_at", "args": ["bowl", "table"], "ids": [2, 4]},
]
BURGER_GOAL = [
    {"predicate": "item_on", "args": ["bottombun", "table"], "ids": [1, 2]},
    {"predicate": "iscooked", "args": ["patty"], "ids": [3]},
    {"predicate": "item_at", "args": ["patty", "table"], "ids": [3, 2]},
    {"predicate": "item_at", "args": ["topbun", "table"], "ids": [4, 2]},
    {"predicate": "clear", "args": ["topbun"], "ids": [4]},
]


@pytest.mark.parametrize("which", ["soup", "burger"])
def test_bound_never_exceeds_the_true_distance_from_random_states(
    kitchen: Kitchen, which: str
) -> None:
    if which == "soup":
        start = kitchen(
            [("sink", 0, 1), ("stove", 1, 1), ("table", 2, 1), ("table", 3, 1)],
            [("potato", 3, 1, ["iscuttable"])],
            containers=[("pot", 2, 1), ("bowl", 1, 1)],
            robot=(2, 0),
            goal=SOUP_GOAL,
        )
    else:
        start = kitchen(
            [("table", 0, 1), ("stove", 1, 1), ("table", 2, 1), ("board", 3, 1)],
            [("patty", 0, 1, ["iscookable"]), ("bottombun", 3, 1, []), ("topbun", 1, 1, [])],
            goal=BURGER_GOAL,
        )
    heuristic = make_heuristic(start)
    rng = random.Random(7)
    for _ in range(10):
        state = start
        for _ in range(rng.randrange(0, 16)):
            state = apply_grounding(state, rng.choice(groundings(state)))
        bound = heuristic(state)
        assert bound is not None
        assert bound <= _bfs_length(state)


PLAN_PRINTER = """
import json, sys
from pathlib import Path
from harecap.envs.robotouille import load_instance, search_plan
plans = [list(search_plan(load_instance(t, s, Path(sys.argv[1])).state).actions)
         for t, s in json.loads(sys.argv[2])]
print(json.dumps(plans))
"""


@pytest.mark.slow
def test_plans_do_not_depend_on_the_string_hash_seed(robotouille_data: Path) -> None:
    # Several plans are equally short; which one is returned must not change with
    # PYTHONHASHSEED, or the simulated LLM and every test built on plans differ per process.
    instances = json.dumps([
        ["synchronous/0_cheese_sandwich", 84], ["synchronous/1_lettuce_sandwich", 42],
        ["synchronous/4_cheeseburger", 84], ["asynchronous/0_cheese_chicken_sandwich", 42],
    ])  # fmt: skip
    outputs = {
        subprocess.run(
            [sys.executable, "-c", PLAN_PRINTER, str(robotouille_data), instances],
            env={**os.environ, "PYTHONHASHSEED": str(hash_seed)},
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        for hash_seed in (0, 1, 2)
    }
    assert len(outputs) == 1
    assert all(plan for plan in json.loads(outputs.pop()))
