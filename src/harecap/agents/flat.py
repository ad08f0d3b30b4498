"""What the flat baselines (ReAct, CoT) share: one call per step, error feedback, strikes.

Each step the agent sends one request and reads a ``Reasoning: ... / Action: ...`` reply. An
action that is not exactly a valid one (or a reply with no ``Action:`` line) is answered with
``Error Feedback: ...`` and the model is asked again, without an env step, up to
``max_tries_per_step`` times; a step that runs out of tries is a strike, and after
``max_strikes`` strikes the agent gives up with :class:`~harecap.errors.InvalidActionError`
(the episode ends with ``invalid_action``; the Robotouille paper's ReAct conventions). An
ALFWorld-style ``think: ...`` reply is answered with ``OK.`` and costs one try instead of one env
step. The subclasses decide what the request holds.

The system message (rules, demo, goal) is pinned: the token budget and a server's context-length
refusal drop the oldest messages after it, as for ReCAP (:meth:`ModelCalls.complete_within`).
"""

from __future__ import annotations

from collections.abc import Sequence

from harecap.agents.calls import ModelCalls
from harecap.agents.config import CotConfig, ReactConfig
from harecap.agents.context import TokenCounter, approx_tokens, fit_tokens
from harecap.agents.prompts import PromptPack
from harecap.agents.registry import EpisodeParts
from harecap.agents.replies import StepReply, parse_step_reply
from harecap.core import Act, Completion, Finish, Message, Observation, Task
from harecap.errors import InvalidActionError
from harecap.trajectory import WindowTrim

MODEL_FINISHED = "agent_finished"
"""Finish reason: the model answered ``Action: Finish``."""


class FlatAgent:
    """The step loop of the flat baselines; subclasses build the request of each try."""

    def __init__(self, config: ReactConfig | CotConfig, parts: EpisodeParts) -> None:
        """``parts``' grounder and planner are not used: every step is a model call."""
        self.config = config
        self.recorder = parts.recorder
        self.calls = ModelCalls(
            parts.model, parts.recorder, config.max_calls, parts.episode_id, parts.sample_index
        )
        self.pack = PromptPack(config.prompt_pack, extra_rules=config.extra_rules)
        self.demo = list(parts.demo or [])
        self.count_tokens: TokenCounter = parts.count_tokens or approx_tokens
        self.goal = ""
        self.system = Message("system", "")
        self._strikes = 0
        self._finished: Finish | None = None

    @property
    def n_calls(self) -> int:
        """Model calls made in this episode."""
        return self.calls.count

    def reset(self, task: Task, observation: Observation) -> None:
        """Start an episode: the system message states the rules, the format and the goal."""
        self.goal = task.goal
        self.system = Message(
            "system", self.pack.template("flat_system", goal=task.goal, demo=self.demo)
        )
        self.calls.reset()
        self._strikes = 0
        self._finished = None
        self._start()

    def act(self, observation: Observation) -> Act | Finish:
        """Ask until the model gives a valid action (or gives up)."""
        if self._finished is not None:
            return self._finished
        tries: list[Message] = []
        while True:
            request = self._fit([self.system, *self._request(observation), *tries])
            kind = "retry" if tries else "step"
            completion, call_id, request = self.calls.complete_within(
                request,
                kind,
                pinned=1,
                drop=self.config.server_context_drop,
                on_trim=self._dropped,
            )
            reply = parse_step_reply(completion.text)
            self._record(call_id, kind, request, completion, reply)
            if reply.action == "Finish":
                self._finished = Finish(MODEL_FINISHED)
                return self._finished
            if reply.action is not None and reply.action in observation.valid_actions:
                self._commit(observation, completion.text, reply.action)
                return Act(action=reply.action, source="llm", call_id=call_id)
            tries += [Message("assistant", completion.text), self._feedback(reply)]
            if len(tries) // 2 >= self.config.max_tries_per_step:
                self._strikes += 1
                tries = []
                if self._strikes >= self.config.max_strikes:
                    raise InvalidActionError(self._gave_up(completion.text))

    def _gave_up(self, last_reply: str) -> str:
        tries, strikes = self.config.max_tries_per_step, self.config.max_strikes
        excerpt = last_reply if len(last_reply) <= 200 else last_reply[:200] + "..."
        return (
            f"{strikes} steps ran out of their {tries} tries without a valid action "
            f"(max_strikes={strikes}, max_tries_per_step={tries}); last reply: {excerpt!r}"
        )

    def _feedback(self, reply: StepReply) -> Message:
        if reply.thought_only and self.pack.info.thought_feedback:
            return Message("user", self.pack.template("thought_ok"))
        return Message("user", self.pack.template("step_error", action=reply.action))

    # -- what the subclasses provide --------------------------------------------------------

    def _start(self) -> None:
        """Clear the per-episode memory."""

    def _request(self, observation: Observation) -> list[Message]:
        """The messages after the system message for a new step."""
        raise NotImplementedError

    def _commit(self, observation: Observation, reply: str, action: str) -> None:
        """Remember a step that produced a valid action."""

    # -- calls ------------------------------------------------------------------------------

    def _fit(self, request: list[Message]) -> list[Message]:
        if self.config.max_context_tokens is None:
            return request
        fitted = fit_tokens(
            request,
            pinned=1,
            max_context_tokens=self.config.max_context_tokens,
            reserve=self.config.max_generation_tokens,
            count=self.count_tokens,
        )
        if fitted.dropped:
            self._dropped(fitted.dropped)
            self.recorder.record(
                WindowTrim(
                    reason="token_budget", n_dropped=fitted.dropped, n_messages=len(fitted.messages)
                )
            )
        return fitted.messages

    def _dropped(self, n: int) -> None:
        """The oldest ``n`` messages after the system message were dropped (budget or refusal)."""

    def _record(
        self,
        call_id: int,
        kind: str,
        request: Sequence[Message],
        completion: Completion,
        reply: StepReply,
    ) -> None:
        parse_error = None
        if reply.action is None and not reply.thought_only:
            parse_error = 'no line starts with "Action:"'
        parsed = {"reasoning": reply.reasoning, "action": reply.action}
        self.calls.record_reply(completion, call_id, kind, request, parsed, parse_error)
