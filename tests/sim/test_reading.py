"""Reading conversations: the agents' real prompts, rendered by their prompt packs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harecap.agents.prompts import Prompt, PromptPack
from harecap.core import Message, Observation, Task
from harecap.demos import load_demo
from harecap.envs.robotouille import RobotouilleEnv, load_suite
from harecap.sim.reading import read, reply_subtasks, strip_reminder


def plan(*subtasks: str, think: str = "t") -> Message:
    return Message("assistant", json.dumps({"think": think, "subtasks": list(subtasks)}))


@pytest.fixture
def start(robotouille_data: Path) -> tuple[Task, Observation]:
    task = load_suite("robotouille/synchronous", robotouille_data)[0]
    env = RobotouilleEnv(robotouille_data, goal_line=True)
    return task, env.reset(task).observation


def test_recap_robotouille_conversation(start: tuple[Task, Observation]) -> None:
    task, first = start
    pack = PromptPack("robotouille_sync")
    demo = Message("user", pack.demo(load_demo("robotouille_sync")))
    init = Message("user", pack.render(Prompt(kind="init", task=task.goal, observation=first)))
    pick = "Pick up cheese1 from table1 using robot1"
    down = pack.render(Prompt(kind="down", task="grab the cheese1 on table1"))
    messages = [demo, init, plan("get the cheese", "stack it"), Message("user", down)]
    reading = read(messages)
    assert (reading.protocol, reading.env, reading.kind) == ("recap", "robotouille", "down")
    assert reading.task == "grab the cheese1 on table1"
    assert reading.goal == task.goal
    assert reading.observation is not None
    assert reading.observation.message == 1
    assert reading.observation.valid_actions == first.valid_actions
    assert reading.initial == reading.observation
    assert reading.executed == ()
    # The leaf was executed: the return prompt shows the new observation.
    after = Observation(text=first.text.replace("table1 has cheese1", "x"), valid_actions=(pick,))
    up = pack.render(
        Prompt(
            kind="leaf_up",
            task="get the cheese",
            observation=after,
            done="grab the cheese1 on table1",
            think="first the cheese",
            subtasks=("walk to table2", "stack it"),
        )
    )
    messages += [plan(pick), Message("user", up)]
    reading = read(messages)
    assert reading.kind == "leaf_up"
    assert reading.done == "grab the cheese1 on table1"
    assert reading.think == "first the cheese"
    assert reading.subtasks == ("walk to table2", "stack it")
    assert [e.action for e in reading.executed] == [pick]
    # Robotouille shows the valid actions inside the observation text; that is what is read.
    assert reading.observation is not None
    assert reading.observation.message == 5
    assert "\nx directly on top of it" in reading.observation.text
    assert reading.observation.valid_actions == first.valid_actions
    assert reading.since_observation == 0


def test_the_demo_is_not_read_as_the_episode(start: tuple[Task, Observation]) -> None:
    task, first = start
    pack = PromptPack("robotouille_sync")
    demo = Message("user", pack.demo(load_demo("robotouille_sync")))
    init = Message("user", pack.render(Prompt(kind="init", task=task.goal, observation=first)))
    reading = read([demo, init])
    assert reading.kind == "init"
    assert reading.observation is not None
    assert reading.observation.message == 1


def test_rule_reminder_and_retry(start: tuple[Task, Observation]) -> None:
    task, first = start
    pack = PromptPack("robotouille_sync")
    init = Message("user", pack.render(Prompt(kind="init", task=task.goal, observation=first)))
    down = pack.render(Prompt(kind="down", task="cut the onion1"))
    reminded = f"{pack.rule_reminder()}\n\n{down}"
    assert strip_reminder(reminded) == down
    messages = [
        init,
        plan("a", "b"),
        Message("user", reminded),
        Message("assistant", "not json"),
        Message("user", pack.json_error()),
        Message("user", reminded),
    ]
    reading = read(messages)
    assert (reading.kind, reading.retry, reading.task) == ("down", True, "cut the onion1")


def test_fail_prompt_names_the_failed_subtask(start: tuple[Task, Observation]) -> None:
    task, first = start
    pack = PromptPack("robotouille_sync")
    init = Message("user", pack.render(Prompt(kind="init", task=task.goal, observation=first)))
    fail = pack.render(
        Prompt(
            kind="fail",
            task="get the cheese",
            observation=first,
            think="th",
            subtasks=("grab cheese", "stack it"),
            failed="pick up cheese1",
        )
    )
    reading = read([init, plan("x", "y"), Message("user", fail)])
    assert reading.kind == "fail"
    assert reading.failed == "pick up cheese1"
    assert reading.subtasks == ("grab cheese", "stack it")
    assert reading.task == "get the cheese"


def test_recap_alfworld_conversation() -> None:
    pack = PromptPack("alfworld")
    text = (
        "You are in the middle of a room. Looking quickly around you, you see a cabinet 1, "
        "a fridge 1, and a countertop 1.\nYour task is to: put some apple in fridge."
    )
    actions = ("go to cabinet 1", "go to countertop 1", "go to fridge 1", "inventory", "look")
    first = Observation(text=text, valid_actions=actions)
    init = pack.render(Prompt(kind="init", task="put some apple in fridge", observation=first))
    after = Observation(
        text="On the countertop 1, you see a apple 1.",
        valid_actions=("take apple 1 from countertop 1", "go to fridge 1"),
    )
    up = pack.render(
        Prompt(
            kind="leaf_judge_done",
            task="find an apple",
            observation=after,
            done="go to countertop 1",
            think="look on the countertop",
        )
    )
    messages = [
        Message("user", pack.demo(load_demo("alfworld", "pick_and_place_simple"))),
        Message("user", init),
        plan("find an apple", "put it in the fridge"),
        Message("user", pack.render(Prompt(kind="down", task="find an apple"))),
        plan("go to countertop 1", "go to cabinet 1"),
        Message("user", pack.render(Prompt(kind="down", task="go to countertop 1"))),
        plan("go to countertop 1"),
        Message("user", up),
    ]
    reading = read(messages)
    assert (reading.protocol, reading.env, reading.kind) == ("recap", "alfworld", "leaf_judge_done")
    assert reading.goal == "put some apple in fridge"
    assert reading.initial is not None
    assert reading.initial.text == text
    assert reading.observation is not None
    assert reading.observation.text == "On the countertop 1, you see a apple 1."
    assert [e.action for e in reading.executed] == ["go to countertop 1"]


def test_flat_protocols() -> None:
    pack = PromptPack("alfworld")
    obs = Observation(
        text="On the desk 1, you see a pen 1.", valid_actions=("take pen 1 from desk 1",)
    )
    system = Message("system", pack.template("flat_system", goal="put a pen in drawer.", demo=[]))
    step = pack.template(
        "react_step", observation=pack.observation(obs), goal="put a pen in drawer."
    )
    reading = read([system, Message("user", step)])
    assert (reading.protocol, reading.kind, reading.env) == ("react", "step", "alfworld")
    assert reading.goal == "put a pen in drawer."
    assert reading.observation is not None
    assert reading.observation.valid_actions == ("take pen 1 from desk 1",)
    cot = pack.template(
        "cot_step", actions=["go to desk 1"], observation=pack.observation(obs), goal="g"
    )
    reading = read([system, Message("user", cot)])
    assert reading.protocol == "cot"
    assert reading.actions_so_far == ("go to desk 1",)
    feedback = pack.template("step_error", action="take pen")
    reading = read(
        [system, Message("user", cot), Message("assistant", "x"), Message("user", feedback)]
    )
    assert reading.retry


def test_unknown_conversations() -> None:
    assert read([Message("user", "hello")]).protocol == "unknown"
    assert read([]).protocol == "unknown"
    assert reply_subtasks('{"think": "t", "subtasks": ["a"]}') == ("a",)
    assert reply_subtasks("nope") is None
