"""The sim reads its own words back: every leaf wording names the action it was made from."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.core import Observation
from harecap.envs.robotouille import apply, groundings, load_instance
from harecap.envs.robotouille.effects import split_name
from harecap.rules.canonical import canonical_leaf_text, ids
from harecap.sim.alfworld import verb_of
from harecap.sim.alfworld_goal import GoalSpec, read_goal
from harecap.sim.alfworld_room import room_of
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


@pytest.mark.parametrize(
    "task",
    [
        "synchronous/6_lettuce_tomato_cheeseburger",
        "synchronous/9_onion_cheese_burger_and_lettuce_tomato_chicken_sandwich",
        "asynchronous/6_onion_soup",
    ],
)
def test_every_subtask_stands_for_a_part_of_the_plan(robotouille_data: Path, task: str) -> None:
    """Each wording the sim lists covers a leading part of the plan, and descending shrinks it."""
    from harecap.agents.prompts import Prompt, PromptPack
    from harecap.core import Message
    from harecap.envs.robotouille import RobotouilleEnv, load_suite
    from harecap.sim import PROFILES
    from harecap.sim.errors import make_dice
    from harecap.sim.reading import read
    from harecap.sim.robotouille_policy import Kitchen

    suite = "robotouille/" + task.split("/")[0]
    chosen = next(t for t in load_suite(suite, robotouille_data) if t.id == f"{task}/42")
    first = RobotouilleEnv(robotouille_data).reset(chosen).observation
    init = PromptPack("robotouille_sync").render(
        Prompt(kind="init", task=chosen.goal, observation=first)
    )
    reading = read([Message("user", init)])
    knowledge = RobotouilleKnowledge(robotouille_data)
    view = knowledge.view(reading)
    assert view is not None
    assert view.plan
    dice = make_dice(PROFILES["perfect"], 0, reading.init_message, "r")
    kitchen = Kitchen(reading, view, dice)
    items = kitchen._children(view.plan)
    assert len(items) >= 2
    for item in items:
        assert kitchen._scope(item), item
    scope = kitchen._scope(items[0])
    assert len(scope) < len(view.plan)
    for _ in range(6):  # descend into the first subtask until it is one action
        if len(scope) == 1:
            break
        child = kitchen._children(scope, finer_than=len(scope))[0]
        leaf = kitchen._leaf_action(child)  # a subtask one valid action does
        inner = (leaf,) if leaf is not None else kitchen._scope(child)
        assert len(inner) < len(scope), child
        scope = inner
    assert len(scope) == 1
