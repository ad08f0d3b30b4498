"""ReCAP's reflexes: a new node answered without its DOWN call.

Before a new node's DOWN call, :class:`Reflexes` asks the grounder whether the node is an action
already (a leaf reflex: the exact-name shortcut or a learned rule), then, when it abstained, the
planner whether a learned decomposition replaces the call (a plan reflex). It records each
answer (``ground_fire``/``ground_abstain``, ``plan_reflex``/``plan_abstain``) and, for a firing
the grounder marked for a shadow check, the model's verdict (``shadow_check``). Its answer is a
:class:`Reflex`: the synthetic reply that goes through the plan tree instead of the model's.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass

from harecap.agents.prompts import PromptPack
from harecap.agents.replies import PlanReply
from harecap.agents.tree import PlanNode
from harecap.core import ActionSource, GroundDecision, Grounder, Observation, Planner
from harecap.errors import HarecapError
from harecap.trajectory import (
    GroundAbstain,
    GroundFire,
    PlanAbstain,
    PlanReflex,
    Recorder,
    ShadowCheck,
)


@dataclass(frozen=True, slots=True, kw_only=True)
class Reflex:
    """A reflex's decision waiting to go through the tree as a synthetic reply.

    A leaf reflex's one action goes through branch A and is executed with ``source``; a plan
    reflex's decomposition (``source`` ``None``) goes through branch C and descends into its head.
    """

    reply: PlanReply
    source: ActionSource | None
    """Where the action comes from; ``None`` for a decomposition, which is never executed."""
    rule_id: str | None
    shadow: bool = False
    """The model is asked too, on a copy of the history, and its answer compared."""

    @property
    def action(self) -> str:
        """The leaf reflex's action (the reply's only subtask)."""
        return self.reply.subtasks[0]


@dataclass(eq=False)
class Reflexes:
    """Leaf grounding, plan reflexes and shadow checks, with their events.

    Args:
        grounder: asked first whether the new node is an action already.
        planner: asked next, when the grounder abstained and the node is neither the root nor
            at the depth limit (``None``: never).
        pack: the prompt pack that words the synthetic replies.
        recorder: takes the ``ground_*``, ``plan_*`` and ``shadow_check`` events.
        max_depth: the tree's depth limit (a node there is a leaf, never planned).
    """

    grounder: Grounder
    planner: Planner | None
    _: KW_ONLY
    pack: PromptPack
    recorder: Recorder
    max_depth: int | None

    def answer(self, child: PlanNode, observation: Observation) -> Reflex | None:
        """A reflex for a new node before its DOWN call (spec section 3), or ``None``."""
        decision = self.grounder.ground(child.task, observation.valid_actions)
        if decision.action is None:
            if not decision.silent:
                self.recorder.record(
                    GroundAbstain(
                        node_id=child.id,
                        task=child.task,
                        grounder=decision.grounder,
                        reason=decision.reason,
                        details=dict(decision.details),
                    )
                )
            return self._plan(child, observation)
        if decision.action not in observation.valid_actions:
            raise HarecapError(
                f"grounder {decision.grounder!r} chose {decision.action!r} for {child.task!r}, "
                "which is not a valid action; a grounder must return a member of the valid actions"
            )
        self._fired(child, decision, decision.action)
        reply = PlanReply(
            think=self.pack.synthetic_think(child.task, decision.action),
            subtasks=(decision.action,),
        )
        return Reflex(
            reply=reply, source=decision.source, rule_id=decision.rule_id, shadow=decision.shadow
        )

    def checked(
        self, child: PlanNode, reflex: Reflex, model: PlanReply | None, call_id: int
    ) -> None:
        """Record a shadow check: the model's reply ``model`` to the prompt the reflex answered."""
        model_action = model.subtasks[0] if model and len(model.subtasks) == 1 else None
        self.recorder.record(
            ShadowCheck(
                node_id=child.id,
                task=child.task,
                rule_id=reflex.rule_id,
                rule_action=reflex.action,
                model_action=model_action,
                agree=model_action == reflex.action,
                call_id=call_id,
            )
        )

    def _fired(self, child: PlanNode, decision: GroundDecision, action: str) -> None:
        self.recorder.record(
            GroundFire(
                node_id=child.id,
                task=child.task,
                grounder=decision.grounder,
                action=action,
                rule_id=decision.rule_id,
                score=decision.score,
                details=dict(decision.details),
            )
        )

    def _plan(self, child: PlanNode, observation: Observation) -> Reflex | None:
        """Ask the planner whether a learned decomposition replaces the child's DOWN call.

        Not at the root (its INIT call states the plan) and not at the depth limit (a node there
        is a leaf).
        """
        at_limit = self.max_depth is not None and child.depth >= self.max_depth
        if self.planner is None or child.parent is None or at_limit:
            return None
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
            return None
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
        return Reflex(reply=reply, source=None, rule_id=decision.rule_id)
