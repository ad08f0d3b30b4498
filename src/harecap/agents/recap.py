"""ReCAP: the recursive planner of the official code, as one agent on the core Agent protocol.

The original is a generator that yields one action at a time. Here :meth:`RecapAgent.act` runs
model calls until the plan yields one action and returns it as an :class:`~harecap.core.Act`;
the runner steps the env and calls ``act`` again with the new observation. The decisions are
:class:`~harecap.agents.tree.PlanTree`'s; this class talks to the model, the grounder and the
recorder, and owns the shared chat history.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import assert_never

from harecap.agents.calls import ModelCalls
from harecap.agents.config import RecapConfig
from harecap.agents.context import (
    TokenCounter,
    approx_tokens,
    fit_tokens,
    trim_window,
)
from harecap.agents.prompts import Prompt, PromptPack
from harecap.agents.replies import PlanParseError, PlanReply, parse_plan_reply, plan_json
from harecap.agents.tree import Ask, Descend, Execute, Outcome, PlanNode, PlanTree, Pop, Stop
from harecap.core import (
    Act,
    ActionSource,
    ChatModel,
    Completion,
    Finish,
    GroundDecision,
    Grounder,
    Message,
    Observation,
    Planner,
    Task,
)
from harecap.errors import HarecapError, ReplyParseError
from harecap.trajectory import (
    Deviation,
    GroundAbstain,
    GroundFire,
    LLMCall,
    NodePop,
    NodePush,
    PlanAbstain,
    PlanReflex,
    Recorder,
    ShadowCheck,
    WindowTrim,
)

_ALFWORLD_TASK = re.compile(r"Your\stask\sis\sto:\s*([a-zA-Z\s]+)")


def root_task(goal: str, observation: Observation, env: str) -> str:
    """The root task ReCAP states: the goal, or in ALFWorld the task read from the observation.

    The original ALFWorld code matches ``Your task is to: <letters and spaces>``, which stops at
    the period that ends the task.

    >>> start = Observation(text="A room. Your task is to: put a mug in desk.")
    >>> root_task("g", start, "alfworld"), root_task("g", start, "robotouille")
    ('put a mug in desk', 'g')
    """
    if env != "alfworld":
        return goal
    found = _ALFWORLD_TASK.search(observation.text)
    return found.group(1).strip() if found else goal.strip().removesuffix(".")


@dataclass(frozen=True, slots=True)
class _Grounded:
    """A reflex's decision waiting to go through the tree as a synthetic reply.

    A grounder's action goes through branch A (``source`` says which grounder); a planner's
    decomposition (``source`` ``None``) goes through branch C and descends into its head.
    """

    reply: PlanReply
    source: ActionSource | None
    rule_id: str | None


class RecapAgent:
    """ReCAP with an injected grounder.

    ``ExactGrounder`` gives ReCAP-Robotouille (the exact-name shortcut), ``NoGrounder`` gives
    ReCAP-ALFWorld, and a chain with a rule grounder gives HaReCAP. A ``planner`` adds plan
    reflexes: a new non-leaf node that no grounder answered may reuse a learned decomposition
    instead of its DOWN call.

    Args:
        model: the chat model; each call gets a :class:`~harecap.core.CallContext`.
        grounder: asked before every DOWN call whether the new child is an action already.
        planner: asked next, when the grounder abstained and the child is neither the root nor
            at the depth limit, whether a learned decomposition replaces the DOWN call
            (``None``: never; ReCAP and the paper's HaReCAP).
        config: the agent's settings.
        recorder: takes the episode's ``llm_call``, ``node_*``, ``ground_*``, ``plan_*``,
            ``window_trim`` and ``deviation`` events (the runner writes the others).
        demo: the one-shot demo conversation; it is flattened into ONE pinned user message.
        count_tokens: counts a request's prompt tokens for the token budget; by default a
            conservative character estimate (:func:`~harecap.agents.context.approx_tokens`).
        episode_id: passed to the model in every call context.
        sample_index: passed to the model in every call context.
    """

    def __init__(
        self,
        model: ChatModel,
        grounder: Grounder,
        *,
        planner: Planner | None = None,
        config: RecapConfig,
        recorder: Recorder,
        demo: Sequence[Message] | None,
        count_tokens: TokenCounter | None = None,
        episode_id: str = "",
        sample_index: int = 0,
    ) -> None:
        self.grounder = grounder
        self.planner = planner
        self.config = config
        self.recorder = recorder
        self.calls = ModelCalls(model, recorder, config.max_calls, episode_id, sample_index)
        self.pack = PromptPack(config.prompt_pack, extra_rules=config.extra_rules)
        self.demo_message = Message("user", self.pack.demo(demo)) if demo else None
        self.count_tokens: TokenCounter = count_tokens or approx_tokens
        self._tree: PlanTree | None = None
        self.history: list[Message] = []
        """The shared chat history (the original's ``history``)."""
        self._pinned = 1
        self._prompt = Prompt(kind="init", task="")
        self._prompt_text = ""
        self._failures = 0
        self._iteration = 0
        self._last_call: int | None = None
        self._grounded: _Grounded | None = None
        self._finished: Finish | None = None
        self._json_dropped = False

    @property
    def tree(self) -> PlanTree:
        """The episode's plan tree."""
        if self._tree is None:
            raise HarecapError("call reset(task, observation) before using the agent")
        return self._tree

    @property
    def n_calls(self) -> int:
        """Model calls made in this episode."""
        return self.calls.count

    def reset(self, task: Task, observation: Observation) -> None:
        """Start an episode: a root node for the goal and the INIT prompt."""
        goal = root_task(task.goal, observation, self.pack.info.env)
        self._tree = PlanTree(
            goal, max_depth=self.config.max_depth, root_fail=self.config.root_fail
        )
        self.history = [self.demo_message] if self.demo_message else []
        self._pinned = len(self.history) + 1
        self.calls.reset()
        self._iteration = 0
        self._json_dropped = False
        self._last_call = None
        self._grounded = None
        self._finished = None
        root = self._tree.root
        self.recorder.record(NodePush(node_id=root.id, parent_id=None, depth=0, task=root.task))
        self._set_prompt(self._tree.initial_prompt(observation))

    def act(self, observation: Observation) -> Act | Finish:
        """Run the plan until it yields one action (or the agent ends)."""
        tree = self.tree
        if self._finished is not None:
            return self._finished
        if tree.pending is not None:
            result = self._handle(tree.executed(observation), observation)
            if result is not None:
                return result
        while True:
            self._iteration += 1
            every = self.config.rule_reminder_every
            if self.pack.info.rule_reminder and every and self._iteration % every == 0:
                self._prompt_text = f"{self.pack.rule_reminder()}\n\n{self._prompt_text}"
            grounded, self._grounded = self._grounded, None
            reply = grounded.reply if grounded is not None else self._ask(observation)
            if reply is None:
                continue
            result = self._handle(tree.apply(reply, observation), observation, grounded)
            if result is not None:
                return result

    # -- prompts and model calls ------------------------------------------------------------

    def _set_prompt(self, prompt: Prompt) -> None:
        self._prompt = prompt
        self._prompt_text = self.pack.render(prompt)
        self._failures = 0

    def _ask(self, observation: Observation) -> PlanReply | None:
        """One call with the pending prompt; ``None`` when the reply must be asked again."""
        node = self.tree.current()
        kind = "retry" if self._failures else self._prompt.kind
        trimmed = trim_window(self.history, ctx_len=self.config.ctx_len, pinned=self._pinned)
        if trimmed.dropped:
            self.history = trimmed.messages
            self.recorder.record(
                WindowTrim(
                    reason="ctx_len", n_dropped=trimmed.dropped, n_messages=len(self.history) + 1
                )
            )
        self.history.append(Message("user", self._prompt_text))
        self._fit_budget()
        completion, call_id, self.history = self._complete_within(self.history, kind, node)
        self.history.append(Message("assistant", completion.text))
        try:
            reply: PlanReply | None = parse_plan_reply(completion.text)
            error: PlanParseError | None = None
        except PlanParseError as e:
            reply, error = None, e
        grounding = (
            reply is not None
            and self._prompt.kind in ("down", "init")
            and len(reply.subtasks) == 1
            and reply.subtasks[0] in observation.valid_actions
        )
        self._record_call(
            call_id, kind, node, self.history[:-1], completion, reply, error, grounding
        )
        if error is not None:
            self._retry_after(error)
            return None
        self._last_call = call_id
        return reply

    def _retry_after(self, error: PlanParseError) -> None:
        self._failures += 1
        if error.failure == "json":
            self.history.append(Message("user", self.pack.json_error()))
        else:
            self._deviation(
                "reply_schema",
                f"valid JSON but not a plan ({error}); the original accepts it unchecked",
            )
            self.history.append(Message("user", self.pack.schema_error(str(error))))
        cap = self.config.max_json_retries
        if cap is not None and self._failures > cap:
            self._deviation(
                "json_retry_cap", f"{self._failures} unusable replies to one prompt (cap {cap})"
            )
            raise ReplyParseError(
                f"{self._failures} replies in a row to one {self._prompt.kind} prompt were not "
                f"a valid plan (last: {error}); max_json_retries={cap}"
            )

    def _fit_budget(self) -> None:
        if self.config.max_context_tokens is None:
            return
        fitted = fit_tokens(
            self.history,
            pinned=self._pinned,
            max_context_tokens=self.config.max_context_tokens,
            reserve=self.config.max_generation_tokens,
            count=self.count_tokens,
        )
        if fitted.dropped:
            self.history = fitted.messages
            self.recorder.record(
                WindowTrim(
                    reason="token_budget", n_dropped=fitted.dropped, n_messages=len(self.history)
                )
            )
            self._deviation(
                "token_budget_trim",
                f"dropped {fitted.dropped} oldest unpinned messages to fit "
                f"max_context_tokens={self.config.max_context_tokens}",
            )

    def _complete_within(
        self, messages: list[Message], kind: str, node: PlanNode
    ) -> tuple[Completion, int, list[Message]]:
        """Call the model; while the server refuses the request as too long, drop old messages.

        Returns the completion, its call id and the messages that were sent.
        """
        completion, call_id, sent = self.calls.complete_within(
            messages,
            kind,
            pinned=self._pinned,
            drop=self.config.server_context_drop,
            on_trim=self._server_trimmed,
            node_id=node.id,
            depth=node.depth,
        )
        if completion.json_mode_dropped and not self._json_dropped:
            self._json_dropped = True
            self._deviation(
                "json_mode_refused",
                "the server rejected response_format json_object; calls go without JSON "
                "mode, which the original always requests",
            )
        return completion, call_id, sent

    def _server_trimmed(self, dropped: int) -> None:
        if self.pack.info.env == "robotouille":
            self._deviation(
                "server_context_keeps_init",
                f"dropped {dropped} old messages after a context refusal, "
                "keeping the initial prompt, which the original Robotouille code deletes",
            )

    def _record_call(
        self,
        call_id: int,
        kind: str,
        node: PlanNode,
        request: Sequence[Message],
        completion: Completion,
        reply: PlanReply | None,
        error: PlanParseError | None,
        grounding: bool,
    ) -> None:
        parsed = None
        if reply is not None:
            parsed = {"think": reply.think, "subtasks": list(reply.subtasks)}
        self.recorder.record(
            LLMCall.of(
                completion,
                call_id=call_id,
                prompt_kind=kind,
                messages=self.recorder.message_refs(request),
                parsed=parsed,
                parse_error=None if error is None else str(error),
                grounding=grounding,
                node_id=node.id,
                depth=node.depth,
                down=self.tree.down,
            )
        )

    # -- tree outcomes ----------------------------------------------------------------------

    def _handle(
        self, outcome: Outcome, observation: Observation, grounded: _Grounded | None = None
    ) -> Act | Finish | None:
        """Record what the tree decided and act on it; an action or a finish ends ``act``."""
        match outcome:
            case Ask(prompt=prompt, pop=pop, root_fail=root_fail):
                self._pop(pop)
                if root_fail and self.pack.info.original_root_fail == "crash":
                    self._deviation(
                        "root_fail_target_root",
                        "the root's grounding failed; the FAIL prompt goes to the root itself "
                        "where the original ALFWorld code crashes",
                    )
                self._set_prompt(prompt)
                return None
            case Descend(child=child, prompt=prompt):
                # A child made by a plan reflex's synthetic reply comes from no model call.
                self.recorder.record(
                    NodePush(
                        node_id=child.id,
                        parent_id=None if child.parent is None else child.parent.id,
                        depth=child.depth,
                        task=child.task,
                        call_id=self._last_call if grounded is None else None,
                    )
                )
                self._set_prompt(prompt)
                self._ground(child, observation)
                return None
            case Execute(node=node, action=action):
                return self._execute(node, action, observation, grounded)
            case Stop(reason=reason, pop=pop, root_fail=root_fail):
                self._pop(pop)
                if root_fail:
                    original = self.pack.info.original_root_fail
                    self._deviation(
                        "root_fail_finish",
                        "the root's grounding failed and the agent ends; the original "
                        + ("crashes here" if original == "crash" else "asks the root again"),
                    )
                self._finished = Finish(reason)
                return self._finished
            case _:
                assert_never(outcome)

    def _deviation(self, name: str, detail: str) -> None:
        self.recorder.record(Deviation(name=name, detail=detail))

    def _pop(self, pop: Pop | None) -> None:
        if pop is not None:
            self.recorder.record(NodePop(node_id=pop.node.id, reason=pop.reason))

    def _execute(
        self, node: PlanNode, action: str, observation: Observation, grounded: _Grounded | None
    ) -> Act:
        first = next((a for a in observation.valid_actions if a in action), action)
        if first != action:
            if self.config.action_match == "first_substring":
                action = first
            elif self.pack.info.substring_driver:
                self._deviation(
                    "exact_action_match",
                    f"executing {action!r}; the original driver would execute {first!r}, "
                    "the first valid action contained in it",
                )
        source: ActionSource = "llm"
        if grounded is not None:
            if grounded.source is None:  # a decomposition descends (branch C), never executes
                raise HarecapError(f"a plan reflex's reply for {node.task!r} reached an action")
            source = grounded.source
        return Act(
            action=action,
            source=source,
            node_id=node.id,
            node_task=node.task,
            depth=node.depth,
            call_id=self._last_call if grounded is None else None,
            rule_id=None if grounded is None else grounded.rule_id,
        )

    # -- grounding --------------------------------------------------------------------------

    def _ground(self, child: PlanNode, observation: Observation) -> None:
        """Ask the grounder about a new child before its DOWN call (spec section 3).

        When it abstains, the planner (if any) may reuse a decomposition instead.
        """
        decision = self.grounder.ground(child.task, observation.valid_actions)
        if decision.action is None:
            if self.grounder.name != "none":
                self.recorder.record(
                    GroundAbstain(
                        node_id=child.id,
                        task=child.task,
                        grounder=decision.grounder,
                        reason=decision.reason,
                        details=dict(decision.details),
                    )
                )
            self._plan(child, observation)
            return
        if decision.action not in observation.valid_actions:
            raise HarecapError(
                f"grounder {decision.grounder!r} chose {decision.action!r} for {child.task!r}, "
                "which is not a valid action; a grounder must return a member of the valid actions"
            )
        self.recorder.record(
            GroundFire(
                node_id=child.id,
                task=child.task,
                grounder=decision.grounder,
                action=decision.action,
                rule_id=decision.rule_id,
                score=decision.score,
                details=dict(decision.details),
            )
        )
        if decision.details.get("shadow"):
            self._shadow(child, decision, observation)
        reply = PlanReply(
            think=self.pack.synthetic_think(child.task, decision.action),
            subtasks=(decision.action,),
        )
        source: ActionSource = "exact_shortcut" if decision.grounder == "exact_shortcut" else "rule"
        self._synthetic(child, _Grounded(reply=reply, source=source, rule_id=decision.rule_id))

    def _plan(self, child: PlanNode, observation: Observation) -> None:
        """Ask the planner whether a learned decomposition replaces the child's DOWN call.

        Not at the root (its INIT call states the plan) and not at the depth limit (a node there
        is a leaf).
        """
        tree = self.tree
        at_limit = tree.max_depth is not None and child.depth >= tree.max_depth
        if self.planner is None or child.parent is None or at_limit:
            return
        decision = self.planner.plan(child.task, observation)
        if not decision.fired:
            self.recorder.record(
                PlanAbstain(
                    node_id=child.id,
                    task=child.task,
                    planner=decision.planner,
                    reason=decision.reason,
                    details=dict(decision.details),
                )
            )
            return
        if len(decision.subtasks) < 2 or not all(s.strip() for s in decision.subtasks):
            raise HarecapError(
                f"planner {decision.planner!r} gave {list(decision.subtasks)!r} for "
                f"{child.task!r}; a reused decomposition needs two or more non-empty subtasks "
                "(one would be read as a grounding attempt)"
            )
        self.recorder.record(
            PlanReflex(
                node_id=child.id,
                task=child.task,
                planner=decision.planner,
                subtasks=list(decision.subtasks),
                rule_id=decision.rule_id,
                support=decision.support,
                details=dict(decision.details),
            )
        )
        reply = PlanReply(
            think=self.pack.synthetic_plan_think(child.task, decision.subtasks),
            subtasks=tuple(decision.subtasks),
        )
        self._synthetic(child, _Grounded(reply=reply, source=None, rule_id=decision.rule_id))

    def _synthetic(self, child: PlanNode, grounded: _Grounded) -> None:
        """Queue a reflex's reply in place of the child's DOWN call, with its synthetic turn."""
        if self.config.synthetic_turn:
            self.history += [
                Message("user", self._prompt_text),
                Message("assistant", plan_json(grounded.reply)),
            ]
        else:
            what = "grounded" if grounded.source is not None else "planned"
            self._deviation(
                "no_synthetic_turn", f"{what} {child.task!r} without adding a synthetic turn"
            )
        self._grounded = grounded

    def _shadow(self, child: PlanNode, decision: GroundDecision, observation: Observation) -> None:
        """Shadow mode: ask the model too, on a copy of the history, and compare."""
        messages = trim_window(self.history, ctx_len=self.config.ctx_len, pinned=self._pinned)
        request = [*messages.messages, Message("user", self._prompt_text)]
        if self.config.max_context_tokens is not None:
            request = fit_tokens(
                request,
                pinned=self._pinned,
                max_context_tokens=self.config.max_context_tokens,
                reserve=self.config.max_generation_tokens,
                count=self.count_tokens,
            ).messages
        completion, call_id, request = self._complete_within(request, "shadow", child)
        try:
            reply: PlanReply | None = parse_plan_reply(completion.text)
            error: PlanParseError | None = None
        except PlanParseError as e:
            reply, error = None, e
        self._record_call(call_id, "shadow", child, request, completion, reply, error, False)
        model_action = reply.subtasks[0] if reply and len(reply.subtasks) == 1 else None
        rule_action = decision.action or ""
        self.recorder.record(
            ShadowCheck(
                node_id=child.id,
                task=child.task,
                rule_id=decision.rule_id,
                rule_action=rule_action,
                model_action=model_action,
                agree=model_action == rule_action,
                call_id=call_id,
            )
        )
