"""ReCAP: the recursive planner of the official code, as one agent on the core Agent protocol.

The original is a generator that yields one action at a time. Here :meth:`RecapAgent.act` runs
model calls until the plan yields one action and returns it as an :class:`~harecap.core.Act`;
the runner steps the env and calls ``act`` again with the new observation. The decisions are
:class:`~harecap.agents.tree.PlanTree`'s; this class keeps the control flow and hands the rest to
its pieces: :class:`~harecap.agents.context.ChatContext` (the shared history, its window and
token budget), :class:`~harecap.agents.plan_calls.PlanCalls` (the model calls and their replies)
and :class:`~harecap.agents.reflexes.Reflexes` (leaf grounding, plan reflexes, shadow checks).
"""

from __future__ import annotations

from dataclasses import replace
from typing import assert_never

from harecap.agents.calls import ModelCalls
from harecap.agents.config import RecapConfig
from harecap.agents.context import ChatContext, approx_tokens
from harecap.agents.plan_calls import PlanCalls
from harecap.agents.prompts import Prompt, PromptPack
from harecap.agents.reflexes import Reflex, Reflexes
from harecap.agents.registry import EpisodeParts
from harecap.agents.replies import PlanReply, plan_json
from harecap.agents.tree import Ask, Descend, Execute, Outcome, PlanNode, PlanTree, Pop, Stop
from harecap.core import Act, Finish, Message, Observation, Task
from harecap.errors import HarecapError
from harecap.trajectory import Deviation, NodePop, NodePush


class RecapAgent:
    """ReCAP with an injected grounder.

    ``ExactGrounder`` gives ReCAP-Robotouille (the exact-name shortcut), ``NoGrounder`` gives
    ReCAP-ALFWorld, and a chain with a rule grounder gives HaReCAP. A ``planner`` adds plan
    reflexes: a new non-leaf node that no grounder answered may reuse a learned decomposition
    instead of its DOWN call.

    Args:
        config: the agent's settings.
        parts: the episode's parts. ``model``: each call gets a
            :class:`~harecap.core.CallContext` (with ``episode_id`` and ``sample_index``).
            ``grounder``: asked before every DOWN call whether the new child is an action
            already. ``planner``: asked next, when the grounder abstained and the child is
            neither the root nor at the depth limit, whether a learned decomposition replaces
            the DOWN call (``None``: never; ReCAP and the paper's HaReCAP). ``recorder``: takes
            the episode's ``llm_call``, ``node_*``, ``ground_*``, ``plan_*``, ``window_trim``
            and ``deviation`` events (the runner writes the others). ``demo``: the one-shot demo
            conversation, flattened into ONE pinned user message. ``count_tokens``: counts a
            request's prompt tokens for the token budget; by default a conservative character
            estimate (:func:`~harecap.agents.context.approx_tokens`).
    """

    def __init__(self, config: RecapConfig, parts: EpisodeParts) -> None:
        self.config = config
        self.recorder = recorder = parts.recorder
        self.pack = PromptPack(config.prompt_pack, extra_rules=config.extra_rules)
        self.demo_message = Message("user", self.pack.demo(parts.demo)) if parts.demo else None
        self.context = ChatContext(
            ctx_len=config.ctx_len,
            max_context_tokens=config.max_context_tokens,
            reserve=config.max_generation_tokens,
            count=parts.count_tokens or approx_tokens,
            recorder=recorder,
        )
        calls = ModelCalls(
            parts.model, recorder, config.max_calls, parts.episode_id, parts.sample_index
        )
        self.calls = PlanCalls(
            calls, self.context, pack=self.pack, config=config, recorder=recorder
        )
        self.reflexes = Reflexes(
            parts.grounder,
            parts.planner,
            pack=self.pack,
            recorder=recorder,
            max_depth=config.max_depth,
        )
        self._tree: PlanTree | None = None
        self._prompt = Prompt(kind="init", task="")
        self._prompt_text = ""
        self._iteration = 0
        self._reflex: Reflex | None = None
        self._finished: Finish | None = None

    @property
    def tree(self) -> PlanTree:
        """The episode's plan tree."""
        if self._tree is None:
            raise HarecapError("call reset(task, observation) before using the agent")
        return self._tree

    @property
    def history(self) -> list[Message]:
        """The shared chat history (the original's ``history``)."""
        return self.context.history

    @property
    def n_calls(self) -> int:
        """Model calls made in this episode."""
        return self.calls.calls.count

    def reset(self, task: Task, observation: Observation) -> None:
        """Start an episode: a root node for the goal and the INIT prompt."""
        goal = self.pack.info.root_task(task.goal, observation)
        self._tree = PlanTree(
            goal, max_depth=self.config.max_depth, root_fail=self.config.root_fail
        )
        self.context.reset(self.demo_message)
        self.calls.reset()
        self._iteration = 0
        self._reflex = None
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
            reflex, self._reflex = self._reflex, None
            reply = reflex.reply if reflex is not None else self._ask(observation)
            if reply is None:
                continue
            result = self._handle(tree.apply(reply, observation), observation, reflex)
            if result is not None:
                return result

    def _set_prompt(self, prompt: Prompt) -> None:
        self._prompt = prompt
        self._prompt_text = self.pack.render(prompt)
        self.calls.new_prompt()

    def _ask(self, observation: Observation) -> PlanReply | None:
        """One call with the pending prompt; ``None`` when the reply must be asked again.

        A reply of one valid action to a DOWN or INIT prompt is a grounding call.
        """
        kind = self._prompt.kind
        return self.calls.ask(
            self._prompt_text,
            kind,
            self.tree.current(),
            down=self.tree.down,
            leaf=observation.valid_actions if kind in ("down", "init") else None,
        )

    # -- tree outcomes ----------------------------------------------------------------------

    def _handle(
        self, outcome: Outcome, observation: Observation, reflex: Reflex | None = None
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
                # A child made by a reflex's synthetic reply comes from no model call.
                self.recorder.record(
                    NodePush(
                        node_id=child.id,
                        parent_id=None if child.parent is None else child.parent.id,
                        depth=child.depth,
                        task=child.task,
                        call_id=self.calls.last_call if reflex is None else None,
                    )
                )
                self._set_prompt(prompt)
                self._reflex_for(child, observation)
                return None
            case Execute(node=node, action=action):
                return self._execute(node, action, observation, reflex)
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
        self, node: PlanNode, action: str, observation: Observation, reflex: Reflex | None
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
        act = Act(action=action, node_id=node.id, node_task=node.task, depth=node.depth)
        if reflex is None:
            return replace(act, call_id=self.calls.last_call)
        if reflex.source is None:  # a decomposition descends (branch C), never executes
            raise HarecapError(f"a plan reflex's reply for {node.task!r} reached an action")
        return replace(act, source=reflex.source, rule_id=reflex.rule_id)

    # -- reflexes ---------------------------------------------------------------------------

    def _reflex_for(self, child: PlanNode, observation: Observation) -> None:
        """Ask the reflexes about a new child; queue their reply in place of its DOWN call.

        A shadow check asks the model too, on a copy of the history, before the synthetic turn.
        """
        reflex = self.reflexes.answer(child, observation)
        if reflex is None:
            return
        if reflex.shadow:
            shadow = self.calls.shadow(self._prompt_text, child, down=self.tree.down)
            self.reflexes.checked(child, reflex, shadow.plan, shadow.call_id)
        if self.config.synthetic_turn:
            turn = Message("assistant", plan_json(reflex.reply))
            self.context.add(Message("user", self._prompt_text), turn)
        else:
            what = "grounded" if reflex.source is not None else "planned"
            self._deviation(
                "no_synthetic_turn", f"{what} {child.task!r} without adding a synthetic turn"
            )
        self._reflex = reflex
