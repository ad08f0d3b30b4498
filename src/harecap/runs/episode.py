"""One episode: ``run_episode`` plays a task to its end, recording every step.

It is the loop every method shares: reset the env, reset the agent, then ask the agent for an
action and step the env until the goal is reached, the step budget runs out, the agent stops, or a
limit or an unparsable reply ends the episode. It records ``episode_start``, one ``action`` per
step and ``episode_end`` (the agent records its own calls and plan events). :class:`EpisodeModel`
is the shared model as one episode sees it, with the per-episode caps.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import harecap
from harecap.core import (
    Act,
    Agent,
    CallContext,
    ChatModel,
    Completion,
    Finish,
    IdSyntax,
    Message,
    StepResult,
    Task,
    TextEnv,
)
from harecap.errors import BudgetExceeded, InvalidActionError, ReplyParseError
from harecap.runs.progress import CallMeter
from harecap.runs.results import EpisodeResult
from harecap.trajectory import (
    Action,
    Deviation,
    EpisodeEnd,
    EpisodeStart,
    Event,
    Recorder,
    Termination,
    local_usage,
    totals,
)


@dataclass(frozen=True, slots=True, kw_only=True)
class RunHeader:
    """What every ``episode_start`` of a run records besides the task."""

    method: str
    """``recap``, ``harecap``, ``react`` or ``cot``."""
    model: str
    simulated_model: bool = False
    config_hash: str = ""
    id_syntax: IdSyntax | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)
    """The agent, grounder and model settings (JSON values), and the run's ``label``."""


# -- one episode -------------------------------------------------------------------------------


def run_episode(
    env: TextEnv,
    agent: Agent,
    task: Task,
    *,
    recorder: Recorder,
    header: RunHeader,
    sample_index: int = 0,
) -> EpisodeResult:
    """Play ``task`` to its end and return the outcome; every step is recorded.

    Unexpected exceptions propagate (``run_suite`` records them as errors); a
    :class:`~harecap.errors.BudgetExceeded`, :class:`~harecap.errors.ReplyParseError` or
    :class:`~harecap.errors.InvalidActionError` ends the episode with that reason. Every ending
    but ``goal`` and ``max_steps`` records its message in ``episode_end.error`` (for
    ``agent_done``, the agent's finish reason).
    """
    started = time.monotonic()
    reset = env.reset(task)
    recorder.record(
        start_event(task, header, sample_index=sample_index, goal=reset.goal, info=reset.info)
    )
    observation, steps, success = reset.observation, 0, False
    termination: Termination = "max_steps"
    message: str | None = None
    try:
        agent.reset(task, observation)
        while not task.max_steps or steps < task.max_steps:
            decision = agent.act(observation)
            if isinstance(decision, Finish):
                termination, message = "agent_done", f"the agent finished: {decision.reason}"
                break
            result = env.step(decision.action)
            steps += 1
            success = bool(result.info.get("success", False))
            recorder.record(action_event(steps, decision, observation.valid_actions, result))
            observation = result.observation
            if success:
                termination = "goal"
                break
            if result.terminated or result.truncated:
                termination = "max_steps"  # the env's own step limit ended it
                break
    except BudgetExceeded as e:
        termination, message = budget_termination(e.limit), str(e)
    except ReplyParseError as e:
        termination, message = "parse_error", str(e)
    except InvalidActionError as e:
        termination, message = "invalid_action", str(e)
    end = end_event(
        recorder.events,
        success=success,
        steps=steps,
        termination=termination,
        wall_s=time.monotonic() - started,
        error=message,
    )
    recorder.record(end)
    return episode_result(end, recorder)


def start_event(
    task: Task,
    header: RunHeader,
    *,
    sample_index: int,
    goal: str,
    info: Mapping[str, Any] | None = None,
) -> EpisodeStart:
    """The ``episode_start`` of ``task`` in a run described by ``header``.

    The scalar entries of the env's reset ``info`` are kept as ``env_info``.
    """
    ids = header.id_syntax
    return EpisodeStart(
        episode_id=episode_id(task.id, sample_index),
        task_id=task.id,
        env=task.env,
        suite=task.suite,
        split=str(task.meta.get("split", "")),
        seed=task.seed,
        sample_index=sample_index,
        goal=goal,
        max_steps=task.max_steps,
        method=header.method,
        model=header.model,
        simulated_model=header.simulated_model,
        config_hash=header.config_hash,
        id_pattern=ids.pattern if ids else "",
        id_type_group=ids.type_group if ids else 1,
        meta=dict(task.meta),
        env_info={k: v for k, v in (info or {}).items() if isinstance(v, str | int | float | bool)},
        settings=dict(header.settings),
        harecap_version=harecap.__version__,
    )


def action_event(t: int, act: Act, valid_actions: Sequence[str], result: StepResult) -> Action:
    """The ``action`` event of step ``t``.

    It holds the decision, the valid actions it was chosen from, and what the env answered.
    """
    return Action(
        t=t,
        **asdict(act),
        valid_actions=list(valid_actions),
        observation=result.observation.text,
        reward=result.reward,
        terminated=result.terminated,
        truncated=result.truncated,
        success=bool(result.info.get("success", False)),
        valid=bool(result.info.get("valid_action", True)),
    )


def end_event(
    events: Sequence[Event],
    *,
    success: bool,
    steps: int,
    termination: Termination,
    wall_s: float,
    error: str | None = None,
    traceback_text: str | None = None,
) -> EpisodeEnd:
    """The ``episode_end`` with totals computed from the events recorded so far.

    >>> end_event([], success=False, steps=0, termination="agent_done", wall_s=0.0).n_calls
    0
    """
    sums = totals(events)
    return EpisodeEnd(
        success=success,
        steps=steps,
        termination=termination,
        **sums.counts(),
        usage=sums.usage,
        local_prompt_tokens=sums.local_prompt_tokens,
        **local_usage(sums),
        llm_latency_s=sums.llm_latency_s,
        wall_s=wall_s,
        error=error,
        traceback=traceback_text,
    )


def budget_termination(limit: str) -> Termination:
    """The termination reason of a :class:`~harecap.errors.BudgetExceeded` limit.

    >>> budget_termination("max_calls"), budget_termination("run_tokens")
    ('max_calls', 'run_budget')
    """
    if limit in ("max_calls", "max_tokens", "max_steps"):
        return limit  # type: ignore[return-value]
    if limit.startswith("run_"):
        return "run_budget"
    return "max_calls"


def episode_id(task_id: str, sample_index: int) -> str:
    """The id of one episode: the task id, with ``@k`` for repetitions other than the first.

    >>> episode_id("sync/0/42", 0), episode_id("sync/0/42", 2)
    ('sync/0/42', 'sync/0/42@2')
    """
    return f"{task_id}@{sample_index}" if sample_index else task_id


def episode_result(end: EpisodeEnd, recorder: Recorder) -> EpisodeResult:
    """The results row of an episode that ``recorder`` recorded and ``end`` ended."""
    start = next(e for e in recorder.events if isinstance(e, EpisodeStart))
    path = getattr(recorder, "path", None)
    name = path.name if path is not None else ""
    return EpisodeResult.of(
        start,
        end,
        episode_file=f"episodes/{name}" if name else "",
        deviations=deviation_counts(recorder.events),
    )


def deviation_counts(events: Sequence[Event]) -> dict[str, int]:
    """How many ``deviation`` events of each name ``events`` hold.

    >>> deviation_counts([Deviation(name="a"), Deviation(name="a"), Deviation(name="b")])
    {'a': 2, 'b': 1}
    """
    return dict(Counter(e.name for e in events if isinstance(e, Deviation)))


# -- per-episode model wrapper -----------------------------------------------------------------


class EpisodeModel:
    """The shared model as one episode sees it: enforces the token cap, feeds the run meter.

    The call cap is the agent's own (``agent.max_calls``, :class:`harecap.agents.calls.ModelCalls`).

    It holds no connection of its own, so every episode still shares the underlying model's
    connection limit.
    """

    def __init__(
        self,
        model: ChatModel,
        *,
        meter: CallMeter | None = None,
        max_tokens: int | None = None,
    ) -> None:
        self.model = model
        self.meter = meter
        self.max_tokens = max_tokens
        self.calls = 0
        self.tokens = 0

    @property
    def name(self) -> str:
        return self.model.name

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        if self.max_tokens is not None and self.tokens >= self.max_tokens:
            raise BudgetExceeded(
                f"the episode used {self.tokens} tokens, over limits.max_tokens={self.max_tokens}",
                limit="max_tokens",
            )
        completion = self.model.complete(messages, context=context)
        self.calls += 1
        self.tokens += completion.usage.total_tokens
        if self.meter is not None:
            self.meter.add_call(completion.usage)
        return completion
