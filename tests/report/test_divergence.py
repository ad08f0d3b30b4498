"""Where a method's episode first parts from its baseline twin (harecap.report.divergence)."""

from __future__ import annotations

from pathlib import Path

from harecap.report.divergence import first_divergence, lost_tasks
from harecap.trajectory import Episode, read_episode
from tests.rules.conftest import Leaf, write_episode_file

GO: Leaf = ("go to table2", "Move robot1 from table1 to table2", "llm", ["x"])
PICK: Leaf = ("pick up bread1", "Pick up bread1 from table2 using robot1", "llm", ["x"])
PLACE: Leaf = ("place bread1 on board1", "Place bread1 on board1 using robot1", "llm", ["x"])


def _episode(
    tmp_path: Path, name: str, leaves: list[Leaf], *, success: bool, task: str = "t1"
) -> Episode:
    path = tmp_path / f"{name}.jsonl"
    return read_episode(write_episode_file(path, episode_id=task, success=success, leaves=leaves))


def test_a_method_that_stops_on_the_baselines_path_took_the_same_actions(tmp_path: Path) -> None:
    base = _episode(tmp_path, "base", [GO, PICK, PLACE], success=True)
    fired: Leaf = (PICK[0], PICK[1], "rule", PICK[3])
    other = _episode(tmp_path, "other", [GO, fired], success=False)
    where = first_divergence(base, other)
    assert (where.kind, where.step, where.termination) == ("same_actions", 2, "max_steps")


def test_a_rule_that_acts_otherwise_at_the_same_node_is_named(tmp_path: Path) -> None:
    base = _episode(tmp_path, "base", [GO, PICK, PLACE], success=True)
    wrong: Leaf = ("pick up bread1", "Move robot1 from table2 to stove1", "rule", ["x"])
    where = first_divergence(base, _episode(tmp_path, "other", [GO, wrong], success=False))
    assert (where.kind, where.step, where.source) == ("rule_action", 1, "rule")
    assert (where.action, where.baseline_action) == (wrong[1], PICK[1])
    # The model acting otherwise, or a rule at another node: the plans had parted before.
    elsewhere: Leaf = ("go to stove1", "Move robot1 from table2 to stove1", "rule", ["x"])
    model: Leaf = ("pick up bread1", "Move robot1 from table2 to stove1", "llm", ["x"])
    for n, leaf in enumerate((elsewhere, model)):
        other = _episode(tmp_path, f"other{n}", [GO, PICK, leaf], success=False)
        assert (first_divergence(base, other).kind, first_divergence(base, other).step) == (
            "other_action", 2
        )  # fmt: skip


def test_lost_tasks_pairs_by_task_and_keeps_the_baselines_successes(tmp_path: Path) -> None:
    base = [
        _episode(tmp_path, "b1", [GO, PICK], success=True, task="t1"),
        _episode(tmp_path, "b2", [GO], success=False, task="t2"),
        _episode(tmp_path, "b3", [GO, PICK], success=True, task="t3"),
    ]
    other = [
        _episode(tmp_path, "o1", [GO], success=False, task="t1"),
        _episode(tmp_path, "o2", [GO], success=False, task="t2"),
        _episode(tmp_path, "o3", [GO, PICK], success=True, task="t3"),
    ]
    lost = lost_tasks(base, other)
    assert [(task, d.kind, d.step) for task, d in lost] == [("t1", "same_actions", 1)]
    assert lost_tasks(other, base) == []  # the other solved only t3, which the baseline did too
