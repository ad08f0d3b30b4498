"""Plan reflexes in the viewer's episode model: the node's badge data, the timeline row, counts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harecap.trajectory import (
    EpisodeEnd,
    Event,
    GroundAbstain,
    NodePop,
    NodePush,
    PlanAbstain,
    PlanReflex,
)
from harecap.view.episode import plan_tree, summary, timeline
from harecap.view.load import read_trace
from tests.view.test_view_model import call, start, step, write

BRING = ["Move robot1 from table1 to sink1", "Place tomato1 on sink1 using robot1"]


def test_a_planned_node_carries_its_reused_plan(tmp_path: Path) -> None:
    events: list[Event | dict[str, Any]] = [
        start(),
        NodePush(node_id="n0", parent_id=None, depth=0, task="make a salad"),
        call(0, "n0", "init", subtasks=["bring tomato1 to sink1", "wash it"]),
        NodePush(node_id="n1", parent_id="n0", depth=1, task="bring tomato1 to sink1", call_id=0),
        GroundAbstain(
            node_id="n1", task="bring tomato1 to sink1", grounder="rules", reason="no_rule"
        ),
        PlanReflex(
            node_id="n1",
            task="bring tomato1 to sink1",
            planner="plans",
            subtasks=BRING,
            rule_id="p-7",
            support=3,
            details={"bindings": {"F0": "robot1"}},
        ),
        NodePush(node_id="n2", parent_id="n1", depth=2, task=BRING[0], call_id=None),
        step(1, "n2", BRING[0], "exact_shortcut"),
        NodePop(node_id="n2", reason="executed"),
        call(1, "n1", "leaf_up", subtasks=[BRING[1]]),
        NodePush(node_id="n3", parent_id="n0", depth=1, task="wash it", call_id=1),
        PlanAbstain(node_id="n3", task="wash it", planner="plans", reason="no_ids"),
        EpisodeEnd(success=False, steps=1, termination="max_steps"),
    ]
    trace = read_trace(write(tmp_path / "e.jsonl", events))
    nodes = {n.id: n for n in plan_tree(trace.events)}
    plan = nodes["n1"].plan
    assert plan is not None
    assert (plan.planner, plan.rule_id, plan.support, plan.subtasks) == ("plans", "p-7", 3, BRING)
    assert nodes["n1"].notes == []  # shown as a badge, not as a generic note
    assert nodes["n2"].created_by is None
    assert (nodes["n3"].plan, nodes["n3"].plan_declined) == (None, "plans: no_ids")
    items = timeline(trace.events)
    (row,) = [i for i in items if i["type"] == "plan"]
    assert (row["node"], row["rule_id"], row["subtasks"]) == ("n1", "p-7", BRING)
    assert [i["type"] for i in items] == ["plan", "step", "end"]
    assert summary(trace, key="k", run="r")["plans"] == 1
