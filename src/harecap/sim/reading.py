"""Reading a conversation the way a model reads it: pure functions from messages to facts.

The simulated LLM gets nothing but the request's messages. From their text it finds the protocol
(ReCAP's JSON plans or a flat baseline's ``Reasoning:/Action:`` steps), the environment, what the
last prompt asks (its *kind*), the current task, the latest observation and its valid actions,
and the actions executed so far that the conversation still shows. The markers below are the
literal sentences of harecap's prompt packs (``harecap.agents`` templates); a conversation in
other words is read as ``unknown``.
"""

from __future__ import annotations

import itertools
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from harecap.core import EnvName, Message

Protocol = Literal["recap", "react", "cot", "unknown"]
Kind = Literal[
    "init",
    "down",
    "down_max_depth",
    "leaf_up",
    "leaf_judge_done",
    "nonleaf_up",
    "nonleaf_judge_done",
    "fail",
    "step",
    "unknown",
]
"""What the last prompt asks. ``step`` is a flat baseline's step; the ReCAP kinds are the
agent's prompt kinds (``down_max_depth``: the DOWN prompt at the depth limit)."""

RT_OBSERVATION = "Here is the current environment observation:\n"
VALID_ACTIONS = "Valid Actions:\n"
RT_SYSTEM = "You are an agent acting in a game environment. For the task you are given"
RT_INIT = "Now you need to make a new meal. Here is the goal description:\nGoal: "
AW_INIT = "Here are the rules of the environment:\n"
CURRENT_TASK = "Your current task: "
DONE = "You have successfully completed the task: "
PREVIOUS_THINK = "Your previous think: "
REMAINING = "Your remaining subtasks:\n"
CURRENT_SUBTASKS = "Your current subtasks:\n"
FAILED = "The subtask you produced is not a valid action: "
DOWN_HEAD = "OK.\n\n" + CURRENT_TASK
MAX_DEPTH = "You have reached the maximum depth of task decomposition."
JUDGE = "There are no remaining subtasks for the current task."
REMINDER_END = "END OF RULES.\n\n"
REMINDER_HEAD = "We have exchanged many messages, so here is a reminder of the rules"
RETRY_MARKERS = ("Your reply could not be parsed as JSON.", "Your reply could not be used:")
FLAT_FORMAT = "Output format. Answer in exactly this form:\nReasoning:"
FLAT_GOAL = "\nYour goal: "
REACT_STEP = "Give your reasoning and your next action."
COT_STEP = "Think step by step about the goal and the current state, then give your next action."
COT_ACTIONS = "Actions taken so far:\n"
STEP_ERROR = "Error Feedback:"
AW_TASK = re.compile(r"Your task is to: (.+?)\.?\s*$", re.MULTILINE)
_NUMBERED = re.compile(r"^\d+\. (.*)$")


@dataclass(frozen=True, slots=True)
class SeenObservation:
    """An observation shown in a message: its text and valid actions, and where it was."""

    text: str
    """The env's text (Robotouille: the state description; ALFWorld: the feedback)."""
    valid_actions: tuple[str, ...]
    message: int
    """Index of the message that shows it."""


@dataclass(frozen=True, slots=True)
class Executed:
    """An action the conversation shows was executed, with the observation after it."""

    action: str
    after: SeenObservation


@dataclass(frozen=True, slots=True, kw_only=True)
class Reading:
    """Everything the simulated LLM reads from one request."""

    protocol: Protocol
    env: EnvName | None
    kind: Kind
    retry: bool = False
    """The previous reply was rejected (a JSON or schema error, or a flat step's feedback)."""
    goal: str = ""
    """The episode's goal as the first prompt states it."""
    task: str = ""
    """The current task (ReCAP) or the goal (flat)."""
    done: str | None = None
    """The subtask that just completed (return prompts)."""
    think: str = ""
    """The addressed node's previous think (returns and FAIL)."""
    subtasks: tuple[str, ...] = ()
    """Remaining subtasks (``*_up``) or the full list (``fail``)."""
    failed: str | None = None
    """The invalid subtask a FAIL prompt names."""
    observation: SeenObservation | None = None
    """The latest observation in the conversation."""
    initial: SeenObservation | None = None
    """The observation of the episode's first prompt (ReCAP keeps it pinned)."""
    observations: tuple[SeenObservation, ...] = ()
    """Every observation after the demo, oldest first."""
    executed: tuple[Executed, ...] = ()
    """Executed actions the conversation still shows, oldest first (ReCAP; ReAct with full
    history)."""
    actions_so_far: tuple[str, ...] | None = None
    """The action list a CoT step prompt shows (``None`` for other prompts)."""
    prompt: str = ""
    """The last user message, without a rule reminder."""
    init_message: str = ""
    """The text of the episode's first prompt: it keys the per-episode skill."""
    replies: tuple[str, ...] = field(default=(), repr=False)
    """The assistant messages after the first prompt, oldest first."""
    since_observation: int = 0
    """Assistant messages since the latest executed action's observation (or the first prompt):
    calls without progress."""


def read(messages: Sequence[Message]) -> Reading:
    """Read a request: the protocol, the env, the prompt kind and the facts it shows."""
    if messages and messages[0].role == "system" and FLAT_FORMAT in messages[0].content:
        return _read_flat(messages)
    return _read_recap(messages)


# -- ReCAP ---------------------------------------------------------------------------------


def _init_index(messages: Sequence[Message]) -> int | None:
    for i, m in enumerate(messages):
        if m.role != "user":
            continue
        if is_init(strip_reminder(m.content)):
            return i
    return None


def is_init(text: str) -> bool:
    """Whether ``text`` is a ReCAP initial prompt (not a demo that quotes one)."""
    if text.startswith(RT_SYSTEM):
        return RT_INIT in text
    return text.startswith(AW_INIT) and VALID_ACTIONS in text


def strip_reminder(text: str) -> str:
    """The prompt without the rule reminder the Robotouille agent prefixes now and then."""
    if text.startswith(REMINDER_HEAD) and REMINDER_END in text:
        return text.split(REMINDER_END, 1)[1]
    return text


def _read_recap(messages: Sequence[Message]) -> Reading:
    start = _init_index(messages)
    last = _last_user(messages)
    if start is None or last is None:
        return Reading(protocol="unknown", env=None, kind="unknown")
    init_text = strip_reminder(messages[start].content)
    env: EnvName = "robotouille" if RT_INIT in init_text else "alfworld"
    prompt = strip_reminder(messages[last].content)
    observations = tuple(
        seen
        for i in range(start, len(messages))
        if messages[i].role == "user"
        and (seen := observation_in(strip_reminder(messages[i].content), i, env)) is not None
    )
    retry = last > 0 and any(messages[last - 1].content.startswith(m) for m in RETRY_MARKERS)
    kind = _recap_kind(prompt, first=last == start)
    fields = _prompt_fields(prompt, kind)
    replies = tuple(m.content for m in messages[start + 1 :] if m.role == "assistant")
    executed = _executed(messages, start, env)
    shown_at = executed[-1].after.message if executed else start
    since = sum(1 for m in messages[shown_at:] if m.role == "assistant")
    return Reading(
        protocol="recap",
        env=env,
        kind=kind,
        retry=retry,
        goal=_goal(init_text, env),
        observation=observations[-1] if observations else None,
        initial=observations[0] if observations and observations[0].message == start else None,
        observations=observations,
        executed=executed,
        prompt=prompt,
        init_message=init_text,
        replies=replies,
        since_observation=since,
        task=fields.task,
        done=fields.done,
        think=fields.think,
        subtasks=fields.subtasks,
        failed=fields.failed,
    )


def _last_user(messages: Sequence[Message]) -> int | None:
    for i in range(len(messages) - 1, -1, -1):
        if messages[i].role == "user":
            return i
    return None


def _recap_kind(prompt: str, *, first: bool) -> Kind:
    if first or is_init(prompt):
        return "init"
    if prompt.startswith(DOWN_HEAD):
        return "down_max_depth" if MAX_DEPTH in prompt else "down"
    if prompt.startswith(FAILED):
        return "fail"
    if prompt.startswith(DONE):
        leaf = VALID_ACTIONS in prompt.split(PREVIOUS_THINK, 1)[0]
        judge = JUDGE in prompt
        if leaf:
            return "leaf_judge_done" if judge else "leaf_up"
        return "nonleaf_judge_done" if judge else "nonleaf_up"
    return "unknown"


def _line_after(text: str, marker: str) -> str | None:
    at = text.rfind(marker)
    if at < 0:
        return None
    return text[at + len(marker) :].split("\n", 1)[0]


def _lines_after(text: str, marker: str) -> tuple[str, ...]:
    at = text.rfind(marker)
    if at < 0:
        return ()
    block = text[at + len(marker) :].split("\n\n", 1)[0]
    return tuple(line for line in block.split("\n") if line)


@dataclass(frozen=True, slots=True)
class _Fields:
    task: str
    done: str | None
    think: str
    subtasks: tuple[str, ...]
    failed: str | None


def _prompt_fields(prompt: str, kind: Kind) -> _Fields:
    returns = ("leaf_up", "leaf_judge_done", "nonleaf_up", "nonleaf_judge_done")
    subtasks: tuple[str, ...] = ()
    if kind in ("leaf_up", "nonleaf_up"):
        subtasks = _lines_after(prompt, REMAINING)
    elif kind == "fail":
        subtasks = _lines_after(prompt, CURRENT_SUBTASKS)
    return _Fields(
        task=_line_after(prompt, CURRENT_TASK) or "",
        done=_line_after(prompt, DONE) if kind in returns else None,
        think=(_line_after(prompt, PREVIOUS_THINK) or "") if kind in (*returns, "fail") else "",
        subtasks=subtasks,
        failed=prompt[len(FAILED) :].split("\nIt does not appear", 1)[0]
        if kind == "fail"
        else None,
    )


def _goal(init_text: str, env: EnvName) -> str:
    if env == "robotouille":
        return init_text.split(RT_INIT, 1)[1].split("\n", 1)[0]
    found = AW_TASK.search(init_text)
    if found is not None:
        return found.group(1).strip()
    return _line_after(init_text, CURRENT_TASK) or ""


def observation_in(text: str, message: int, env: EnvName) -> SeenObservation | None:
    """The observation a prompt shows, or ``None`` if it shows none.

    Robotouille: the state after the observation header, then its valid actions. ALFWorld: the
    paragraph before ``Valid Actions:`` (without a ``You have successfully completed`` line).
    """
    if env == "robotouille":
        at = text.rfind(RT_OBSERVATION)
        if at < 0:
            return None
        body = text[at + len(RT_OBSERVATION) :]
        state, sep, rest = body.partition("\n\n" + VALID_ACTIONS)
        if not sep:
            return None
        return SeenObservation(state, _action_block(rest), message)
    at = text.rfind("\n\n" + VALID_ACTIONS)
    if at < 0:
        return None
    head = text[:at]
    paragraph = head.rsplit("\n\n", 1)[-1]
    if paragraph.startswith(DONE):
        paragraph = paragraph.split("\n", 1)[1] if "\n" in paragraph else ""
    rest = text[at + 2 + len(VALID_ACTIONS) :]
    return SeenObservation(paragraph, _action_block(rest), message)


def _action_block(rest: str) -> tuple[str, ...]:
    block = rest.split("\n\n", 1)[0]
    return tuple(line for line in block.split("\n") if line)


def reply_subtasks(text: str) -> tuple[str, ...] | None:
    """The subtasks of a JSON plan reply, or ``None`` if the text is not one."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return None
    if not isinstance(data, dict) or not isinstance(data.get("subtasks"), list):
        return None
    items = data["subtasks"]
    if not all(isinstance(x, str) for x in items):
        return None
    return tuple(items)


def _executed(messages: Sequence[Message], start: int, env: EnvName) -> tuple[Executed, ...]:
    """Leaf answers followed by a successful-return prompt that shows the next observation."""
    out: list[Executed] = []
    for i in range(start + 1, len(messages) - 1):
        reply, after = messages[i], messages[i + 1]
        if reply.role != "assistant" or after.role != "user":
            continue
        text = strip_reminder(after.content)
        if not text.startswith(DONE):
            continue
        subtasks = reply_subtasks(reply.content)
        if subtasks is None or len(subtasks) != 1:
            continue
        seen = observation_in(text, i + 1, env)
        if seen is not None:
            out.append(Executed(subtasks[0], seen))
    return tuple(out)


# -- flat baselines ------------------------------------------------------------------------


def _read_flat(messages: Sequence[Message]) -> Reading:
    system = messages[0].content
    goal = system.rsplit(FLAT_GOAL, 1)[-1].strip() if FLAT_GOAL in system else ""
    steps = [
        i
        for i, m in enumerate(messages)
        if m.role == "user" and (REACT_STEP in m.content or COT_STEP in m.content)
    ]
    last = _last_user(messages)
    if not steps or last is None:
        return Reading(protocol="unknown", env=None, kind="unknown", goal=goal)
    current = steps[-1]
    text = messages[current].content
    env: EnvName = "robotouille" if RT_OBSERVATION in text else "alfworld"
    protocol: Protocol = "cot" if COT_STEP in text else "react"
    observations: list[SeenObservation] = []
    for i in steps:
        seen = _flat_observation(messages[i].content, i, env)
        if seen is not None:
            observations.append(seen)
    executed: list[Executed] = []
    for a, b in itertools.pairwise(steps):
        action = (
            _action_of(messages[b - 1].content) if messages[b - 1].role == "assistant" else None
        )
        seen = _flat_observation(messages[b].content, b, env)
        if action is not None and seen is not None and b - a == 2:
            executed.append(Executed(action, seen))
    actions = _lines_after(text, COT_ACTIONS) if protocol == "cot" else None
    if actions is not None:
        actions = tuple(m.group(1) for line in actions if (m := _NUMBERED.match(line)) is not None)
    prompt = messages[last].content
    return Reading(
        protocol=protocol,
        env=env,
        kind="step",
        retry=last != current,
        goal=goal,
        task=goal,
        observation=observations[-1] if observations else None,
        initial=observations[0] if observations else None,
        observations=tuple(observations),
        executed=tuple(executed),
        actions_so_far=actions,
        prompt=prompt,
        init_message=system + "\n" + messages[steps[0]].content,
        replies=tuple(m.content for m in messages if m.role == "assistant"),
    )


def _flat_observation(text: str, message: int, env: EnvName) -> SeenObservation | None:
    return observation_in(text, message, env)


_ACTION_LINE = re.compile(r"^\s*Action\s*:\s*(.+?)\s*$", re.MULTILINE | re.IGNORECASE)


def _action_of(reply: str) -> str | None:
    found = list(_ACTION_LINE.finditer(reply))
    return found[-1].group(1) if found else None
