"""Build the one-shot demos from expert runs: pure functions from an expert trace to messages.

A demo starts from an :class:`ExpertTrace` (a train task, its first observation, and each expert
action with the observation after it). :func:`group_actions` cuts the flat plan into a few
mid-level subtasks with natural-language names; :func:`recap_messages` writes the conversation a
ReCAP run of that two-level plan would have, in the pack's own prompt format: the root plans the
mid-level subtasks, each of them plans leaf subtasks named in plain words, and each leaf is
answered with the exact valid action. Leaf-return observations are shown as omitted, and
mid-level subtasks that repeat an earlier pattern are summarised, as the original demos do, to
keep the demo short. :func:`react_messages` writes the flat ``Reasoning:``/``Action:`` transcript
the baselines use.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass

from harecap.agents.config import PackName
from harecap.agents.prompts import Prompt, PromptKind, PromptPack
from harecap.agents.replies import PlanReply, plan_json
from harecap.core import EnvName, Message, Observation

OMITTED = "...(omitted)..."
"""What a demo shows in place of an observation it leaves out."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ExpertStep:
    """One expert action and the observation the env answered with."""

    action: str
    observation: Observation


@dataclass(frozen=True, slots=True, kw_only=True)
class ExpertTrace:
    """A train task played by the expert, from its first observation to success."""

    env: EnvName
    task_id: str
    goal: str
    """The root task, as the agent states it."""
    task_type: str | None
    initial: Observation
    steps: tuple[ExpertStep, ...]


@dataclass(frozen=True, slots=True)
class Group:
    """A mid-level subtask: a name and the indices of its expert actions."""

    name: str
    steps: tuple[int, ...]


_USING = re.compile(r" using robot\d+$")


def leaf_name(action: str, env: EnvName) -> str:
    """The plain-words subtask a demo uses for an action; the demo answers it with the action.

    >>> leaf_name("Pick up cheese1 from table1 using robot1", "robotouille")
    'pick up cheese1 from table1'
    >>> leaf_name("take mug 1 from desk 2", "alfworld")
    'take mug 1'
    >>> leaf_name("use desklamp 1", "alfworld")
    'turn on desklamp 1'
    """
    if env == "robotouille":
        text = _USING.sub("", action)
        return text[0].lower() + text[1:] if text else text
    words = action.split()
    verb = words[0] if words else ""
    if verb in ("take", "clean", "heat", "cool") and len(words) >= 3:
        return " ".join(words[:3])
    if verb == "put" and " in/on " in action:
        return action.replace(" in/on ", " in ")
    if verb == "use":
        return "turn on " + " ".join(words[1:])
    return action


def group_actions(actions: Sequence[str], env: EnvName) -> list[Group]:
    """Cut a flat plan into mid-level subtasks.

    Robotouille: a subtask ends with each Place or Stack (an item reaches where it goes), with
    the moves and waits that lead to it, unless the item is then cut, cooked or fried there (the
    processing and what follows belong to the same subtask). ALFWorld: a subtask starts at each
    ``go to``.

    >>> [g.steps for g in group_actions(["go to a 1", "take x 1 from a 1", "go to b 1",
    ...                                   "put x 1 in/on b 1"], "alfworld")]
    [(0, 1), (2, 3)]
    """
    groups: list[list[int]] = [[]]
    for i, action in enumerate(actions):
        if env == "alfworld" and action.startswith("go to ") and groups[-1]:
            groups.append([])
        groups[-1].append(i)
        if env == "robotouille" and _ends_group(action, actions[i + 1 : i + 2]):
            groups.append([])
    if not groups[-1]:
        groups.pop()
    elif len(groups) > 1 and env == "robotouille":
        # Trailing actions without a placement (e.g. waits) join the last subtask.
        groups[-2].extend(groups.pop())
    if len(groups) == 1:
        # The root must plan at least two subtasks (one would be a grounding attempt).
        groups = [[i] for i in groups[0]]
    return [Group(_group_name([actions[i] for i in g], env), tuple(g)) for g in groups]


def _ends_group(action: str, following: Sequence[str]) -> bool:
    words = action.split()
    if words[0] not in ("Place", "Stack"):
        return False
    if not following:
        return True
    after = following[0].split()
    return not (after[0] in ("Cut", "Cook", "Fry") and after[1] == words[1])


def _object_type(obj: str) -> str:
    """``apple 3`` -> ``apple``: what the agent can name before it has seen the object."""
    return obj.rsplit(" ", 1)[0] if obj.rsplit(" ", 1)[-1].isdigit() else obj


def _group_name(actions: Sequence[str], env: EnvName) -> str:
    if env == "robotouille":
        return _robotouille_group_name(actions)
    main = [a for a in actions if not a.startswith(("go to ", "open ", "close "))]
    if not main:
        return actions[-1]
    words = main[0].split()
    verb = words[0]
    obj = _object_type(" ".join(words[1:3]))
    if verb == "take":
        return f"find and take the {obj}"
    if verb == "put":
        place = main[0].split(" in/on ", 1)[-1]
        return f"put the {obj} in {place}"
    if verb in ("clean", "heat", "cool"):
        tool = main[0].split(" with ", 1)[-1]
        return f"{verb} the {obj} with {tool}"
    if verb == "use":
        return f"turn on {' '.join(words[1:3])}"
    return leaf_name(main[0], env)


def _robotouille_group_name(actions: Sequence[str]) -> str:
    placement = next((a for a in reversed(actions) if a.startswith(("Place ", "Stack "))), None)
    last = _USING.sub("", placement or actions[-1])
    cut = next((a for a in actions if a.startswith("Cut ")), None)
    words = last.split()
    if words[0] == "Stack" and " on top of " in last:
        item = words[1]
        target = last.split(" on top of ", 1)[1]
        placed = f"stack {item} on top of {target}"
    elif words[0] == "Place" and " on " in last:
        item = words[1]
        placed = f"put {item} on {last.split(' on ', 1)[1]}"
    else:
        return leaf_name(actions[-1], "robotouille")
    if cut is not None and cut.split()[1] == item:
        return f"cut {item} and {placed.replace(item, 'it', 1)}"
    return placed


def _signature(actions: Sequence[str]) -> tuple[str, ...]:
    return tuple(a.split(" ", 1)[0].lower() for a in actions)


def _steps_list(items: Sequence[str]) -> str:
    return ", then ".join(f'"{item}"' for item in items)


class _Conversation:
    """Accumulates demo messages and each node's latest think."""

    def __init__(self, pack: PromptPack) -> None:
        self.pack = pack
        self.messages: list[Message] = []

    def user(self, text: str) -> None:
        self.messages.append(Message("user", text))

    def reply(self, think: str, subtasks: Sequence[str]) -> str:
        self.messages.append(Message("assistant", plan_json(PlanReply(think, tuple(subtasks)))))
        return think

    def prompt(self, prompt: Prompt) -> None:
        self.user(self.pack.render(prompt))


def _omitted_observation(step: ExpertStep, env: EnvName) -> Observation:
    """Robotouille: the whole observation is omitted; ALFWorld: its valid actions are."""
    if env == "robotouille":
        return Observation(text=OMITTED)
    return Observation(text=step.observation.text, valid_actions=(OMITTED,))


def recap_messages(trace: ExpertTrace, groups: Sequence[Group], pack: PackName) -> list[Message]:
    """The ReCAP conversation of the two-level plan ``groups`` over ``trace``."""
    chat = _Conversation(PromptPack(pack))
    env = trace.env
    names = [g.name for g in groups]
    chat.user(
        chat.pack.template(
            "demo_init", observation=chat.pack.observation(trace.initial), task=trace.goal
        )
    )
    root_think = chat.reply(
        f"The goal is: {trace.goal}. I split it into subtasks that each finish one part of "
        f"it, in this order: {_steps_list(names)}.",
        names,
    )
    shown: set[tuple[str, ...]] = set()
    for index, group in enumerate(groups):
        actions = [trace.steps[i].action for i in group.steps]
        signature = _signature(actions)
        if signature in shown and index < len(groups) - 1:
            chat.user(chat.pack.template("demo_omitted", task=group.name))
            chat.messages.append(
                Message("assistant", chat.pack.template("demo_assumed", task=group.name))
            )
        else:
            shown.add(signature)
            _play_group(chat, trace, group, env)
        remaining = names[index + 1 :]
        kind: PromptKind
        if len(group.steps) == 1:  # the subtask was itself the leaf: a leaf return
            last = trace.steps[group.steps[0]]
            kind = "leaf_up" if remaining else "leaf_judge_done"
            observation: Observation | None = _omitted_observation(last, env)
        else:
            kind = "nonleaf_up" if remaining else "nonleaf_judge_done"
            observation = None
        chat.prompt(
            Prompt(
                kind=kind,
                task=trace.goal,
                observation=observation,
                done=group.name,
                think=root_think,
                subtasks=tuple(remaining),
            )
        )
        if remaining:
            root_think = chat.reply(
                f'"{group.name}" is done. The remaining subtasks still lead to the goal, so I '
                "keep them.",
                remaining,
            )
        else:
            chat.reply(f'"{group.name}" was the last subtask, so the goal is reached.', [])
    return chat.messages


def _play_group(chat: _Conversation, trace: ExpertTrace, group: Group, env: EnvName) -> None:
    """The messages of one mid-level subtask: its plan, each leaf, and each return.

    A subtask of one action is itself the leaf: it is answered with the action at once.
    """
    leaves = [leaf_name(trace.steps[i].action, env) for i in group.steps]
    chat.prompt(Prompt(kind="down", task=group.name))
    if len(group.steps) == 1:
        action = trace.steps[group.steps[0]].action
        chat.reply(f'"{group.name}" is the valid action "{action}" itself.', [action])
        return
    think = chat.reply(
        f"To {group.name}, I do these steps in order: {_steps_list(leaves)}.", leaves
    )
    for position, step_index in enumerate(group.steps):
        step = trace.steps[step_index]
        leaf = leaves[position]
        chat.prompt(Prompt(kind="down", task=leaf))
        chat.reply(
            f'"{leaf}" is the valid action "{step.action}", so I answer with it exactly.',
            [step.action],
        )
        remaining = leaves[position + 1 :]
        chat.prompt(
            Prompt(
                kind="leaf_up" if remaining else "leaf_judge_done",
                task=group.name,
                observation=_omitted_observation(step, env),
                done=leaf,
                think=think,
                subtasks=tuple(remaining),
            )
        )
        if remaining:
            think = chat.reply(
                f'"{leaf}" is done; the next steps are still needed for "{group.name}".',
                remaining,
            )
        else:
            chat.reply(f'All steps of "{group.name}" are done, so it is complete.', [])


def react_messages(trace: ExpertTrace, groups: Sequence[Group], pack: PackName) -> list[Message]:
    """The flat transcript of ``trace``: each observation, then ``Reasoning:`` and ``Action:``."""
    prompts = PromptPack(pack)
    group_of = {i: g for g in groups for i in g.steps}
    messages: list[Message] = []
    observation = trace.initial
    for index, step in enumerate(trace.steps):
        messages.append(Message("user", prompts.observation(observation)))
        group = group_of[index]
        leaf = leaf_name(step.action, trace.env)
        messages.append(
            Message(
                "assistant",
                f'Reasoning: I am working on "{group.name}"; the next step is "{leaf}".\n'
                f"Action: {step.action}",
            )
        )
        observation = _omitted_observation(step, trace.env)
    return messages


def to_json(messages: Sequence[Message]) -> list[dict[str, str]]:
    """Messages as JSON values."""
    return [{"role": m.role, "content": m.content} for m in messages]


def demo_record(trace: ExpertTrace, pack: PackName) -> dict[str, object]:
    """Everything a demo file stores: the source, the grouping and both conversations."""
    groups = group_actions([s.action for s in trace.steps], trace.env)
    return {
        "format": 1,
        "pack": pack,
        "task_type": trace.task_type,
        "source": {
            "env": trace.env,
            "task_id": trace.task_id,
            "goal": trace.goal,
            "expert_actions": [s.action for s in trace.steps],
        },
        "groups": [{"name": g.name, "steps": list(g.steps)} for g in groups],
        "recap": to_json(recap_messages(trace, groups, pack)),
        "react": to_json(react_messages(trace, groups, pack)),
    }


def dumps(record: dict[str, object]) -> str:
    """The stable text of a demo file."""
    return json.dumps(record, indent=1, ensure_ascii=False) + "\n"
