"""One episode for the viewer: its summary row, plan tree, calls and step timeline.

Pure functions over the events of a :class:`~harecap.view.load.Trace`. Every number is
computed from the events (``llm_call`` and ``action``), as the report does, so a page and the
report agree, and unfinished episodes still show what they did.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any

from harecap.report.episodes import label_of
from harecap.trajectory import (
    Action,
    Deviation,
    EpisodeEnd,
    EpisodeStart,
    Event,
    GroundAbstain,
    GroundFire,
    LLMCall,
    MessageRecord,
    NodePop,
    NodePush,
    PlanAbstain,
    PlanReflex,
    ShadowCheck,
    WindowTrim,
    totals,
)
from harecap.view.load import Other, Trace, ViewEvent

TEXT_LIMIT = 4000
"""Longest reply, observation or field text a page carries (longer ones are cut, marked)."""


def clip(text: str, limit: int = TEXT_LIMIT) -> str:
    """Cut ``text`` to ``limit`` characters, saying how much was left out.

    >>> clip("abcdef", 3)
    'abc… [3 more characters]'
    """
    if len(text) <= limit:
        return text
    return f"{text[:limit]}… [{len(text) - limit} more characters]"


@dataclass(slots=True)
class Grounding:
    """How a leaf's action was chosen."""

    source: str
    """``model`` (a leaf call), ``exact_shortcut``, ``rule``, another grounder's name, or
    ``none`` (the leaf ran no action: see the node's ``pop``)."""
    action: str | None = None
    rule_id: str | None = None
    score: float | None = None
    call_id: int | None = None
    """The model call that chose the action (source ``model``)."""
    abstained: list[str] = field(default_factory=list)
    """``grounder: reason`` for every grounder that declined this node first."""


@dataclass(slots=True)
class PlanUse:
    """A plan reflex at a non-leaf node: the learned decomposition reused for its DOWN call."""

    planner: str
    subtasks: list[str]
    rule_id: str | None = None
    support: int | None = None


@dataclass(slots=True)
class Note:
    """An event shown as it is: window trims, deviations, shadow checks, unknown kinds."""

    kind: str
    text: str
    node: str | None = None


@dataclass(slots=True)
class PlanNode:
    """One node of the plan tree with what it cost."""

    id: str
    parent: str | None
    depth: int
    task: str
    created_by: int | None
    """The call whose reply created the node."""
    children: list[str] = field(default_factory=list)
    calls: list[int] = field(default_factory=list)
    """Calls made at this node (its own, not its children's)."""
    tokens: int = 0
    """Prompt plus completion tokens of those calls."""
    subtree_calls: int = 0
    subtree_tokens: int = 0
    steps: list[int] = field(default_factory=list)
    """Step indices (``t``) of the actions it ran."""
    pop: str | None = None
    """Why control left it (``executed``, ``declared_done``, ...); ``None``: still open."""
    grounding: Grounding | None = None
    """Set for leaves and for nodes a grounder looked at."""
    plan: PlanUse | None = None
    """Set when a plan reflex gave this node its subtasks (no DOWN call)."""
    plan_declined: str | None = None
    """``planner: reason`` when plan reflexes were asked about this node and declined."""
    notes: list[Note] = field(default_factory=list)


def note_text(data: dict[str, Any], *, skip: tuple[str, ...] = ()) -> str:
    """``key=value`` pairs of an event's fields, for events shown generically.

    >>> note_text({"v": 1, "ts": 2.0, "kind": "x", "reason": "ctx_len", "n_dropped": 3})
    'reason=ctx_len n_dropped=3'
    """
    parts = []
    for key, value in data.items():
        if key in ("v", "ts", "kind", *skip):
            continue
        shown = value if isinstance(value, str) else json.dumps(value, default=str)
        parts.append(f"{key}={clip(shown, 300)}")
    return " ".join(parts)


STRUCTURAL = (EpisodeStart, MessageRecord, LLMCall, NodePush, NodePop, GroundFire, GroundAbstain,
              PlanReflex, PlanAbstain, Action, EpisodeEnd)  # fmt: skip
"""Events the tree, the calls and the steps are made of; every other event is shown as a note."""


def _note(event: ViewEvent) -> Note | None:
    if isinstance(event, Other):
        return Note(event.kind, note_text(event.data, skip=("node_id", "messages")), event.node_id)
    if isinstance(event, STRUCTURAL):
        return None
    if isinstance(event, ShadowCheck):
        agree = "agree" if event.agree else "DISAGREE"
        text = (
            f"rule {event.rule_id} {agree}: rule {event.rule_action!r}, "
            f"model {event.model_action!r} (call {event.call_id})"
        )
        return Note(event.kind, text, event.node_id)
    data = event.model_dump()
    node = data.get("node_id")
    text = note_text(data, skip=("node_id", "messages"))
    return Note(data.get("kind", "?"), text, node if isinstance(node, str) else None)


def _abstentions(event: GroundAbstain) -> list[str]:
    inner = event.details.get("abstained")
    if isinstance(inner, list) and inner:
        pairs = [a for a in inner if isinstance(a, dict)]
        return [f"{a.get('grounder', '?')}: {a.get('reason', '?')}" for a in pairs]
    return [f"{event.grounder}: {event.reason}"]


def plan_tree(events: list[ViewEvent]) -> list[PlanNode]:
    """The plan nodes in the order they were created, each with its calls and grounding."""
    nodes: dict[str, PlanNode] = {}
    fires: dict[str, GroundFire] = {}
    actions: dict[str, Action] = {}
    for event in events:
        if isinstance(event, NodePush):
            nodes[event.node_id] = PlanNode(
                event.node_id, event.parent_id, event.depth, event.task, event.call_id
            )
            if event.parent_id in nodes:
                nodes[event.parent_id].children.append(event.node_id)
            continue
        node = nodes.get(getattr(event, "node_id", None) or "")
        if node is not None:
            _attach(node, event, fires, actions)
    for node in nodes.values():
        if node.children and node.grounding is None:
            continue
        node.grounding = _grounding(node, fires.get(node.id), actions.get(node.id))
    for node in reversed(list(nodes.values())):
        node.subtree_calls += len(node.calls)
        node.subtree_tokens += node.tokens
        if node.parent in nodes:
            nodes[node.parent].subtree_calls += node.subtree_calls
            nodes[node.parent].subtree_tokens += node.subtree_tokens
    return list(nodes.values())


def _attach(node: PlanNode, event: ViewEvent, fires: dict[str, GroundFire],
            actions: dict[str, Action]) -> None:  # fmt: skip
    if isinstance(event, LLMCall):
        node.calls.append(event.call_id)
        node.tokens += event.usage.total_tokens
    elif isinstance(event, NodePop):
        node.pop = event.reason
    elif isinstance(event, GroundFire):
        fires[node.id] = event
    elif isinstance(event, GroundAbstain):
        node.grounding = node.grounding or Grounding("none")
        node.grounding.abstained.extend(
            a for a in _abstentions(event) if a not in node.grounding.abstained
        )
    elif isinstance(event, PlanReflex):
        node.plan = PlanUse(event.planner, list(event.subtasks), event.rule_id, event.support)
    elif isinstance(event, PlanAbstain):
        node.plan_declined = f"{event.planner}: {event.reason}"
    elif isinstance(event, Action):
        node.steps.append(event.t)
        actions[node.id] = event
    elif (note := _note(event)) is not None:
        node.notes.append(note)


def _grounding(node: PlanNode, fire: GroundFire | None, action: Action | None) -> Grounding:
    abstained = node.grounding.abstained if node.grounding else []
    if fire is not None:
        source = "rule" if fire.rule_id else fire.grounder
        return Grounding(source, fire.action, fire.rule_id, fire.score, abstained=abstained)
    if action is not None:
        source = "model" if action.source == "llm" else action.source
        return Grounding(source, action.action, action.rule_id, call_id=action.call_id,
                         abstained=abstained)  # fmt: skip
    return Grounding("none", abstained=abstained)


def call_row(call: LLMCall) -> dict[str, Any]:
    """What a page shows of one call."""
    parsed = call.parsed or {}
    subtasks = parsed.get("subtasks")
    return {
        "id": call.call_id,
        "node": call.node_id,
        "kind": call.prompt_kind,
        "grounding": call.grounding,
        "prompt": call.usage.prompt_tokens,
        "completion": call.usage.completion_tokens,
        "cached": call.usage.cached_tokens,
        "latency": round(call.latency_s, 3),
        "from_cache": call.from_cache,
        "retries": call.retries,
        "finish": call.finish_reason,
        "think": clip(str(parsed.get("think", ""))),
        "subtasks": [str(s) for s in subtasks] if isinstance(subtasks, list) else None,
        "reply": clip(call.raw) if not isinstance(subtasks, list) else None,
        "parse_error": call.parse_error,
    }


def timeline(events: list[ViewEvent]) -> list[dict[str, Any]]:
    """Steps, plan reflexes and notes in order; each step carries the calls made since the last."""
    items: list[dict[str, Any]] = []
    pending: list[LLMCall] = []
    for event in events:
        if isinstance(event, LLMCall):
            pending.append(event)
        elif isinstance(event, PlanReflex):
            items.append(_plan_item(event))
        elif isinstance(event, Action):
            items.append(_step(event, pending))
            pending = []
        elif isinstance(event, WindowTrim):
            items.append(_trim(event))
        elif isinstance(event, Deviation) and _explains(items, event):
            items[-1]["deviation"] = f"{event.name}: {event.detail}".rstrip(": ")
        elif (note := _note(event)) is not None:
            items.append({"type": "note", "kind": note.kind, "text": note.text, "node": note.node})
        elif isinstance(event, EpisodeEnd):
            items.append({"type": "end", "calls": [c.call_id for c in pending], **_end(event)})
    return items


TRIM_DEVIATIONS = {"token_budget": "token_budget_trim"}
"""The deviation an agent logs right after a window trim of this reason (one row shows both)."""


def _trim(event: WindowTrim) -> dict[str, Any]:
    return {"type": "trim", "reason": event.reason, "dropped": event.n_dropped,
            "left": event.n_messages, "deviation": None}  # fmt: skip


def _explains(items: list[dict[str, Any]], event: Deviation) -> bool:
    """Whether ``event`` is the deviation logged for the trim just before it."""
    last = items[-1] if items else None
    return bool(
        last and last["type"] == "trim" and last["deviation"] is None
        and TRIM_DEVIATIONS.get(last["reason"]) == event.name
    )  # fmt: skip


def _step(action: Action, calls: list[LLMCall]) -> dict[str, Any]:
    return {
        "type": "step",
        "t": action.t,
        "action": action.action,
        "source": "model" if action.source == "llm" else action.source,
        "node": action.node_id,
        "node_task": action.node_task,
        "rule_id": action.rule_id,
        "call_id": action.call_id,
        "valid": action.valid,
        "reward": action.reward,
        "success": action.success,
        "observation": clip(action.observation),
        "valid_actions": action.valid_actions,
        "calls": [c.call_id for c in calls],
        "tokens": sum(c.usage.total_tokens for c in calls),
    }


def _plan_item(event: PlanReflex) -> dict[str, Any]:
    return {
        "type": "plan",
        "node": event.node_id,
        "task": event.task,
        "planner": event.planner,
        "rule_id": event.rule_id,
        "support": event.support,
        "subtasks": list(event.subtasks),
    }


def _end(end: EpisodeEnd) -> dict[str, Any]:
    return {
        "success": end.success,
        "termination": end.termination,
        "steps": end.steps,
        "wall_s": round(end.wall_s, 3),
        "error": end.error,
        "traceback": clip(end.traceback) if end.traceback else None,
    }


def _typed(events: list[ViewEvent]) -> list[Event]:
    return [e for e in events if not isinstance(e, Other)]


def _status(trace: Trace) -> str:
    if trace.start is None:
        return "unreadable"
    end = trace.end
    return end.termination if end is not None else "unfinished"


def summary(trace: Trace, *, key: str, run: str) -> dict[str, Any]:
    """One row of the episode table."""
    start = trace.start
    typed = _typed(trace.events)
    sums = totals(typed)
    pushes = [e for e in typed if isinstance(e, NodePush)]
    return {
        "key": key,
        "run": run,
        "task": start.task_id if start else trace.path.stem,
        "sample": start.sample_index if start else 0,
        "seed": start.seed if start else 0,
        "success": trace.end.success if trace.end else False,
        "termination": _status(trace),
        "steps": sum(isinstance(e, Action) for e in typed),
        "calls": sums.n_calls,
        "grounding_calls": sums.n_grounding_calls,
        "tokens": sums.usage.total_tokens,
        "fires": sums.n_rule_fires,
        "shortcuts": sums.n_shortcuts,
        "plans": sums.n_plan_reflexes,
        "nodes": len(pushes),
        "depth": max((p.depth for p in pushes), default=0),
        "problem": trace.problem or (trace.end.error if trace.end else None),
        "file": str(trace.path.resolve()),
    }


def start_info(start: EpisodeStart) -> dict[str, Any]:
    """The facts of ``episode_start`` a page shows."""
    return {
        "goal": start.goal,
        "task": start.task_id,
        "env": start.env,
        "suite": start.suite,
        "method": start.method,
        "label": label_of(start),
        "support": min_support(start.settings) if _uses_rules(start) else None,
        "library": library_of(start.settings),
        "model": start.model,
        "simulated": start.simulated_model,
        "seed": start.seed,
        "sample": start.sample_index,
        "max_steps": start.max_steps,
        "meta": start.meta,
    }


def _uses_rules(start: EpisodeStart) -> bool:
    return start.method == "harecap" or library_of(start.settings) is not None


def min_support(settings: dict[str, Any]) -> int | None:
    """The support threshold m of a rule grounder's settings (``None``: no rules, or not a number).

    >>> [min_support({"grounder": {"min_support": m}}) for m in (2, "2", True)]
    [2, None, None]
    """
    grounder = settings.get("grounder")
    value = grounder.get("min_support") if isinstance(grounder, dict) else None
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def library_of(settings: dict[str, Any]) -> str | None:
    """The rule library file a run's grounder read, as written in its settings."""
    grounder = settings.get("grounder")
    value = grounder.get("library") if isinstance(grounder, dict) else None
    return value if isinstance(value, str) and value else None


def detail(trace: Trace, *, key: str, run: str) -> dict[str, Any]:
    """Everything an episode page shows, loaded when the page opens."""
    return {
        "summary": summary(trace, key=key, run=run),
        "start": start_info(trace.start) if trace.start else None,
        "end": _end(trace.end) if trace.end else None,
        "nodes": [asdict(n) for n in plan_tree(trace.events)],
        "calls": [call_row(c) for c in trace.events if isinstance(c, LLMCall)],
        "timeline": timeline(trace.events),
        "file": str(trace.path),
    }
