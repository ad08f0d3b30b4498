"""The messages ReCAP sends, checked against the spec's section 2 (layout and markers)."""

from __future__ import annotations

import json
from typing import Any

import jinja2
import pytest

from harecap.agents import EpisodeParts, RecapAgent, RecapConfig
from harecap.agents.prompts import PACK_NAMES, Prompt, PromptPack
from harecap.core import Message, Observation, Task
from harecap.llm import ScriptedModel
from harecap.rules.exact import ExactGrounder, NoGrounder
from harecap.trajectory import Recorder

PICK = "Pick up bread1 from table1 using robot1"
PLACE = "Place bread1 on board1 using robot1"
ACTIONS = (PICK, PLACE, "Do nothing")
DEMO = [Message("user", "Goal: demo goal"), Message("assistant", '{"think": "d", "subtasks": []}')]


def plan(*subtasks: str, think: str = "t") -> str:
    return json.dumps({"think": think, "subtasks": list(subtasks)})


def test_robotouille_layout(tiny: Any, drive: Any) -> None:
    model = ScriptedModel(
        [
            plan("get bread", "place it", "serve"),
            plan(PICK),
            plan("place it", "serve"),
            plan(),  # "place it" declares itself done
            plan(),  # the root too
        ]
    )
    agent = RecapAgent(
        RecapConfig(prompt_pack="robotouille_sync"),
        EpisodeParts(model=model, grounder=ExactGrounder(), recorder=Recorder(), demo=DEMO),
    )
    env = tiny(ACTIONS, (PICK, PLACE))
    drive(agent, env)
    first = model.calls[0]
    assert [m.role for m in first] == ["user", "user"]  # no system message at all
    demo = first[0].content
    assert demo.startswith("Here is a demonstration of how to make an onion cheese sandwich:\n")
    assert "\nuser: Goal: demo goal\nassistant: {" in demo
    assert demo.endswith("\n\nEND OF DEMONSTRATION.")
    init = first[1].content
    start = env.reset(Task(id="x", env="robotouille", suite="s", goal="g")).observation
    assert init.startswith("You are an agent acting in a game environment.")
    assert "\nHere are the rules of the environment:\n" in init
    assert '"think": ""' in init
    assert '"subtasks": []' in init
    assert "Recipe guide." in init
    assert "Here is the current environment observation:\n" + start.text in init
    assert "Goal: make a snack\n\nYour current task: make a snack\n" in init
    assert init.endswith("Note that you must NOT answer with only one subtask.")
    roles = [m.role for m in model.calls[-1]]
    assert roles == ["user", "user"] + ["assistant", "user"] * 4
    down = model.calls[1][-1].content
    assert (
        down
        == "OK.\n\nYour current task: get bread\n\nGive the list of subtasks for the current task."
    )
    leaf_up = model.calls[2][-1].content
    assert leaf_up.startswith("You have successfully completed the task: get bread\n")
    assert "Here is the current environment observation:\nYou did: " + PICK in leaf_up
    assert "Your current task: make a snack\nYour previous think: t\n" in leaf_up
    assert "Your remaining subtasks:\nplace it\nserve\n\n" in leaf_up
    nonleaf = model.calls[4][-1].content
    assert nonleaf.startswith("You have successfully completed the task: place it\n\nNow you")
    assert "Valid Actions:" not in nonleaf  # non-leaf returns carry no observation


def test_alfworld_layout(tiny: Any, drive: Any) -> None:
    env = tiny(("go to desk 1", "take mug 1 from desk 1", "look"), style="alfworld")
    model = ScriptedModel([plan("go to the desk", "take the mug"), plan("go to desk 1"), plan()])
    agent = RecapAgent(
        RecapConfig(prompt_pack="alfworld"),
        EpisodeParts(model=model, grounder=NoGrounder(), recorder=Recorder(), demo=DEMO),
    )
    drive(agent, env, Task(id="a", env="alfworld", suite="s", goal="put a mug in desk"))
    first = model.calls[0]
    assert first[0].content.startswith("You will interact with a household to solve a task.")
    assert first[0].content.endswith("\n\nEND OF EXAMPLE.")
    init = first[1].content
    assert init.startswith("Here are the rules of the environment:\nYou can carry only one")
    assert "Your task is to: put a mug in desk.\n\nValid Actions:\ngo to desk 1\n" in init
    assert init.endswith("look\n\nYour current task: put a mug in desk")
    leaf_up = model.calls[2][-1].content
    assert "You did: go to desk 1 (step 1)\n\nValid Actions:\ngo to desk 1\n" in leaf_up
    assert "Now you return to the previous stage." in leaf_up
    assert "Your remaining subtasks:\ntake the mug\n" in leaf_up


def test_no_demo_means_init_is_pinned_first(tiny: Any, drive: Any) -> None:
    model = ScriptedModel([plan()])
    agent = RecapAgent(
        RecapConfig(prompt_pack="robotouille_async"),
        EpisodeParts(model=model, grounder=ExactGrounder(), recorder=Recorder(), demo=None),
    )
    drive(agent, tiny(ACTIONS))
    assert len(model.calls[0]) == 1
    assert "Actions that take time." in model.calls[0][0].content  # the async rules


OBS = Observation(text="room", valid_actions=("look",))
KINDS: list[Prompt] = [
    Prompt(kind="init", task="T", observation=OBS),
    Prompt(kind="down", task="T"),
    Prompt(kind="leaf_up", task="T", observation=OBS, done="D", think="K", subtasks=("a", "b")),
    Prompt(kind="leaf_judge_done", task="T", observation=OBS, done="D", think="K"),
    Prompt(kind="nonleaf_up", task="T", done="D", think="K", subtasks=("a",)),
    Prompt(kind="nonleaf_judge_done", task="T", done="D", think="K"),
    Prompt(kind="fail", task="T", observation=OBS, think="K", subtasks=("a",), failed="F"),
]


@pytest.mark.parametrize("pack", PACK_NAMES)
@pytest.mark.parametrize("prompt", KINDS, ids=[p.kind for p in KINDS])
def test_every_prompt_has_its_markers(pack: Any, prompt: Prompt) -> None:
    text = PromptPack(pack).render(prompt)
    assert "Your current task: T" in text
    header = (
        "Valid Actions:" if pack == "alfworld" else "Here is the current environment observation:"
    )
    assert (header in text) == (prompt.observation is not None)
    if prompt.done:
        assert text.startswith("You have successfully completed the task: D\n")
        assert "Your previous think: K\n" in text
    if prompt.kind.endswith("_up"):
        assert "Your remaining subtasks:\n" + "\n".join(prompt.subtasks) + "\n" in text
    if prompt.kind.endswith("judge_done"):
        assert "There are no remaining subtasks for the current task." in text
    if prompt.kind == "fail":
        assert text.startswith("The subtask you produced is not a valid action: F\n")
        assert "Your current subtasks:\na\n" in text
        causes = [line for line in text.splitlines() if line[:2] in ("1.", "2.", "3.", "4.")]
        assert len(causes) == (1 if pack == "alfworld" else 4)


def test_max_depth_down_prompt() -> None:
    text = PromptPack("robotouille_sync").render(Prompt(kind="down", task="T", max_depth=True))
    assert "You have reached the maximum depth of task decomposition." in text


def test_missing_template_values_are_errors() -> None:
    pack = PromptPack("alfworld")
    with pytest.raises(jinja2.UndefinedError):
        pack.template("schema_error")


def test_reminder_only_where_the_original_has_one() -> None:
    assert PromptPack("robotouille_sync").rule_reminder().endswith("END OF RULES.")
    assert PromptPack("robotouille_sync").has("rule_reminder")
    assert not PromptPack("alfworld").has("rule_reminder")
