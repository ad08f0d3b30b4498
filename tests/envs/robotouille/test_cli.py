"""`harecap env play|dump|list robotouille`."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from harecap.cli import app


def test_dump_reproduces_a_golden_episode(
    robotouille_data: Path, robotouille_golden: Path, tmp_path: Path
) -> None:
    episode = json.loads(
        (robotouille_golden / "episodes" / "sync_1_lettuce_sandwich_seed42_full.json").read_text(
            encoding="utf-8"
        )
    )
    actions = tmp_path / "plan.txt"
    actions.write_text(
        "\n".join(s["action"] for s in episode["transcript"][1:]) + "\n\n", encoding="utf-8"
    )
    args = ["env", "dump", "robotouille", "--task", episode["task"], "--seed", "42",
            "--actions", str(actions), "--data-dir", str(robotouille_data)]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert set(record) == {"task", "seed", "effective_seed", "steps"}
    assert (record["task"], record["seed"], record["effective_seed"]) == (episode["task"], 42, 42)
    assert len(record["steps"]) == len(episode["transcript"])
    for mine, gold in zip(record["steps"], episode["transcript"], strict=True):
        assert mine["action"] == gold.get("action")
        assert mine["observation"] == gold["observation"]
        assert mine["valid_actions"] == gold["valid_actions"]
        assert mine["done"] == bool(gold.get("done"))


def test_dump_without_goal_line_and_without_actions(robotouille_data: Path) -> None:
    args = ["env", "dump", "robotouille", "--task", "synchronous/0_cheese_sandwich", "--seed",
            "420", "--data-dir", str(robotouille_data), "--no-goal-line"]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    assert record["effective_seed"] == 421
    (step,) = record["steps"]
    assert step["action"] is None
    assert step["done"] is False
    assert step["observation"].endswith("Do nothing\n")


def test_dump_stops_at_an_invalid_action(robotouille_data: Path, tmp_path: Path) -> None:
    actions = tmp_path / "bad.txt"
    actions.write_text("Do nothing\nFly to the moon\n", encoding="utf-8")
    args = ["env", "dump", "robotouille", "--task", "synchronous/0_cheese_sandwich",
            "--actions", str(actions), "--data-dir", str(robotouille_data)]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code != 0
    assert "action 2 ('Fly to the moon') is not valid" in str(result.exception)


def test_list_prints_one_task_id_per_line(robotouille_data: Path) -> None:
    result = CliRunner().invoke(
        app,
        [
            "env",
            "list",
            "robotouille",
            "--split",
            "asynchronous",
            "--data-dir",
            str(robotouille_data),
        ],
    )
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert len(lines) == 100
    assert lines[0] == "asynchronous/0_cheese_chicken_sandwich/42"


def test_play_takes_numbers_and_actions(robotouille_data: Path) -> None:
    args = ["env", "play", "robotouille", "--task", "synchronous/0_cheese_sandwich", "--seed",
            "42", "--data-dir", str(robotouille_data)]  # fmt: skip
    result = CliRunner().invoke(app, args, input="9\nwhatever\nquit\n")
    assert result.exit_code == 0, result.output
    assert "cheese1 is held by robot1" in result.stdout
    assert "'whatever' is not one of the valid actions" in result.stdout
    assert "[step 1]" in result.stdout


def test_commands_have_help_with_an_example() -> None:
    for verb in ("play", "dump", "list"):
        result = CliRunner().invoke(app, ["env", verb, "robotouille", "--help"])
        assert result.exit_code == 0
        assert "Example: harecap env" in result.stdout
    result = CliRunner().invoke(app, ["data", "fetch", "--help"])
    assert "Example: harecap data fetch robotouille" in result.stdout
