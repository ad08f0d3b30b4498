"""ReAct: reasoning and one action per call, with the interaction history.

``history="full"`` (ALFWorld convention) sends every earlier observation and reply;
``history="last"`` (the Robotouille paper's setting) sends only the previous reply, with its
observation omitted. Thoughts come with every action instead of as separate ``think:`` steps, so
they never cost an env step (see ``docs/agents.md``).
"""

from __future__ import annotations

from harecap.agents.flat import FlatAgent
from harecap.core import Message, Observation


class ReactAgent(FlatAgent):
    """The ReAct baseline on the core Agent protocol.

    The step loop and its limits are :class:`~harecap.agents.flat.FlatAgent`'s.
    """

    def _start(self) -> None:
        self.history: list[Message] = []
        """Earlier steps: the observation shown and the reply that gave a valid action."""

    def _step_message(self, observation: Observation) -> Message:
        text = self.pack.template(
            "react_step", observation=self.pack.observation(observation), goal=self.goal
        )
        return Message("user", text)

    def _request(self, observation: Observation) -> list[Message]:
        current = self._step_message(observation)
        if self.config.kind == "react" and self.config.history == "last":
            if not self.history:
                return [current]
            previous = Message("user", self.pack.template("react_previous"))
            return [previous, self.history[-1], current]
        return [*self.history, current]

    def _commit(self, observation: Observation, reply: str, action: str) -> None:
        self.history += [self._step_message(observation), Message("assistant", reply)]

    def _dropped(self, n: int) -> None:
        if self.config.kind == "react" and self.config.history == "full":
            del self.history[: min(n, len(self.history))]
