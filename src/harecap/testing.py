"""Tiny stand-ins for an env, an agent and a model, to exercise the runner without real parts.

The runner's tests and ``benchmarks/harness_bench.py`` use them; they also show in a few lines
what the runner expects of each part. Walking forward ``target`` cells wins a
:class:`WalkEnv` task; :class:`StepAgent` asks its model for one action per step;
:class:`WalkModel` answers ``forward`` (or whatever its ``reply`` function says).

>>> from harecap.trajectory import Recorder
>>> env, model, recorder = WalkEnv(), WalkModel(), Recorder()
>>> task = walk_tasks(1, target=2)[0]
>>> first = env.reset(task).observation
>>> agent = StepAgent(model, recorder)
>>> agent.reset(task, first)
>>> env.step(agent.act(first).action).observation.text
'You stand on cell1. The goal is cell2.'
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import KW_ONLY, dataclass, field, replace
from fnmatch import fnmatch

from harecap.config import RunConfig
from harecap.core import (
    Act,
    CallContext,
    ChatModel,
    Completion,
    Finish,
    IdSyntax,
    Message,
    Observation,
    ResetResult,
    StepResult,
    Task,
    Usage,
)
from harecap.errors import ReplyParseError
from harecap.runs.components import Components
from harecap.runs.episode import RunHeader, episode_id
from harecap.trajectory import LLMCall, Recorder

WALK_IDS = IdSyntax(pattern=r"\b(cell)(\d+)\b")
"""Object ids of :class:`WalkEnv` text (``cell3``)."""

WALK_ACTIONS = ("forward", "wait")


def walk_tasks(
    n: int, *, target: int = 3, max_steps: int = 10, suite: str = "robotouille/walk"
) -> list[Task]:
    """``n`` walk tasks ``walk/0`` .. ``walk/<n-1>``, each won by ``target`` forward steps."""
    return [
        Task(
            id=f"walk/{i}",
            env="robotouille",
            suite=suite,
            goal=f"Reach cell{target}.",
            seed=i,
            max_steps=max_steps,
            meta={"target": target},
        )
        for i in range(n)
    ]


class WalkEnv:
    """A corridor of cells: ``forward`` moves one cell, ``wait`` does nothing.

    With ``named=True`` the actions name the cells (``step to cell3``, ``wait at cell2``), so
    rules can be learned from the episodes. ``Task.meta["target"]`` is the winning cell
    (default 3). ``Task.meta["explode_at"]`` makes that step raise ``RuntimeError``, to test how
    the runner handles a failing episode.
    """

    def __init__(self, *, named: bool = False) -> None:
        self.named = named
        self.position = 0
        self.target = 3
        self.t = 0
        self.explode_at = 0
        self.closed = False

    def reset(self, task: Task) -> ResetResult:
        self.position, self.t = 0, 0
        self.target = int(task.meta.get("target", 3))
        self.explode_at = int(task.meta.get("explode_at", 0))
        return ResetResult(self._observation(), task.goal, {})

    def step(self, action: str) -> StepResult:
        self.t += 1
        if self.t == self.explode_at:
            raise RuntimeError(f"the walk env exploded at step {self.t}")
        actions = self.actions()
        valid = action in actions
        if valid and action == actions[0]:
            self.position += 1
        success = self.position >= self.target
        observation = (
            self._observation()
            if valid
            else Observation(text="Nothing happens.", valid_actions=actions)
        )
        return StepResult(
            observation, float(success), success, False, {"success": success, "valid_action": valid}
        )

    def close(self) -> None:
        self.closed = True

    def actions(self) -> tuple[str, ...]:
        """The valid actions here: move on first, then wait."""
        if self.named:
            return (f"step to cell{self.position + 1}", f"wait at cell{self.position}")
        return WALK_ACTIONS

    def _observation(self) -> Observation:
        return Observation(
            text=f"You stand on cell{self.position}. The goal is cell{self.target}.",
            valid_actions=self.actions(),
        )


@dataclass(eq=False)
class StepAgent:
    """A flat agent: one model call per step, whose reply must be one valid action.

    A reply that is not a valid action is answered with feedback and asked again, up to
    ``max_retries`` times; then the episode ends with a parse error. The reply ``finish`` stops.
    Every call is recorded as an ``llm_call`` event (``grounding`` when the reply is a valid
    action). ``node_task`` (a format string over ``{action}``) becomes every action's leaf
    task, so rules can be learned from the episodes.
    """

    model: ChatModel
    recorder: Recorder
    _: KW_ONLY
    max_retries: int = 2
    node_task: str | None = None
    episode_id: str = ""
    sample_index: int = 0
    """Passed, with ``episode_id``, to the model in every call context."""
    calls: int = field(default=0, init=False)
    """Calls made in this episode; the last call's id."""
    goal: str = field(default="", init=False)

    def reset(self, task: Task, observation: Observation) -> None:
        del observation
        self.calls, self.goal = 0, task.goal

    def act(self, observation: Observation) -> Act | Finish:
        messages = [
            Message("system", f"Reply with one valid action. Goal: {self.goal}"),
            Message(
                "user", f"{observation.text}\nValid actions: {', '.join(observation.valid_actions)}"
            ),
        ]
        for _ in range(self.max_retries + 1):
            text, call_id = self._ask(messages, observation.valid_actions)
            if text == "finish":
                return Finish("the model said finish")
            if text in observation.valid_actions:
                task = self.node_task.format(action=text) if self.node_task else None
                return Act(action=text, source="llm", call_id=call_id, node_task=task)
            messages = [
                *messages,
                Message("assistant", text),
                Message("user", f"{text!r} is not a valid action; try again."),
            ]
        raise ReplyParseError(f"no valid action after {self.max_retries + 1} replies")

    def _ask(self, messages: Sequence[Message], valid: Sequence[str]) -> tuple[str, int]:
        self.calls += 1
        context = CallContext(
            episode_id=self.episode_id,
            sample_index=self.sample_index,
            call_index=self.calls,
            prompt_kind="step",
        )
        completion = self.model.complete(messages, context=context)
        text = completion.text.strip()
        ok = text in valid
        self.recorder.record(
            LLMCall.of(
                completion,
                call_id=self.calls,
                prompt_kind="step",
                messages=self.recorder.message_refs(messages),
                parsed={"action": text} if ok else None,
                parse_error=None if ok or text == "finish" else "not a valid action",
                grounding=ok,
            )
        )
        return text, self.calls


def first_valid_action(messages: Sequence[Message]) -> str:
    r"""The first action listed after ``Valid actions:`` in the last message.

    >>> first_valid_action([Message("user", "x\nValid actions: forward, wait")])
    'forward'
    """
    text = messages[-1].content if messages else ""
    _, _, listed = text.rpartition("Valid actions: ")
    return listed.split(", ")[0].strip() if listed else ""


class WalkModel:
    """A thread-safe deterministic model: replies ``reply(messages)``, after ``latency_s``.

    Usage counts one prompt token per word of the request and one completion token per word of
    the reply, so totals are easy to compute by hand. ``cached_tokens`` reports every prompt
    word but the last message's as cached (a server's prefix cache would do about that).
    """

    def __init__(
        self,
        reply: Callable[[Sequence[Message]], str] = first_valid_action,
        *,
        latency_s: float = 0.0,
        name: str = "walk-model",
    ) -> None:
        self.reply = reply
        self.latency_s = latency_s
        self.name = name
        self._lock = threading.Lock()
        self.calls = 0
        """Calls answered so far."""

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        del context
        if self.latency_s > 0:
            time.sleep(self.latency_s)  # stands in for the server's time
        text = self.reply(messages)
        with self._lock:
            self.calls += 1
        words = [len(m.content.split()) for m in messages]
        usage = Usage(
            prompt_tokens=sum(words),
            completion_tokens=len(text.split()),
            cached_tokens=sum(words[:-1]),
        )
        return Completion(text=text, usage=usage, model=self.name, latency_s=self.latency_s)


EXPLODING_TASK = "walk/3"
"""The walk task :func:`walk_components` makes raise at its second step."""


def walk_components(cfg: RunConfig) -> Components:
    """A run's parts from the doubles, built from ``cfg`` (a factory worker processes can call).

    The tasks are ``walk/0`` .. ``walk/<n-1>`` with ``n = cfg.suite.limit`` (default 6), kept
    by ``cfg.suite.tasks`` and dropped by ``cfg.suite.exclude`` globs; :data:`EXPLODING_TASK`
    raises at step 2. The model is a
    :class:`WalkModel` with ``cfg.model.latency_s`` (if the model config has one).
    """
    tasks = walk_tasks(cfg.suite.limit or 6)
    tasks = [
        replace(task, meta={**task.meta, "explode_at": 2}) if task.id == EXPLODING_TASK else task
        for task in tasks
        if not cfg.suite.tasks or any(fnmatch(task.id, glob) for glob in cfg.suite.tasks)
        if not any(fnmatch(task.id, glob) for glob in cfg.suite.exclude)
    ]

    def make_agent(model: ChatModel, recorder: Recorder, task: Task, k: int) -> StepAgent:
        return StepAgent(model, recorder, episode_id=episode_id(task.id, k), sample_index=k)

    return Components(
        tasks=tasks,
        model=WalkModel(latency_s=float(getattr(cfg.model, "latency_s", 0.0) or 0.0)),
        make_env=WalkEnv,
        make_agent=make_agent,
        header=RunHeader(method=cfg.method, model="walk-model", id_syntax=WALK_IDS),
    )
