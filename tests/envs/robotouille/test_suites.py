"""Task suites: tasks, seeds, goal strings and both budget conventions."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.envs.robotouille import EVAL_SEEDS, load_suite
from harecap.envs.robotouille.suites import step_budget
from harecap.errors import ConfigError


def test_evaluation_suites_have_ten_tasks_by_ten_seeds(robotouille_data: Path) -> None:
    for split in ("synchronous", "asynchronous"):
        tasks = load_suite(f"robotouille/{split}", robotouille_data)
        assert len(tasks) == 100
        assert len({t.id for t in tasks}) == 100
        assert [t.seed for t in tasks[:10]] == list(EVAL_SEEDS)
        assert all(t.env == "robotouille" and t.suite == f"robotouille/{split}" for t in tasks)
        assert all(t.id == f"{t.meta['task_name']}/{t.seed}" for t in tasks)
    assert EVAL_SEEDS == (42, 84, 126, 168, 210, 252, 294, 336, 378, 420)


def test_recap_budget_is_x4_and_x3_for_synchronous_2_4_6(robotouille_data: Path) -> None:
    tasks = {
        t.meta["task_name"]: t for t in load_suite("robotouille/synchronous", robotouille_data)
    }
    assert tasks["synchronous/0_cheese_sandwich"].max_steps == 40
    assert tasks["synchronous/2_lettuce_tomato_sandwich"].max_steps == 72
    assert tasks["synchronous/4_cheeseburger"].meta["step_multiplier"] == 3.0
    assert tasks["synchronous/6_lettuce_tomato_cheeseburger"].max_steps == 108
    assert (
        tasks["synchronous/9_onion_cheese_burger_and_lettuce_tomato_chicken_sandwich"].max_steps
        == 228
    )
    asynchronous = load_suite("robotouille/asynchronous", robotouille_data)
    assert [t.max_steps for t in asynchronous[::10]] == [
        84,
        108,
        148,
        168,
        184,
        76,
        168,
        184,
        272,
        328,
    ]


def test_robotouille_budget_rounds_x15_up(robotouille_data: Path) -> None:
    tasks = load_suite("robotouille/synchronous", robotouille_data, budget="robotouille")
    budgets = [t.max_steps for t in tasks[::10]]
    assert budgets == [15, 21, 36, 15, 23, 35, 54, 66, 95, 86]
    assert step_budget(23, 1.5) == 35


def test_goal_strings_drop_the_trailing_period(robotouille_data: Path) -> None:
    tasks = load_suite("robotouille/asynchronous", robotouille_data)
    soup = next(t for t in tasks if t.meta["task_name"] == "asynchronous/5_potato_soup")
    assert soup.meta["goal_description"] == (
        "Make potato soup with a whole potato and serve into a bowl on a table."
    )
    assert soup.goal == "Make potato soup with a whole potato and serve into a bowl on a table"
    assert not any(t.goal.endswith(".") for t in tasks)


def test_train_suites_are_the_in_context_instances(robotouille_data: Path) -> None:
    (sync,) = load_suite("robotouille/synchronous_train", robotouille_data)
    (asyn,) = load_suite("robotouille/asynchronous_train", robotouille_data)
    assert sync.id == "synchronous_train/0_cheese_onion_sandwich/26"
    assert asyn.id == "asynchronous_train/0_chicken_onion_sandwich/26"
    assert sync.goal == "Prepare a onion cheese sandwich on a table"
    assert sync.meta["split"] == "synchronous_train"
    assert sync.seed == 26


def test_other_seeds_instance_the_same_recipes_at_other_layouts(robotouille_data: Path) -> None:
    from harecap.config import RunConfig
    from harecap.runs.tasks import suite_tasks

    tasks = load_suite("robotouille/synchronous", robotouille_data, seeds=(30, 31))
    assert [t.id for t in tasks[:2]] == [
        "synchronous/0_cheese_sandwich/30",
        "synchronous/0_cheese_sandwich/31",
    ]
    assert len(tasks) == 20
    assert {t.seed for t in tasks} == {30, 31}
    evaluated = {
        t.meta["task_name"]: t for t in load_suite("robotouille/synchronous", robotouille_data)
    }
    assert tasks[0].goal == evaluated["synchronous/0_cheese_sandwich"].goal
    cfg = RunConfig.model_validate(
        {
            "env": {"kind": "robotouille", "data_dir": str(robotouille_data)},
            "suite": {"name": "robotouille/synchronous", "tasks": ["*/3_*"], "seeds": [33, 42]},
            "model": {"kind": "sim"},
            "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
        }
    )
    assert [t.id for t in suite_tasks(cfg)] == [
        "synchronous/3_burger/33",
        "synchronous/3_burger/42",
    ]


def test_unknown_suite_or_budget(robotouille_data: Path) -> None:
    with pytest.raises(ConfigError, match="unknown suite 'robotouille/sync'"):
        load_suite("robotouille/sync", robotouille_data)
    with pytest.raises(ConfigError, match="unknown budget"):
        load_suite("robotouille/synchronous", robotouille_data, budget="x2")  # type: ignore[arg-type]


ASYNC_9 = (
    "asynchronous/9_onion_potato_soup_and_fried_onion_ring_lettuce_burger_and_onion_cheese_sandwich"
)


def _copy_of(robotouille_data: Path, tmp_path: Path) -> Path:
    root = tmp_path / "robotouille"
    root.mkdir()
    for name in ("domain", "environments"):
        (root / name).symlink_to(robotouille_data / name)
    return root


def test_goals_come_from_the_task_files_without_recaps_table(robotouille_data: Path) -> None:
    tasks = load_suite("robotouille/asynchronous", robotouille_data)
    task = next(t for t in tasks if t.meta["task_name"] == ASYNC_9)
    assert "a whole onion and potato served" in task.goal  # ReCAP's table: "... a whole potato"
    assert task.meta["goal_source"] == "task_file"


def test_recaps_task_descriptions_set_the_goals_when_the_data_has_them(
    robotouille_data: Path, tmp_path: Path
) -> None:
    root = _copy_of(robotouille_data, tmp_path)
    (root / "task_description.toml").write_text(
        f'[original_task_description]\n"{ASYNC_9}" = "Cook the whole menu"\n'
        "[original_task_description_async]\n"
        f'"{ASYNC_9}" = "not the table ReCAP reads"\n',
        encoding="utf-8",
    )
    tasks = load_suite("robotouille/asynchronous", root)
    nine = [t for t in tasks if t.meta["task_name"] == ASYNC_9]
    assert {t.goal for t in nine} == {"Cook the whole menu"}
    assert {t.meta["goal_source"] for t in nine} == {"recap_table"}
    others = [t for t in tasks if t.meta["task_name"] != ASYNC_9]
    assert {t.meta["goal_source"] for t in others} == {"task_file"}


def test_a_broken_task_description_file_is_a_clear_error(
    robotouille_data: Path, tmp_path: Path
) -> None:
    root = _copy_of(robotouille_data, tmp_path)
    (root / "task_description.toml").write_text("[other]\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="original_task_description"):
        load_suite("robotouille/asynchronous", root)
