"""The sim reads its own words back: every leaf wording names the action it was made from."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.core import Observation
from harecap.envs.robotouille import apply, groundings, load_instance
from harecap.envs.robotouille.effects import split_name
from harecap.rules.canonical import canonical_leaf_text, ids
from harecap.sim.alfworld import GoalSpec, read_goal, room_of, verb_of
from harecap.sim.phrasing import IDFREE_TEMPLATES, LEAF_TEMPLATES, clauses, fill
from harecap.sim.reading import SeenObservation
from harecap.sim.robotouille import RobotouilleKnowledge, Step
from harecap.sim.robotouille_policy import matches_step

ROBOTOUILLE = "\\b([a-z][a-z_]*?)(\\d+)\\b"


@pytest.mark.parametrize(
    "task", ["synchronous/6_lettuce_tomato_cheeseburger", "asynchronous/5_potato_soup"]
)
def test_leaf_wordings_round_trip(robotouille_data: Path, task: str) -> None:
    knowledge = RobotouilleKnowledge(robotouille_data)
    state = load_instance(task, 42, robotouille_data).state
    plan = knowledge.plan(state)
    assert plan
    checked = 0
    for action in plan:
        valid = [knowledge._step(g) for g in groundings(state)]
        base = {o.name: split_name(o.name)[0] for o in state.objects}
        for step in valid:
            if step.name == "wait":
                continue
            for template in LEAF_TEMPLATES[step.name]:
                text = fill(template, step.args, base)
                parts = clauses(text, state.table.type_of)
                named = [
                    s.text
                    for s in valid
                    if len(parts) == 1
                    and matches_step(parts[0], s, None, state.table.type_of, base)
                ]
                assert named == [step.text], (text, step.text)
                checked += 1
            exact = clauses(step.text, state.table.type_of)
            assert len(exact) == 1
            assert matches_step(exact[0], step, None, state.table.type_of, base)
        state = apply(state, action)
    assert checked > 200


def test_wordings_make_rule_keys(robotouille_data: Path) -> None:
    """Id wordings keep the ids (rules can learn them); id-free wordings have none."""
    from harecap.core import IdSyntax

    syntax = IdSyntax(pattern=ROBOTOUILLE)
    step = Step(
        text="Pick up onion1 from board1 using robot1",
        name="pick-up-item",
        args={"p1": "robot1", "i1": "onion1", "s1": "board1"},
        types={"p1": "player", "i1": "item", "s1": "station"},
    )
    base = {"onion1": "onion", "board1": "board", "robot1": "robot"}
    for template in LEAF_TEMPLATES["pick-up-item"]:
        text = fill(template, step.args, base)
        assert set(ids(text, syntax)) <= set(ids(step.text, syntax))
        assert "onion#" in canonical_leaf_text(text, syntax)
    for template in IDFREE_TEMPLATES["pick-up-item"]:
        assert ids(fill(template, step.args, base), syntax) == ()


def test_alfworld_goals_and_rooms() -> None:
    assert read_goal("put a clean mug in coffeemachine.") == GoalSpec(
        "clean", "mug", "coffeemachine"
    )
    assert read_goal("cool some potato and put it in microwave") == GoalSpec(
        "cool", "potato", "microwave"
    )
    assert read_goal("put some watch on safe.") == GoalSpec("put", "watch", "safe")
    assert read_goal("examine the alarmclock with the desklamp.") == GoalSpec(
        "look", "alarmclock", "desklamp"
    )
    assert read_goal("dance a jig") is None
    assert verb_of("check countertop 1") == "go"
    assert verb_of("take apple 1") == "take"
    assert verb_of("heat the apple 1 in microwave 1") == "heat"
    first = Observation(
        text="You are in the middle of a room. Looking quickly around you, you see a drawer 1, "
        "a desk 1, and a fridge 1.\nYour task is to: put a pen in drawer.",
        valid_actions=("go to desk 1", "go to drawer 1", "go to fridge 1"),
    )
    seen = [
        SeenObservation(first.text, first.valid_actions, 1),
        SeenObservation("The fridge 1 is closed.", ("open fridge 1", "go to desk 1"), 3),
        SeenObservation(
            "You open the fridge 1. The fridge 1 is open. In it, you see a apple 2.",
            ("take apple 2 from fridge 1", "close fridge 1"),
            5,
        ),
        SeenObservation(
            "You pick up the apple 2 from the fridge 1.",
            ("put apple 2 in/on fridge 1", "close fridge 1"),
            7,
        ),
    ]
    room = room_of(seen, seen[-1].valid_actions)
    assert room.receptacles == ["drawer 1", "desk 1", "fridge 1"]
    assert room.at == "fridge 1"
    assert room.holding == "apple 2"
    assert room.opened == {"fridge 1"}
    assert room.contents["fridge 1"] == []
