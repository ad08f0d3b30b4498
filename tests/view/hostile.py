"""Trajectories whose every text field carries a payload: HTML, script, markup, escape codes.

A run's texts are written by a model or come from files, so the viewer must show them as text.
``hostile_run`` writes one recap and one harecap episode (they pair) with a payload in each
field a page shows; ``PAYLOADS`` run script that sets ``window.__pwned`` and the page title.
"""

from __future__ import annotations

from pathlib import Path

from harecap.trajectory import (
    Action,
    Deviation,
    EpisodeEnd,
    EpisodeStart,
    GroundAbstain,
    GroundFire,
    JsonlRecorder,
    LLMCall,
    NodePop,
    NodePush,
    PlanReflex,
    UsageRecord,
    WindowTrim,
)

HTML = (
    "<img src=x onerror=\"window.__pwned=1;document.title='XSS'\">",
    "<script>window.__pwned=1;document.title='XSS'</script>",
    '"><svg onload="window.__pwned=1">',
    '\'><iframe srcdoc="<script>parent.__pwned=1</script>">',
    "javascript:window.__pwned=1",
)
"""Each would run script if a page wrote it into its HTML unescaped."""
TERMINAL = ("[/x]", "[bold red]loud[/]", "\x1b[2J\x1b[31mred\x07", "\x9b31m", "a\u202eb")
"""Rich markup (``[/x]`` raised a markup error), ANSI escape sequences, a bidi override."""


def _usage(n: int) -> UsageRecord:
    return UsageRecord(prompt_tokens=10 * n, completion_tokens=n)


def hostile_episode(path: Path, *, method: str, payload: str, suffix: str = "") -> None:
    """One episode of ``method`` with ``payload`` in every text a page or the tree shows."""
    p = payload
    rec = JsonlRecorder(path)
    settings = {"label": f"{method} {p}", "grounder": {"library": f"lib{p}.json", "min_support": 1}}
    rec.record(EpisodeStart(episode_id=f"e{suffix}", task_id=f"task {p}", env=f"env{p}",
                            suite=f"suite {p}", goal=f"goal {p}", max_steps=5, method=method,
                            model=f"model {p}", settings=settings,
                            meta={"note": p}))  # fmt: skip
    root, leaf = f"n0{p}", f"n1{p}"
    rec.record(NodePush(node_id=root, parent_id=None, depth=0, task=f"root {p}"))
    rec.record(LLMCall(call_id=1, node_id=root, depth=0, prompt_kind=f"down {p}", messages=[],
                       raw=f"raw {p}", parsed={"think": f"think {p}", "subtasks": [f"sub {p}"]},
                       parse_error=f"bad {p}", usage=_usage(3), finish_reason=p,
                       model=p))  # fmt: skip
    rec.record(NodePush(node_id=leaf, parent_id=root, depth=1, task=f"leaf {p}", call_id=1))
    rec.record(PlanReflex(node_id=root, task=f"root {p}", planner=f"plans{p}",
                          subtasks=[f"sub {p}"], rule_id=f"plan{p}", support=2))  # fmt: skip
    rec.record(GroundAbstain(node_id=leaf, task=f"leaf {p}", grounder="exact_shortcut",
                             reason=f"not_a_valid_action{p}"))  # fmt: skip
    rule = {"rule_id": f"r{p}", "action_key": f"act {p}", "support": p}
    if method == "harecap":
        rec.record(GroundFire(node_id=leaf, task=f"leaf {p}", grounder=f"rules{p}",
                              action=f"do {p}", rule_id=f"r{p}", score=1.25,
                              details={"task_key": f"key {p}", "rules": [rule]}))  # fmt: skip
    else:
        rec.record(LLMCall(call_id=2, node_id=leaf, depth=1, prompt_kind="leaf", messages=[],
                           raw=f"do {p}", grounding=True, usage=_usage(2)))  # fmt: skip
    rec.record(WindowTrim(reason="token_budget", n_dropped=2, n_messages=3))
    rec.record(Deviation(name="token_budget_trim", detail=f"detail {p}"))
    rec.record(Action(t=0, action=f"do {p}", source="rule" if method == "harecap" else "llm",
                      node_id=leaf, node_task=f"leaf {p}", rule_id=f"r{p}",
                      call_id=None if method == "harecap" else 2,
                      valid_actions=[f"do {p}", f"other {p}"],
                      observation=f"obs {p}"))  # fmt: skip
    rec.record(NodePop(node_id=leaf, reason="executed"))
    rec.record(EpisodeEnd(success=False, steps=1, termination="error", error=f"err {p}",
                          traceback=f"tb {p}"))  # fmt: skip
    rec.close()


def hostile_runs(root: Path, payload: str) -> list[Path]:
    """A recap and a harecap run folder under ``root``, one hostile episode each."""
    runs = []
    for method in ("recap", "harecap"):
        run = root / method
        hostile_episode(run / "episodes" / "ep.jsonl", method=method, payload=payload)
        runs.append(run)
    return runs
