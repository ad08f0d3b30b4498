"""Valid actions, transitions, rendering and reading observations back."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from harecap.envs.robotouille import (
    Domain,
    InvalidActionError,
    State,
    apply,
    groundings,
    load_instance,
    parse_observation,
    render,
    valid_actions,
)
from harecap.envs.robotouille.text import ObservationParseError

Kitchen = Callable[..., State]


def test_moves_come_first_in_destination_order_and_wait_last(kitchen: Kitchen) -> None:
    state = kitchen([("table", 0, 1), ("stove", 1, 1), ("board", 2, 1)],
                    [("bread", 0, 1, [])], robot=(1, 0))  # fmt: skip
    assert valid_actions(state) == [
        "Move robot1 from stove1 to table1",
        "Move robot1 from stove1 to board1",
        "Do nothing",
    ]
    state = apply(state, "Move robot1 from stove1 to table1")
    assert valid_actions(state) == [
        "Move robot1 from table1 to stove1",
        "Move robot1 from table1 to board1",
        "Pick up bread1 from table1 using robot1",
        "Do nothing",
    ]


def test_apply_is_pure_and_rejects_invalid_actions(kitchen: Kitchen) -> None:
    state = kitchen([("table", 0, 1), ("table", 1, 1)], [("bread", 0, 1, [])])
    before = render(state)
    after = apply(state, "Pick up bread1 from table1 using robot1")
    assert render(state) == before
    assert ("has_item", "robot1", "bread1") in after.atoms
    with pytest.raises(InvalidActionError, match="not a valid action"):
        apply(state, "pick up bread1 from table1 using robot1")
    with pytest.raises(InvalidActionError):
        apply(after, "Pick up bread1 from table1 using robot1")


def test_groundings_carry_arguments(kitchen: Kitchen) -> None:
    state = kitchen([("table", 0, 1), ("table", 1, 1)], [("bread", 0, 1, [])])
    pick = next(g for g in groundings(state) if g.action.name == "pick-up-item")
    assert pick.binding == {"p1": "robot1", "i1": "bread1", "s1": "table1"}


def test_parse_observation_inverts_render_on_the_goldens(
    robotouille_data: Path, robotouille_golden: Path, domain: Domain
) -> None:
    paths = sorted((robotouille_golden / "episodes").glob("*.json"))
    for path in paths:
        episode = json.loads(path.read_text(encoding="utf-8"))
        state = load_instance(episode["task"], episode["seed"], robotouille_data).state
        for step in episode["transcript"]:
            if step.get("action"):
                state = apply(state, step["action"])
            parsed = parse_observation(step["observation"], domain)
            assert parsed.atoms == state.atoms
            assert parsed.objects == state.objects
            assert list(parsed.valid_actions) == step["valid_actions"]
            assert parsed.goal_description is not None
            rebuilt = parsed.to_state(domain, state.goal)
            assert rebuilt.effects == ()
            assert render(rebuilt) == step["observation"]


def test_parse_observation_without_goal_line(kitchen: Kitchen, domain: Domain) -> None:
    state = kitchen([("table", 0, 1), ("sink", 1, 1)], [("bread", 0, 1, [])],
                    containers=[("pot", 1, 1)])  # fmt: skip
    text = render(state, goal_line=False)
    parsed = parse_observation(text, domain)
    assert parsed.goal_description is None
    assert parsed.atoms == state.atoms
    assert parsed.valid_actions[-1] == "Do nothing"


def test_parse_observation_rejects_foreign_text(domain: Domain) -> None:
    with pytest.raises(ObservationParseError, match="Valid Actions"):
        parse_observation("You are in the middle of a room.", domain)
    with pytest.raises(ObservationParseError, match="no predicate of the domain reads"):
        parse_observation("Station table1:\ntable1 is shiny\n\nValid Actions:\nDo nothing", domain)
