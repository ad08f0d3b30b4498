"""Plan reflexes end to end with the simulated LLM on Robotouille.

ReCAP plays four episodes, ``harecap rules learn`` learns rules and plans from them, and HaReCAP
plays the same episodes with ``--plan-reflexes`` at m = 1. The reflexes must fire, replace their
nodes' DOWN calls, and be counted the same in the trajectories, ``results.jsonl``, the run
summary, the report and the viewer.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harecap.report.build import build_report
from harecap.runs.layout import RunDir
from harecap.trajectory import LLMCall, NodePush, PlanAbstain, PlanReflex, read_episodes
from harecap.view.episode import plan_tree
from harecap.view.load import read_trace
from tests.conftest import HarecapCommand

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
TASKS = ["--tasks", "synchronous/[0-1]_*", "--limit", "4"]


@pytest.fixture
def planned_runs(
    robotouille_data: Path, tmp_path: Path, harecap: HarecapCommand
) -> tuple[Path, Path, str]:
    common = [
        "--model",
        "sim",
        *TASKS,
        "-q",
        "--set",
        f"env.data_dir={json.dumps(str(robotouille_data))}",
    ]
    base, planned, lib = tmp_path / "recap", tmp_path / "planned", tmp_path / "lib.json"
    done = harecap("run", REPO / "configs/recap-robotouille-sync.yaml", "-o", base, *common)
    assert done.code == 0, done.err
    assert harecap("rules", "learn", base, "-o", lib).code == 0
    assert json.loads(lib.read_text())["plans"], "the ReCAP run should teach some plans"
    done = harecap("run", REPO / "configs/harecap-robotouille-sync.yaml", "-o", planned,
                   *common, "--library", lib, "--plan-reflexes",
                   "--set", "grounder.min_support=1")  # fmt: skip
    assert done.code == 0, done.err
    return base, planned, done.out


def test_plan_reflexes_fire_and_are_counted_everywhere(
    planned_runs: tuple[Path, Path, str],
) -> None:
    base, planned, out = planned_runs
    episodes = read_episodes([planned])
    total = 0
    for episode in episodes:
        reflexes = episode.of_kind(PlanReflex)
        assert episode.end is not None
        assert episode.end.n_plan_reflexes == len(reflexes)
        total += len(reflexes)
        assert episode.start.settings["grounder"]["plan_reflexes"] is True
        pushes = episode.of_kind(NodePush)
        for reflex in reflexes:
            # No DOWN call at a node a reflex planned; its head child comes from no call.
            downs = [c for c in episode.of_kind(LLMCall) if c.node_id == reflex.node_id]
            assert all(c.prompt_kind != "down" for c in downs)
            (head, *_) = [p for p in pushes if p.parent_id == reflex.node_id]
            assert (head.task, head.call_id) == (reflex.subtasks[0], None)
            assert len(reflex.subtasks) >= 2
            assert reflex.rule_id
            assert reflex.node_id != "n0"  # never the root
        assert all(a.reason for a in episode.of_kind(PlanAbstain))
    assert total > 0, "plan reflexes should fire on the episodes their plans came from"
    results = RunDir(planned).read_results().values()
    assert sum(r.n_plan_reflexes for r in results) == total
    declined = sum(len(e.of_kind(PlanAbstain)) for e in episodes)
    assert f"plan reflexes reused {total} decomposition" in out
    assert f"declined {declined}: " in out
    assert "harecap s=1 +plans" in out

    report = build_report([base, planned])
    table = report.table("call_composition")
    names = [c.name for c in table.columns]
    row = {r[2]: dict(zip(names, r, strict=True)) for r in table.rows}["harecap s=1 +plans"]
    solved = sum(len(e.of_kind(PlanReflex)) for e in episodes if e.end and e.end.success)
    assert row["DOWN calls saved by plan reflexes (succ.)"] == solved

    for episode in episodes:
        nodes = plan_tree(read_trace(episode.path).events)
        shown = {n.id: n.plan.rule_id for n in nodes if n.plan is not None}
        assert shown == {r.node_id: r.rule_id for r in episode.of_kind(PlanReflex)}
