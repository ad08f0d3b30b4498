"""Goal semantics: variables, substring candidates, placeholders, first-occurrence ids."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from harecap.envs.robotouille import Domain, State, compile_goal, find_assignment, is_goal
from harecap.envs.robotouille.effects import Entity
from harecap.envs.robotouille.goal import is_satisfied
from harecap.envs.robotouille.problem import GoalLiteral
from harecap.envs.robotouille.state import make_state
from harecap.errors import ConfigError

Kitchen = Callable[..., State]


def _lit(predicate: str, args: list[str], ids: list[int]) -> GoalLiteral:
    return GoalLiteral(predicate, tuple(args), tuple(ids))


OBJECTS = [Entity("table1", "station"), Entity("table2", "station"), Entity("bread1", "item"),
           Entity("bread2", "item"), Entity("lettuce1", "item")]  # fmt: skip


def test_ids_are_variables_over_substring_candidates(domain: Domain) -> None:
    goal = compile_goal([_lit("item_on", ["bread", "table"], [1, 2])], OBJECTS, domain, "g")
    assert goal.domains == (("bread1", "bread2"), ("table1", "table2"))
    assert goal.n_conjunctions == 4
    assert is_satisfied(goal, frozenset({("item_on", "bread2", "table1")}))
    assert not is_satisfied(goal, frozenset({("item_on", "lettuce1", "table1")}))


def test_variables_of_one_name_take_distinct_objects(domain: Domain) -> None:
    literals = [_lit("atop", ["bread", "bread"], [1, 2])]
    goal = compile_goal(literals, OBJECTS, domain, "g")
    assert goal.n_conjunctions == 2  # ordered pairs of distinct breads
    assert is_satisfied(goal, frozenset({("atop", "bread1", "bread2")}))
    # Three breads wanted, two exist: upstream has no conjunction at all.
    wanted = [_lit("item_at", ["bread", "table"], [i, 9]) for i in (1, 2, 3)]
    three = compile_goal(wanted, OBJECTS, domain, "g")
    assert not three.feasible
    assert three.n_conjunctions == 0
    assert not is_satisfied(three, frozenset({("item_at", "bread1", "table1")}))


def test_missing_names_become_the_placeholders_the_first_creation_makes(domain: Domain) -> None:
    goal = compile_goal([_lit("isboiling", ["water"], [1])], OBJECTS, domain, "g")
    assert goal.domains == (("water1",),)
    assert is_satisfied(goal, frozenset({("isboiling", "water1")}))
    assert not is_satisfied(goal, frozenset({("isboiling", "water2")}))


def test_an_id_refers_to_the_object_of_its_first_argument_name(
    domain: Domain, kitchen: Kitchen
) -> None:
    # synchronous/1_lettuce_sandwich asks for atop(bread, cheese) with the lettuce's id 3:
    # with no cheese anywhere it means "a bread directly on the lettuce".
    goal_json: list[dict[str, Any]] = [
        {"predicate": "item_on", "args": ["bread", "table"], "ids": [1, 2]},
        {"predicate": "iscut", "args": ["lettuce"], "ids": [3]},
        {"predicate": "atop", "args": ["lettuce", "bread"], "ids": [3, 1]},
        {"predicate": "atop", "args": ["bread", "cheese"], "ids": [4, 3]},
    ]
    state = kitchen(
        [("table", 0, 1), ("table", 1, 1), ("table", 2, 1)],
        [("bread", 0, 1, []), ("bread", 1, 1, []), ("lettuce", 2, 1, ["iscuttable"])],
        goal=goal_json,
    )
    goal = state.goal
    assert goal.labels == ("bread#1", "bread#4", "table#2", "lettuce#3")
    assert [lit.variables for lit in goal.literals] == [(0, 2), (3,), (3, 0), (1, 3)]
    done = set(state.atoms) | {("iscut", "lettuce1"), ("atop", "lettuce1", "bread1"),
                               ("atop", "bread2", "lettuce1")}  # fmt: skip
    assert find_assignment(goal, frozenset(done)) == {0: "bread1", 2: "table1", 3: "lettuce1",
                                                     1: "bread2"}  # fmt: skip
    assert is_goal(make_state(domain, goal, state.objects, frozenset(done)))
    assert not is_goal(state)


def test_unknown_goal_predicate_is_a_config_error(domain: Domain) -> None:
    with pytest.raises(ConfigError, match=r"goal\[0\]: unknown predicate 'is_tasty'"):
        compile_goal([_lit("is_tasty", ["bread"], [1])], OBJECTS, domain, "g")
    with pytest.raises(ConfigError, match="takes 2 arguments, got 1"):
        compile_goal([_lit("item_on", ["bread"], [1])], OBJECTS, domain, "g")
