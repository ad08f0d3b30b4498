"""ReCAP's model calls: a plan prompt sent through the context, its reply parsed and recorded.

:class:`PlanCalls` is the part of ReCAP that talks to the model. An ask keeps its request and the
reply in the shared history and answers an unusable reply with the pack's error feedback; a
shadow call sends the same request on a copy and leaves the history alone. Both go through one
:class:`~harecap.agents.context.ChatContext` and one :class:`~harecap.agents.calls.ModelCalls`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import KW_ONLY, dataclass, field

from harecap.agents.calls import ModelCalls
from harecap.agents.config import RecapConfig
from harecap.agents.context import ChatContext
from harecap.agents.prompts import PromptPack
from harecap.agents.replies import PlanParseError, PlanReply, parse_plan_reply
from harecap.agents.tree import PlanNode
from harecap.core import Completion, Message
from harecap.errors import ReplyParseError
from harecap.trajectory import Deviation, Recorder


@dataclass(frozen=True, slots=True, kw_only=True)
class ShadowReply:
    """The model's reply to a shadow call: its plan (``None`` when it did not parse) and call id."""

    plan: PlanReply | None
    call_id: int


@dataclass(eq=False)
class PlanCalls:
    """Sends ReCAP's plan prompts and records each reply as an ``llm_call`` event.

    Args:
        calls: the episode's numbered, capped model calls.
        context: the shared history under the window and the token budget.
        pack: the prompt pack (error feedback; what the original does on a context refusal).
        config: the agent's settings (retry cap, server-refusal drop).
        recorder: takes the ``llm_call`` and ``deviation`` events.
    """

    calls: ModelCalls
    context: ChatContext
    _: KW_ONLY
    pack: PromptPack
    config: RecapConfig
    recorder: Recorder
    failures: int = field(default=0, init=False)
    """Unusable replies to the pending prompt so far (the agent clears it per prompt)."""
    last_call: int | None = field(default=None, init=False)
    """The call whose reply was last accepted."""
    _json_dropped: bool = field(default=False, init=False)

    def reset(self) -> None:
        """Start an episode: call ids from 0, JSON mode not yet refused."""
        self.calls.reset()
        self.last_call = None
        self._json_dropped = False

    def new_prompt(self) -> None:
        """A new prompt is pending: its replies are counted from 0."""
        self.failures = 0

    def ask(
        self, prompt: str, kind: str, node: PlanNode, *, down: bool, leaf: Sequence[str] | None
    ) -> PlanReply | None:
        """One call with the pending prompt; ``None`` when the reply must be asked again.

        ``kind`` is the prompt's kind; after an unusable reply the call is a ``retry``. ``leaf``:
        the valid actions when the prompt asks for a node's subtasks (a reply of one valid
        action is then a grounding call), else ``None``.

        Raises:
            ReplyParseError: past ``max_json_retries`` unusable replies to one prompt.
        """
        sent_kind = "retry" if self.failures else kind
        request = self.context.request(prompt, keep=True)
        completion, call_id, sent = self._complete(request, sent_kind, node)
        self.context.history = [*sent, Message("assistant", completion.text)]
        reply, error = _parse(completion.text)
        grounding = (
            reply is not None
            and leaf is not None
            and len(reply.subtasks) == 1
            and reply.subtasks[0] in leaf
        )
        self._record(call_id, sent_kind, node, sent, completion, reply, error, grounding, down)
        if error is not None:
            self._retry_after(error, kind)
            return None
        self.last_call = call_id
        return reply

    def shadow(self, prompt: str, node: PlanNode, *, down: bool) -> ShadowReply:
        """Ask the model the pending prompt on a copy of the history, and record its reply."""
        request = self.context.request(prompt, keep=False)
        completion, call_id, sent = self._complete(request, "shadow", node)
        reply, error = _parse(completion.text)
        self._record(call_id, "shadow", node, sent, completion, reply, error, False, down)
        return ShadowReply(plan=reply, call_id=call_id)

    def _retry_after(self, error: PlanParseError, kind: str) -> None:
        self.failures += 1
        if error.failure == "json":
            self.context.add(Message("user", self.pack.json_error()))
        else:
            self._deviation(
                "reply_schema",
                f"valid JSON but not a plan ({error}); the original accepts it unchecked",
            )
            self.context.add(Message("user", self.pack.schema_error(str(error))))
        cap = self.config.max_json_retries
        if cap is not None and self.failures > cap:
            self._deviation(
                "json_retry_cap", f"{self.failures} unusable replies to one prompt (cap {cap})"
            )
            raise ReplyParseError(
                f"{self.failures} replies in a row to one {kind} prompt were not "
                f"a valid plan (last: {error}); max_json_retries={cap}"
            )

    def _complete(
        self, messages: list[Message], kind: str, node: PlanNode
    ) -> tuple[Completion, int, list[Message]]:
        """Call the model; while the server refuses the request as too long, drop old messages.

        Returns the completion, its call id and the messages that were sent.
        """
        completion, call_id, sent = self.calls.complete_within(
            messages,
            kind,
            pinned=self.context.pinned,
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
        if self.pack.info.server_trim_drops_init:
            self._deviation(
                "server_context_keeps_init",
                f"dropped {dropped} old messages after a context refusal, "
                "keeping the initial prompt, which the original Robotouille code deletes",
            )

    def _record(
        self,
        call_id: int,
        kind: str,
        node: PlanNode,
        request: Sequence[Message],
        completion: Completion,
        reply: PlanReply | None,
        error: PlanParseError | None,
        grounding: bool,
        down: bool,
    ) -> None:
        parsed = None
        if reply is not None:
            parsed = {"think": reply.think, "subtasks": list(reply.subtasks)}
        self.calls.record_reply(
            completion,
            call_id,
            kind,
            request,
            parsed,
            None if error is None else str(error),
            grounding=grounding,
            node_id=node.id,
            depth=node.depth,
            down=down,
        )

    def _deviation(self, name: str, detail: str) -> None:
        self.recorder.record(Deviation(name=name, detail=detail))


def _parse(text: str) -> tuple[PlanReply | None, PlanParseError | None]:
    try:
        return parse_plan_reply(text), None
    except PlanParseError as e:
        return None, e
