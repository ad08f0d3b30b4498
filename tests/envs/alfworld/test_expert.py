from __future__ import annotations

import json
from pathlib import Path

import pytest

from harecap.core import Task
from harecap.envs.alfworld import AlfworldEnv, find_task, walkthrough
from harecap.envs.alfworld.games import game_path
from harecap.errors import ConfigError


def test_walkthrough_without_an_env_plans_with_a_temporary_engine(
    tiny_tasks: dict[str, Task],
) -> None:
    task = tiny_tasks["look_at_obj_in_light"]
    assert walkthrough(task) == [
        "go to countertop 2",
        "take book 1 from countertop 2",
        "go to sidetable 1",
        "use desklamp 1",
    ]


def _copy_with(task: Task, root: Path, **changes: object) -> Task:
    folder = root / "copy-0" / "trial_0"
    folder.mkdir(parents=True)
    data = json.loads(game_path(task).read_text(encoding="utf-8")) | changes
    (folder / "game.tw-pddl").write_text(json.dumps(data), encoding="utf-8")
    return find_task(str(folder))


def test_a_stored_walkthrough_is_used_and_translated(
    tiny_tasks: dict[str, Task], tmp_path: Path
) -> None:
    stored = ["go to sidetable 1", "take apple 1 from sidetable 1", "move apple 1 to fridge 1"]
    task = _copy_with(tiny_tasks["pick_two_obj_and_place"], tmp_path, walkthrough=stored)
    assert walkthrough(task) == [*stored[:2], "put apple 1 in/on fridge 1"]
    assert walkthrough(task, dialect="move") == stored


HOT_AND_COLD = """(define (problem hot_and_cold) (:domain alfred)
 (:objects agent1 - agent AppleType KnifeType ButterKnifeType - otype
  FridgeType MicrowaveType SinkBasinType - rtype Apple_bar_a - object
  Fridge_bar_a Microwave_bar_a - receptacle loc_bar_0 loc_bar_1 loc_bar_2 - location)
 (:init (atLocation agent1 loc_bar_0)
  (receptacleAtLocation Fridge_bar_a loc_bar_1) (receptacleType Fridge_bar_a FridgeType)
  (receptacleAtLocation Microwave_bar_a loc_bar_2) (receptacleType Microwave_bar_a MicrowaveType)
  (objectType Apple_bar_a AppleType) (inReceptacle Apple_bar_a Fridge_bar_a)
  (objectAtLocation Apple_bar_a loc_bar_1)
  (pickupable Apple_bar_a) (heatable Apple_bar_a) (coolable Apple_bar_a))
 (:goal (exists (?o - object) (and (isHot ?o) (isCool ?o)))))
"""


def test_an_unsolvable_game_has_no_walkthrough(tiny_tasks: dict[str, Task], tmp_path: Path) -> None:
    original = tiny_tasks["pick_heat_then_place_in_recep"]
    # Hot and cool at once: heating undoes cooling, which only the search notices.
    task = _copy_with(original, tmp_path / "a", pddl_problem=HOT_AND_COLD)
    with pytest.raises(ConfigError, match="the planner found no plan"):
        walkthrough(task)
    # No apple may go in a cabinet: the translator already sees that the goal is out of reach.
    problem = json.loads(game_path(original).read_text(encoding="utf-8"))["pddl_problem"]
    no_room = problem.replace("(canContain CabinetType AppleType)", "")
    task = _copy_with(original, tmp_path / "b", pddl_problem=no_room)
    with pytest.raises(ConfigError, match="found its goal unreachable"):
        walkthrough(task)


def test_a_game_won_at_the_start_has_an_empty_walkthrough(
    tiny_tasks: dict[str, Task], tmp_path: Path
) -> None:
    original = tiny_tasks["pick_and_place_simple"]
    problem = json.loads(game_path(original).read_text(encoding="utf-8"))["pddl_problem"]
    placed = problem.replace(
        "(inReceptacle Mug_bar_a Cabinet_bar_a)", "(inReceptacle Mug_bar_a SideTable_bar_a)"
    )
    task = _copy_with(original, tmp_path, pddl_problem=placed)
    assert walkthrough(task) == []


@pytest.mark.slow
def test_expert_wins_one_real_game_of_each_type(
    small_real_games: dict[int, Task], alfworld_data: Path
) -> None:
    assert sorted(small_real_games) == [1, 2, 3, 4, 5, 6]
    with AlfworldEnv(alfworld_data) as env:
        for task in small_real_games.values():
            plan = walkthrough(task, alfworld_data, env=env)
            assert not env.reset(task).info["success"]
            for action in plan:
                step = env.step(action)
                assert step.info["valid_action"], (task.id, action)
            assert step.terminated, task.id
            assert step.info["success"], task.id
