"""The viewer's pure functions on hand-written episodes: tree, grounding, timeline, pairs, rules."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from harecap.trajectory import (
    Action,
    Deviation,
    EpisodeEnd,
    EpisodeStart,
    Event,
    FailedCall,
    GroundAbstain,
    GroundFire,
    JsonlRecorder,
    LLMCall,
    NodePop,
    NodePush,
    UsageRecord,
    WindowTrim,
    to_line,
)
from harecap.view.episode import detail, plan_tree, summary, timeline
from harecap.view.load import Other, read_trace
from harecap.view.runs import comparisons, find_runs, library, pair_detail, run_summary


def start(method: str = "harecap") -> EpisodeStart:
    return EpisodeStart(
        episode_id="t/1",
        task_id="t/1",
        env="robotouille",
        suite="s",
        goal="make a sandwich",
        max_steps=9,
        method=method,
        model="m",
        settings={"grounder": {"library": "lib.json", "min_support": 2}},
    )


def call(
    i: int,
    node: str,
    kind: str = "down",
    *,
    subtasks: list[str] | None = None,
    grounding: bool = False,
    tokens: tuple[int, int] = (100, 10),
) -> LLMCall:
    return LLMCall(
        call_id=i,
        node_id=node,
        prompt_kind=kind,
        messages=[],
        raw="{}",
        parsed={"think": "t", "subtasks": subtasks or []},
        grounding=grounding,
        usage=UsageRecord(prompt_tokens=tokens[0], completion_tokens=tokens[1]),
    )


def step(t: int, node: str, action: str, source: str, **extra: Any) -> Action:
    return Action(
        t=t,
        action=action,
        source=source,
        node_id=node,
        node_task=action,
        valid_actions=[action, "wait"],
        observation=f"obs {t}",
        **extra,
    )


def harecap_events() -> list[Event | dict[str, Any]]:
    """Root n0; leaves n1 (rule), n2 (exact shortcut), n3 (model, after abstaining), n4 (done)."""
    return [
        start(),
        NodePush(node_id="n0", parent_id=None, depth=0, task="make a sandwich"),
        call(
            0,
            "n0",
            "init",
            subtasks=["pick bread", "Move r1 to t1", "stack it", "check"],
            tokens=(1000, 50),
        ),
        NodePush(node_id="n1", parent_id="n0", depth=1, task="pick bread", call_id=0),
        GroundFire(
            node_id="n1",
            task="pick bread",
            grounder="rules",
            action="Pick up bread1",
            rule_id="r-abc",
            score=1.5,
            details={
                "task_key": "pick bread",
                "rules": [{"rule_id": "r-abc", "action_key": "pick up bread#", "support": 3}],
            },
        ),
        step(1, "n1", "Pick up bread1", "rule", rule_id="r-abc"),
        NodePop(node_id="n1", reason="executed"),
        {"v": 1, "ts": 1.0, "kind": "macro_step", "node_id": "n0", "pattern": "p-1"},
        call(1, "n0", "leaf_up", subtasks=["Move r1 to t1", "stack it", "check"]),
        NodePush(node_id="n2", parent_id="n0", depth=1, task="Move r1 to t1", call_id=1),
        GroundFire(
            node_id="n2", task="Move r1 to t1", grounder="exact_shortcut", action="Move r1 to t1"
        ),
        step(2, "n2", "Move r1 to t1", "exact_shortcut"),
        NodePop(node_id="n2", reason="executed"),
        WindowTrim(reason="ctx_len", n_dropped=4, n_messages=10),
        {
            "v": 1,
            "ts": 2.0,
            "kind": "window_trim",
            "reason": "server_context",
            "n_dropped": 2,
            "n_messages": 8,
        },
        call(2, "n0", "leaf_up", subtasks=["stack it", "check"]),
        NodePush(node_id="n3", parent_id="n0", depth=1, task="stack it", call_id=2),
        GroundAbstain(
            node_id="n3",
            task="stack it",
            grounder="rules",
            reason="no_rule",
            details={
                "abstained": [
                    {"grounder": "exact_shortcut", "reason": "not_a_valid_action"},
                    {"grounder": "rules", "reason": "no_rule"},
                ]
            },
        ),
        FailedCall(
            call_id=3,
            node_id="n3",
            prompt_kind="down",
            messages=["ab"],
            error="HTTP 500",
            status=500,
            retries=2,
        ),
        call(3, "n3", "down", subtasks=["Stack bread1 on t1"], grounding=True, tokens=(300, 5)),
        step(3, "n3", "Stack bread1 on t1", "llm", call_id=3),
        NodePop(node_id="n3", reason="executed"),
        call(4, "n0", "leaf_up", subtasks=["check"]),
        NodePush(node_id="n4", parent_id="n0", depth=1, task="check", call_id=4),
        call(5, "n4", "down", subtasks=[]),
        NodePop(node_id="n4", reason="declared_done"),
        EpisodeEnd(success=True, steps=3, termination="goal"),
    ]


def write(path: Path, events: list[Event | dict[str, Any]], *, tail: str = "") -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [json.dumps(e) + "\n" if isinstance(e, dict) else to_line(e) for e in events]
    path.write_text("".join(lines) + tail, encoding="utf-8")
    return path


def test_plan_tree_costs_and_grounding(tmp_path: Path) -> None:
    trace = read_trace(write(tmp_path / "e.jsonl", harecap_events()))
    assert trace.problem is None
    nodes = {n.id: n for n in plan_tree(trace.events)}
    assert list(nodes) == ["n0", "n1", "n2", "n3", "n4"]
    root = nodes["n0"]
    assert root.children == ["n1", "n2", "n3", "n4"]
    assert root.calls == [0, 1, 2, 4]
    assert root.tokens == 1050 + 3 * 110
    assert (root.subtree_calls, root.subtree_tokens) == (6, 1050 + 3 * 110 + 305 + 110)
    assert root.grounding is None  # an inner node nobody tried to ground
    assert [n.kind for n in root.notes] == ["macro_step"]
    rule = nodes["n1"].grounding
    assert rule is not None
    assert (rule.source, rule.rule_id, rule.score, rule.action) == (
        "rule",
        "r-abc",
        1.5,
        "Pick up bread1",
    )
    assert nodes["n2"].grounding is not None
    assert nodes["n2"].grounding.source == "exact_shortcut"
    model = nodes["n3"].grounding
    assert model is not None
    assert (model.source, model.call_id) == ("model", 3)
    assert model.abstained == ["exact_shortcut: not_a_valid_action", "rules: no_rule"]
    done = nodes["n4"].grounding
    assert done is not None
    assert done.source == "none"
    assert nodes["n4"].pop == "declared_done"
    assert nodes["n3"].steps == [3]
    assert [n.kind for n in nodes["n3"].notes] == ["llm_error"]


def test_unknown_kinds_and_fields_are_kept_and_shown(tmp_path: Path) -> None:
    trace = read_trace(write(tmp_path / "e.jsonl", harecap_events()))
    others = [e for e in trace.events if isinstance(e, Other)]
    # macro_step is a kind the trajectory models do not know; both window trims (one with
    # reason server_context) are known events, and every one of them is shown as a note.
    assert [(o.kind, o.node_id) for o in others] == [("macro_step", "n0")]
    items = timeline(trace.events)
    notes = [i for i in items if i["type"] == "note"]
    assert [n["kind"] for n in notes] == ["macro_step", "llm_error"]
    assert notes[1]["node"] == "n3"
    assert "error=HTTP 500" in notes[1]["text"]
    assert "status=500" in notes[1]["text"]
    trims = [(i["reason"], i["dropped"], i["deviation"]) for i in items if i["type"] == "trim"]
    assert [t[0] for t in trims] == ["ctx_len", "server_context"]
    assert trims[0] == ("ctx_len", 4, None)
    steps = [i for i in items if i["type"] == "step"]
    assert [(s["t"], s["source"], s["calls"]) for s in steps] == [
        (1, "rule", [0]),
        (2, "exact_shortcut", [1]),
        (3, "model", [2, 3]),
    ]
    assert steps[2]["tokens"] == 110 + 305
    assert items[-1]["type"] == "end"
    assert items[-1]["calls"] == [4, 5]


def test_summary_counts_come_from_the_events(tmp_path: Path) -> None:
    trace = read_trace(write(tmp_path / "e.jsonl", harecap_events()))
    row = summary(trace, key="run/e", run="run")
    assert row["calls"] == 6
    assert row["grounding_calls"] == 1
    assert row["fires"] == 1
    assert row["shortcuts"] == 1
    assert row["steps"] == 3
    assert row["tokens"] == 1050 + 4 * 110 + 305
    assert (row["termination"], row["nodes"], row["depth"]) == ("goal", 5, 1)


def test_torn_unfinished_and_broken_files(tmp_path: Path) -> None:
    events = harecap_events()[:6]
    torn = read_trace(write(tmp_path / "torn.jsonl", events, tail='{"v": 1, "kind": "act'))
    assert torn.problem is None
    assert torn.end is None
    assert summary(torn, key="k", run="r")["termination"] == "unfinished"
    broken = write(tmp_path / "broken.jsonl", events)
    broken.write_text(broken.read_text().replace('"kind":"node_push"', "oops", 1))
    bad = read_trace(broken)
    assert bad.problem is not None
    assert "line 2 is not valid JSON" in bad.problem
    assert len(bad.events) == 1
    headless = read_trace(write(tmp_path / "headless.jsonl", events[1:]))
    assert headless.start is None
    assert summary(headless, key="k", run="r")["termination"] == "unreadable"
    assert detail(headless, key="k", run="r")["nodes"] == []


def run_dir(root: Path, name: str, method: str, grounded: bool) -> Path:
    events = harecap_events()
    if not grounded:  # the baseline asked the model for n1's action
        events[0] = start(method)
        events[4] = call(
            9, "n1", "down", subtasks=["Pick up bread1"], grounding=True, tokens=(400, 4)
        )
        events[5] = step(1, "n1", "Pick up bread1", "llm", call_id=9)
    write(root / name / "episodes" / "t__1.jsonl", events)
    return root / name


def test_runs_pairs_and_removed_calls(tmp_path: Path) -> None:
    base = run_dir(tmp_path / "exp", "recap", "recap", grounded=False)
    method = run_dir(tmp_path / "exp", "harecap", "harecap", grounded=True)
    runs = find_runs([tmp_path / "exp"])
    assert [(r.id, r.path) for r in runs] == [("harecap", method), ("recap", base)]
    details, rows, run_rows, starts = {}, [], [], {}
    for run in runs:
        trace = read_trace(run.files[0])
        page = detail(trace, key=f"{run.id}/t", run=run.id)
        details[run.id] = page
        starts[f"{run.id}/t"] = page["start"]
        rows.append(page["summary"])
        run_rows.append(run_summary(run, [page["start"]], [page["summary"]]))
    assert run_rows[0]["label"] == "harecap s=2"
    assert run_rows[1]["label"] == "recap"
    found = comparisons(run_rows, rows, starts)
    assert [(c["base"], c["method"], len(c["pairs"])) for c in found] == [("recap", "harecap", 1)]
    pair = pair_detail(details["recap"], details["harecap"])
    assert pair["removed"] == [
        {
            "task": "pick bread",
            "node": "n1",
            "rule_id": "r-abc",
            "score": 1.5,
            "action": "Pick up bread1",
            "base_node": "n1",
            "base_call": 9,
            "base_tokens": 404,
        }
    ]
    assert pair["base"]["calls"] == 7
    assert pair["method"]["calls"] == 6
    assert pair["base"]["by_kind"]["down"] == 3
    assert pair["method"]["by_kind"]["down"] == 2


def test_library_counts_fires_per_rule_and_episode(tmp_path: Path) -> None:
    one = read_trace(write(tmp_path / "a.jsonl", harecap_events()))
    two = read_trace(write(tmp_path / "b.jsonl", harecap_events()))
    lib = library([("r/a", one), ("r/b", two)])
    assert lib["libraries"] == {"lib.json": 2}
    [rule] = lib["rules"]
    assert (rule["rule_id"], rule["fires"], rule["support"]) == ("r-abc", 2, 3)
    assert rule["action_key"] == "pick up bread#"
    assert rule["episodes"] == [("r/a", 1), ("r/b", 1)]
    assert lib["abstentions"] == {"no_rule": 2}


def test_run_ids_are_unique(tmp_path: Path) -> None:
    for where in ("a/run", "b/run"):
        JsonlRecorder(tmp_path / where / "episodes" / "x.jsonl").close()
    ids = [r.id for r in find_runs([tmp_path / "a", tmp_path / "b"])]
    assert ids == ["a-run", "b-run"]


def test_a_token_budget_trim_and_its_deviation_are_one_row(tmp_path: Path) -> None:
    events: list[Event | dict[str, Any]] = [
        EpisodeStart(episode_id="e", task_id="t", env="e", suite="s", goal="g", max_steps=3,
                     method="recap", model="m"),
        WindowTrim(reason="token_budget", n_dropped=2, n_messages=5),
        Deviation(name="token_budget_trim", detail="dropped 2 oldest unpinned messages"),
        Deviation(name="token_budget_trim", detail="a second one stays a row of its own"),
        WindowTrim(reason="ctx_len", n_dropped=1, n_messages=4),
        Deviation(name="token_budget_trim", detail="not the deviation of a ctx_len trim"),
    ]  # fmt: skip
    items = timeline(read_trace(write(tmp_path / "e.jsonl", events)).events)
    assert [i["type"] for i in items] == ["trim", "note", "trim", "note"]
    deviation = "token_budget_trim: dropped 2 oldest unpinned messages"
    assert items[0] == {"type": "trim", "reason": "token_budget", "dropped": 2, "left": 5,
                        "deviation": deviation}  # fmt: skip
    assert items[2]["deviation"] is None
