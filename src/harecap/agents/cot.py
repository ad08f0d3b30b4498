"""Chain of thought: each step, reason about the goal and the state, then give one action.

The request holds the rules, the goal, the actions taken so far and the current observation; no
earlier reasoning and no earlier observations, and no recursion.
"""

from __future__ import annotations

from harecap.agents.flat import FlatAgent
from harecap.core import Message, Observation


class CotAgent(FlatAgent):
    """The CoT baseline on the core Agent protocol.

    The step loop and its limits are :class:`~harecap.agents.flat.FlatAgent`'s.
    """

    def _start(self) -> None:
        self.actions: list[str] = []
        """The actions executed so far, in order."""

    def _request(self, observation: Observation) -> list[Message]:
        text = self.pack.template(
            "cot_step",
            actions=self.actions,
            observation=self.pack.observation(observation),
            goal=self.goal,
        )
        return [Message("user", text)]

    def _commit(self, observation: Observation, reply: str, action: str) -> None:
        self.actions.append(action)
