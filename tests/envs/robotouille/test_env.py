"""RobotouilleEnv: the TextEnv contract."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.core import Task
from harecap.envs.robotouille import RobotouilleEnv, load_suite
from harecap.envs.robotouille.env import parse_task_id
from harecap.errors import ConfigError, DataNotFoundError, HarecapError


def _task(task_id: str, seed: int = 0) -> Task:
    return Task(id=task_id, env="robotouille", suite="", goal="", seed=seed)


def test_reset_reports_the_instance(robotouille_data: Path) -> None:
    env = RobotouilleEnv(robotouille_data)
    reset = env.reset(load_suite("robotouille/asynchronous", robotouille_data)[78])
    assert reset.info["task_name"].startswith("asynchronous/7_")
    assert reset.info["seed"] == 378
    assert reset.info["effective_seed"] == 378
    assert reset.observation.valid_actions[-1] == "Do nothing"
    assert reset.observation.text.endswith("\n\nGoal: " + reset.goal)


def test_invalid_action_changes_nothing(robotouille_data: Path) -> None:
    env = RobotouilleEnv(robotouille_data)
    reset = env.reset(_task("synchronous/0_cheese_sandwich/42"))
    before = env.state
    result = env.step("Pick up the cheese")
    assert result.info == {"success": False, "valid_action": False, "steps": 0}
    assert "'Pick up the cheese' is not one of the valid actions" in result.observation.text
    assert "Station" not in result.observation.text
    assert result.observation.valid_actions == reset.observation.valid_actions
    assert (result.reward, result.terminated, result.truncated) == (0.0, False, False)
    assert env.state is before
    good = env.step("Pick up cheese1 from table1 using robot1")
    assert good.info["valid_action"] is True
    assert good.info["steps"] == 1


def test_goal_reached_terminates_and_stepping_on_is_allowed(robotouille_data: Path) -> None:
    env = RobotouilleEnv(robotouille_data)
    env.reset(_task("synchronous/0_cheese_sandwich/42"))
    plan = [
        "Pick up cheese1 from table1 using robot1",
        "Move robot1 from table1 to table3",
        "Stack cheese1 on top of bread1 using robot1",
        "Move robot1 from table3 to sink1",
        "Pick up bread2 from sink1 using robot1",
        "Move robot1 from sink1 to table3",
        "Stack bread2 on top of cheese1 using robot1",
    ]
    results = [env.step(a) for a in plan]
    assert [r.terminated for r in results] == [False] * 6 + [True]
    assert [r.info["success"] for r in results] == [False] * 6 + [True]
    after = env.step("Do nothing")
    assert after.terminated
    assert after.info["success"]
    assert not after.truncated


def test_env_is_a_context_manager(robotouille_data: Path) -> None:
    with RobotouilleEnv(robotouille_data) as env:
        env.reset(_task("synchronous/3_burger/42"))
        assert env.instance.task_name == "synchronous/3_burger"
    with pytest.raises(HarecapError, match="call reset"):
        env.step("Do nothing")


def test_task_ids_and_seeds() -> None:
    assert parse_task_id(_task("synchronous/0_cheese_sandwich/42")) == (
        "synchronous/0_cheese_sandwich",
        42,
    )
    assert parse_task_id(_task("synchronous/0_cheese_sandwich", 84)) == (
        "synchronous/0_cheese_sandwich",
        84,
    )
    with pytest.raises(ConfigError, match=r"id says seed 42 but Task\.seed is 84"):
        parse_task_id(_task("synchronous/0_cheese_sandwich/42", 84))


def test_state_before_reset_and_missing_data(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("HARECAP_DATA_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    env = RobotouilleEnv()
    with pytest.raises(HarecapError, match="call reset"):
        env.step("Do nothing")
    with pytest.raises(DataNotFoundError, match="harecap data fetch robotouille"):
        env.reset(_task("synchronous/0_cheese_sandwich/42"))
