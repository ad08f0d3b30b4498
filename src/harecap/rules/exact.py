"""The grounders that need no library: ReCAP's exact-name shortcut, and none at all."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from harecap.core import GroundDecision, Grounder


class ExactGrounder:
    """ReCAP-Robotouille's shortcut: a subtask that is already a valid action is executed as is.

    >>> ExactGrounder().ground("Do nothing", ["Do nothing"]).action
    'Do nothing'
    >>> ExactGrounder().ground("do nothing", ["Do nothing"]).reason
    'not_a_valid_action'
    """

    name = "exact_shortcut"

    def ground(self, subtask: str, valid_actions: Sequence[str]) -> GroundDecision:
        if subtask in valid_actions:
            return GroundDecision(
                action=subtask, grounder=self.name, reason="fired", source="exact_shortcut"
            )
        return GroundDecision(action=None, grounder=self.name, reason="not_a_valid_action")


class NoGrounder:
    """Never grounds: every leaf costs a model call (ReCAP on ALFWorld)."""

    name = "none"

    def ground(self, subtask: str, valid_actions: Sequence[str]) -> GroundDecision:
        return GroundDecision(action=None, grounder=self.name, reason="disabled", silent=True)


class ChainGrounder:
    """Ask grounders in order; the first that fires wins. Abstains with the last reason.

    HaReCAP on Robotouille is ``ChainGrounder([ExactGrounder(), RuleGrounder(...)])``.
    """

    def __init__(self, grounders: Sequence[Grounder]) -> None:
        self.grounders = list(grounders)

    @property
    def name(self) -> str:
        return "+".join(g.name for g in self.grounders)

    def ground(self, subtask: str, valid_actions: Sequence[str]) -> GroundDecision:
        """The first decision that fires, else the last abstention.

        Every abstention of the chain is listed in ``details["abstained"]``; the chain is silent
        when all its grounders are.
        """
        abstained: list[dict[str, str]] = []
        decision = GroundDecision(action=None, grounder=self.name, reason="no_grounder")
        silent = bool(self.grounders)
        for grounder in self.grounders:
            decision = grounder.ground(subtask, valid_actions)
            if decision.fired:
                return decision
            abstained.append({"grounder": decision.grounder, "reason": decision.reason})
            silent = silent and decision.silent
        details = {**decision.details, "abstained": abstained}
        return replace(decision, details=details, silent=silent)
