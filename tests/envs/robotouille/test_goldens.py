"""Every upstream capture in the shared goldens is reproduced byte for byte."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from harecap.core import Task
from harecap.envs.robotouille import (
    ROBOTOUILLE_IDS,
    RobotouilleEnv,
    apply,
    is_goal,
    load_instance,
    render,
    valid_actions,
)
from harecap.envs.robotouille.layout import environment_json, generate_layout, name_entities
from harecap.envs.robotouille.problem import load_problem

pytestmark = pytest.mark.shared_data

EXAMPLES = "environments/env_generator/examples"


def _instances(golden: Path) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for split in ("synchronous", "asynchronous"):
        rows += json.loads((golden / f"instances_{split}.json").read_text(encoding="utf-8"))
    return rows


def _episodes(golden: Path) -> list[dict[str, Any]]:
    return [
        json.loads(p.read_text(encoding="utf-8"))
        for p in sorted((golden / "episodes").glob("*.json"))
    ]


def test_goldens_are_complete(robotouille_golden: Path) -> None:
    assert len(_instances(robotouille_golden)) == 100
    assert len(_episodes(robotouille_golden)) == 4
    layouts = json.loads((robotouille_golden / "layouts.json").read_text(encoding="utf-8"))
    assert len(layouts["layouts"]) == 132


def test_initial_observations_and_actions_match_all_instances(
    robotouille_data: Path, robotouille_golden: Path
) -> None:
    mismatches = []
    for row in _instances(robotouille_golden):
        instance = load_instance(row["task"], row["seed"], robotouille_data)
        actions = valid_actions(instance.state)
        text = render(instance.state, actions=actions)
        if (
            text != row["initial_observation"]
            or actions != row["initial_valid_actions"]
            or instance.effective_seed != row["effective_seed"]
        ):
            mismatches.append(f"{row['task']}|{row['seed']}")
    assert mismatches == []


def test_built_environment_json_and_generator_log_match(
    robotouille_data: Path, robotouille_golden: Path
) -> None:
    for row in _instances(robotouille_golden):
        problem = load_problem(
            robotouille_data / EXAMPLES / f"{row['task']}.json", name=row["task"]
        )
        layout = generate_layout(problem, row["seed"])
        built = environment_json(problem, name_entities(layout.entities))
        key = f"{row['task']}|{row['seed']}"
        assert built == row["environment_json_after_build"], key
        assert layout.log == row["generator_log"], key
        assert list(layout.failed_seeds) == row["failed_seeds"], key
        assert layout.effective_seed == row["effective_seed"], key


def test_layouts_match_every_entry(robotouille_data: Path, robotouille_golden: Path) -> None:
    layouts = json.loads((robotouille_golden / "layouts.json").read_text(encoding="utf-8"))
    assert len(layouts["layouts"]) == 132
    for key, (effective, fields) in layouts["layouts"].items():
        task, seed = key.split("|")
        problem = load_problem(robotouille_data / EXAMPLES / f"{task}.json", name=task)
        layout = generate_layout(problem, int(seed))
        named = name_entities(layout.entities)
        mine = {
            fld: [
                [e.name, e.x, e.y, list(e.direction) if e.direction else None]
                for e in named.get(fld, ())
            ]
            for fld in fields
        }
        assert layout.effective_seed == effective, key
        assert mine == fields, key


def _parse_literal(text: str) -> tuple[str, tuple[str, ...]]:
    m = re.fullmatch(r"(\w+)\((.*)\)", text)
    assert m is not None
    return m.group(1), tuple(a.strip() for a in m.group(2).split(",") if a.strip())


def test_goal_conjunction_counts_and_first_disjunct_fit_the_compiled_goal(
    robotouille_data: Path, robotouille_golden: Path
) -> None:
    for row in _instances(robotouille_golden):
        goal = load_instance(row["task"], row["seed"], robotouille_data).goal
        key = f"{row['task']}|{row['seed']}"
        assert goal.n_conjunctions == row["num_goal_conjunctions"], key
        literals = [_parse_literal(t) for t in row["goal_conjunction_0"]]
        assert [p for p, _ in literals] == [lit.predicate for lit in goal.literals], key
        assignment: dict[int, str] = {}
        for (_, args), lit in zip(literals, goal.literals, strict=True):
            for var, name in zip(lit.variables, args, strict=True):
                assert assignment.setdefault(var, name) == name, key
        for var, name in assignment.items():
            assert name in goal.domains[var], key
        values = [(goal.groups[v], name) for v, name in assignment.items()]
        assert len(set(values)) == len(values), key


@pytest.mark.parametrize("name_index", range(4))
def test_episodes_step_by_step(
    robotouille_data: Path, robotouille_golden: Path, name_index: int
) -> None:
    episode = _episodes(robotouille_golden)[name_index]
    state = load_instance(episode["task"], episode["seed"], robotouille_data).state
    for step in episode["transcript"]:
        if step.get("action"):
            state = apply(state, step["action"])
        where = f"{episode['name']} t={step['t']}"
        assert render(state) == step["observation"], where
        assert valid_actions(state) == step["valid_actions"], where
        assert [e.describe() for e in state.effects] == step["special_effects"], where
        if step.get("done") is not None:
            assert is_goal(state) == step["done"], where
    assert is_goal(state) == episode["done"]


@pytest.mark.parametrize("name_index", range(4))
def test_episodes_through_the_env(
    robotouille_data: Path, robotouille_golden: Path, name_index: int
) -> None:
    episode = _episodes(robotouille_golden)[name_index]
    env = RobotouilleEnv(robotouille_data)
    task = Task(id=f"{episode['task']}/{episode['seed']}", env="robotouille", suite="", goal="")
    reset = env.reset(task)
    first = episode["transcript"][0]
    assert reset.observation.text == first["observation"]
    assert list(reset.observation.valid_actions) == first["valid_actions"]
    for step in episode["transcript"][1:]:
        result = env.step(step["action"])
        assert result.info["valid_action"] is True
        assert result.observation.text == step["observation"]
        assert list(result.observation.valid_actions) == step["valid_actions"]
        assert result.terminated == step["done"]
        assert result.info["success"] == step["done"]
        assert result.truncated is False


def test_observation_without_goal_line_ends_like_recaps_copy(
    robotouille_data: Path, robotouille_golden: Path
) -> None:
    row = _instances(robotouille_golden)[0]
    env = RobotouilleEnv(robotouille_data, goal_line=False)
    reset = env.reset(Task(id=f"{row['task']}/{row['seed']}", env="robotouille", suite="", goal=""))
    head, _, _ = row["initial_observation"].rpartition("\n\nGoal: ")
    assert reset.observation.text == head + "\n"
    assert reset.observation.text.endswith("Do nothing\n")
    assert reset.goal == "Prepare a cheese sandwich on a table"


def test_id_syntax_finds_exactly_the_object_names(
    robotouille_data: Path, robotouille_golden: Path
) -> None:
    pattern = re.compile(ROBOTOUILLE_IDS.pattern)
    texts: list[tuple[str, set[str]]] = []
    for row in _instances(robotouille_golden):
        state = load_instance(row["task"], row["seed"], robotouille_data).state
        texts.append((row["initial_observation"], {o.name for o in state.objects}))
    for episode in _episodes(robotouille_golden):
        state = load_instance(episode["task"], episode["seed"], robotouille_data).state
        names = {o.name for o in state.objects}
        texts += [(step["observation"], names) for step in episode["transcript"]]
    for text, names in texts:
        found = {m.group(0) for m in pattern.finditer(text.lower())}
        assert found == names
        for m in pattern.finditer(text.lower()):
            assert m.group(ROBOTOUILLE_IDS.type_group) == re.sub(r"\d+$", "", m.group(0))


def test_in_context_replay_record_is_consistent_with_the_train_instances(
    robotouille_data: Path, robotouille_golden: Path
) -> None:
    # The replay record has no action list, so the 22 observations cannot be replayed here.
    # What can be checked: both train instances (seed 26) build, their layouts match the
    # captured seed-26 layouts (see test_layouts_match_every_entry), and a plan of at most 22
    # steps exists, as the recorded 22-step successful replay implies.
    from harecap.envs.robotouille import search_plan

    record = json.loads(
        (robotouille_golden / "incontext_example_replay_check.json").read_text(encoding="utf-8")
    )
    for task, facts in record.items():
        assert facts["final_done"] is True
        state = load_instance(task, 26, robotouille_data).state
        plan = search_plan(state)
        assert plan.optimal
        assert len(plan.actions) <= facts["n_actions"] == 22
