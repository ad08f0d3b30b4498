"""Loading the domain and environment files: facts of the upstream data, clear errors."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from harecap.envs.robotouille import load_domain, load_problem, parse_domain, parse_problem
from harecap.envs.robotouille.datafiles import resolve_robotouille_dir, task_path
from harecap.envs.robotouille.domain import DELAYED_TICKS, REPETITIONS
from harecap.errors import ConfigError, DataNotFoundError

DOMAIN = "domain/robotouille.json"


@pytest.fixture(scope="module")
def domain_json(robotouille_data: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((robotouille_data / DOMAIN).read_text(encoding="utf-8"))
    return data


def test_upstream_domain_compiles(robotouille_data: Path) -> None:
    domain = load_domain(robotouille_data / DOMAIN)
    assert domain.object_types == ("station", "item", "player", "container", "meal")
    assert len(domain.predicates) == 42
    assert [a.name for a in domain.actions] == [
        "move", "pick-up-item", "place-item", "pick-up-container", "place-container", "cook",
        "cut", "fry", "fill-pot", "boil-water", "add-to", "fill-bowl", "stack", "unstack", "wait",
    ]  # fmt: skip
    move = domain.actions[0]
    assert move.params == ("p1", "s1", "s2")
    assert move.param_types == ("player", "station", "station")
    assert move.text_format == "Move {0} from {1} to {2}"
    assert domain.actions[-1].params == ()
    assert (DELAYED_TICKS, REPETITIONS) == (4, 3)
    assert domain.predicate("loc").descriptors == ("{0} is at {1}", "{1} is occupied by {0}")


def _domain_error(data: dict[str, Any]) -> str:
    with pytest.raises(ConfigError) as info:
        parse_domain(data, source="d.json")
    return str(info.value)


def test_domain_errors_name_the_file_and_field(domain_json: dict[str, Any]) -> None:
    data = copy.deepcopy(domain_json)
    data["action_defs"][5]["sfx"][0]["duration"] = 3
    assert (
        "d.json: action_defs[5].sfx[0].duration: Extra inputs are not permitted"
        in _domain_error(data)
    )
    data = copy.deepcopy(domain_json)
    data["action_defs"][6]["precons"][1]["predicate"] = "iscuttabel"
    assert (
        _domain_error(data)
        == "d.json: action_defs[6] (cut).precons[1]: unknown predicate 'iscuttabel'"
    )
    data = copy.deepcopy(domain_json)
    data["action_defs"][0]["language_description"] = "Move {p1} to {s3}"
    assert "{s3} is not a parameter of the action" in _domain_error(data)
    data = copy.deepcopy(domain_json)
    data["predicate_defs"][0]["param_types"] = ["stations"]
    assert "predicate_defs[0] (istable).param_types: unknown object type 'stations'" in (
        _domain_error(data)
    )
    data = copy.deepcopy(domain_json)
    del data["action_defs"][2]["precons"]
    assert "d.json: action_defs[2].precons: Field required" in _domain_error(data)


def test_missing_or_broken_files_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="file not found"):
        load_domain(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad\.json: not valid JSON"):
        load_problem(bad)


def test_environment_files_load_sorted_by_position(robotouille_data: Path) -> None:
    path = task_path(robotouille_data, "synchronous/1_lettuce_sandwich")
    problem = load_problem(path, name="synchronous/1_lettuce_sandwich")
    stations = problem.entities["stations"]
    assert [(s.x, s.y) for s in stations] == sorted((s.x, s.y) for s in stations)
    assert problem.goal_description == "Prepare a lettuce sandwich on a table"
    assert problem.goal[3].args == ("bread", "cheese")
    assert problem.goal[3].ids == (4, 3)
    assert "containers" not in problem.entities


def _problem(**changes: Any) -> dict[str, Any]:
    data: dict[str, Any] = {
        "version": "1.0.0", "width": 3, "height": 3,
        "stations": [{"name": "table", "x": 0, "y": 1}],
        "items": [{"name": "bread", "x": 0, "y": 1, "stack-level": 0}],
        "players": [{"name": "robot", "x": 0, "y": 0, "direction": [0, 1]}],
        "goal_description": "g", "goal": [],
    }  # fmt: skip
    data.update(changes)
    return data


def test_environment_errors_name_the_file_and_field() -> None:
    cases = [
        (_problem(stations=[{"name": "tabel", "x": 0, "y": 1}]),
         "e.json: stations[0].name: unknown station 'tabel' (known: board, stove, table"),
        (_problem(items=[{"name": "item", "x": 0, "y": 1, "stack-level": 0}]),
         "e.json: items[0].name: wildcard name 'item' is not supported"),
        (_problem(goal=[{"predicate": "iscut", "args": ["bread"], "ids": ["a"]}]),
         "e.json: goal[0].ids[0]: non-numeric id 'a' is not supported"),
        (_problem(goal=[{"predicate": "iscut", "args": ["bred"], "ids": [1]}]),
         "e.json: goal[0].args[0]: unknown base name 'bred'"),
        (_problem(width=0), "e.json: width: Input should be greater than 0"),
        (_problem(colour="red"), "e.json: colour: Extra inputs are not permitted"),
        (_problem(items=[{"name": "bread", "x": 0, "y": 1}]),
         "e.json: items[0].stack-level: Field required"),
    ]  # fmt: skip
    for data, message in cases:
        with pytest.raises(ConfigError) as info:
            parse_problem(data, source="e.json")
        assert message in str(info.value)


def test_missing_data_names_both_fixes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("HARECAP_DATA_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    with pytest.raises(DataNotFoundError) as info:
        resolve_robotouille_dir(None)
    message = str(info.value)
    assert "--data-dir" in message
    assert "HARECAP_DATA_DIR" in message
    assert "harecap data fetch robotouille" in message
    with pytest.raises(DataNotFoundError, match="harecap data fetch robotouille"):
        resolve_robotouille_dir(tmp_path)


def test_data_dir_variable_may_point_at_a_parent_folder(
    robotouille_data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HARECAP_DATA_DIR", str(robotouille_data))
    assert resolve_robotouille_dir(None) == robotouille_data
    parent = tmp_path / "data"
    (parent / "robotouille" / "domain").mkdir(parents=True)
    (parent / "robotouille" / DOMAIN).write_bytes((robotouille_data / DOMAIN).read_bytes())
    monkeypatch.setenv("HARECAP_DATA_DIR", str(parent))
    assert resolve_robotouille_dir(None) == parent / "robotouille"


def test_unknown_task_names_the_path(robotouille_data: Path) -> None:
    with pytest.raises(DataNotFoundError, match="no Robotouille task 'synchronous/99_x'"):
        task_path(robotouille_data, "synchronous/99_x")
