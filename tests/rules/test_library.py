from __future__ import annotations

import json
from pathlib import Path

import pytest

from harecap.errors import ConfigError
from harecap.rules import LibrarySettings, Rule, RuleLibrary, load_library

RULES = [
    Rule(
        task_key="pick up bread#",
        action_key="pick up bread# from table# using robot#",
        support=2,
        episodes=("ep1", "ep2"),
        examples=(("pick up bread1", "Pick up bread1 from table2 using robot1"),),
        binding=(0,),
    ),
    Rule(task_key="cut onion#", action_key="cut onion# on board# using robot#", support=5),
    Rule(task_key="cut onion#", action_key="cut onion# on table# using robot#", support=1),
]
SETTINGS = LibrarySettings(env="robotouille", id_pattern=r"\b([a-z]+)(\d+)\b", source_runs=("r",))


def library() -> RuleLibrary:
    return RuleLibrary(RULES, settings=SETTINGS, stats={"episodes": 3})


def test_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "lib.json"
    library().save(path)
    loaded = load_library(path)
    assert loaded.rules == library().rules
    assert loaded.settings == SETTINGS
    assert dict(loaded.stats) == {"episodes": 3}
    assert [p.name for p in path.parent.iterdir()] == ["lib.json"]


def test_file_is_stable_and_one_rule_per_line(tmp_path: Path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    library().save(a)
    RuleLibrary(list(reversed(RULES)), settings=SETTINGS, stats={"episodes": 3}).save(b)
    text = a.read_text(encoding="utf-8")
    assert text == b.read_text(encoding="utf-8")
    rule_lines = [line for line in text.splitlines() if '"task_key"' in line]
    assert len(rule_lines) == 3
    assert [json.loads(line.rstrip(","))["task_key"] for line in rule_lines] == [
        "cut onion#",
        "cut onion#",
        "pick up bread#",
    ]
    data = json.loads(text)
    assert list(data) == ["format", "version", "settings", "stats", "rules"]
    assert list(data["rules"][0]) == sorted(data["rules"][0])
    assert data["rules"][2]["id"] == RULES[0].id


def test_save_replaces_an_existing_file(tmp_path: Path) -> None:
    path = tmp_path / "lib.json"
    library().save(path)
    RuleLibrary([]).save(path)
    assert len(load_library(path)) == 0


def test_index_by_task_key() -> None:
    lib = library()
    assert [r.support for r in lib.for_task("cut onion#")] == [5, 1]
    assert lib.for_task("nothing") == ()
    assert lib.get(RULES[0].id) == RULES[0]
    assert lib.task_keys == ("cut onion#", "pick up bread#")
    assert [r.support for r in lib.top(2)] == [5, 2]
    assert repr(lib) == "RuleLibrary(3 rules, 2 task keys)"


def test_duplicate_rules_are_refused() -> None:
    with pytest.raises(ConfigError, match="appears twice"):
        RuleLibrary([RULES[1], RULES[1]])


def _saved(tmp_path: Path) -> tuple[Path, dict[str, object]]:
    path = tmp_path / "lib.json"
    library().save(path)
    return path, json.loads(path.read_text(encoding="utf-8"))


def _write(path: Path, data: object) -> Path:
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"missing\.json: no such rule library"):
        load_library(tmp_path / "missing.json")


def test_corrupt_json(tmp_path: Path) -> None:
    path, _ = _saved(tmp_path)
    path.write_text(path.read_text(encoding="utf-8")[:-40], encoding="utf-8")
    with pytest.raises(ConfigError, match=r"lib\.json: not valid JSON at line \d+"):
        load_library(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(format="something"), "not a harecap rule library"),
        (lambda d: d.update(version=2), "version 2 is not supported"),
        (lambda d: d["rules"][0].update(support="many"), r"rules\.0\.support"),
        (lambda d: d["rules"][0].update(extra=1), r"rules\.0\.extra"),
        (lambda d: d["rules"][0].pop("task_key"), r"rules\.0\.task_key"),
        (lambda d: d["settings"].update(id_type_group="x"), r"settings\.id_type_group"),
        (lambda d: d["rules"][0].update(task_key="cut tomato#"), "keys hash to"),
        (lambda d: d["rules"][2].update(support=7), "support 7 but lists 2 episodes"),
        (lambda d: d["rules"].append(dict(d["rules"][0])), "appears twice"),
    ],
)
def test_invalid_files_fail_clearly(tmp_path: Path, change: object, message: str) -> None:
    path, data = _saved(tmp_path)
    change(data)  # type: ignore[operator]
    with pytest.raises(ConfigError, match=message) as error:
        load_library(_write(path, data))
    assert str(path) in str(error.value)


def test_not_an_object(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not a harecap rule library"):
        load_library(_write(tmp_path / "lib.json", [1, 2]))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace('"support": 5', '"support": ' + "9" * 5001), "too many digits"),
        (lambda t: t.replace('"support": 5', '"support": ' + "[" * 100_000), "nested too deeply"),
        (lambda t: t.replace('"support": 5', f'"support": {10**400}'), r"rules\.\d+\.support"),
        (lambda t: t.replace('"support": 5', f'"support": 5, "checks": {10**30}'), "checks"),
        (lambda t: t.replace('"episodes": 3', f'"episodes": {10**400}'), r"stats\.episodes"),
        (lambda t: t.replace('"binding": [0]', f'"binding": [{10**40}]'), r"binding"),
    ],
    ids=["5001_digits", "deep_nesting", "support_10e400", "checks", "stats", "binding"],
)
def test_hostile_numbers_and_nesting_are_one_clear_error(
    tmp_path: Path, edit: object, message: str
) -> None:
    path, _ = _saved(tmp_path)
    text = path.read_text(encoding="utf-8")
    hostile = edit(text)  # type: ignore[operator]
    assert hostile != text
    path.write_text(hostile, encoding="utf-8")
    with pytest.raises(ConfigError, match=message) as error:
        load_library(path)
    assert "\n" not in str(error.value)
    assert "9" * 50 not in str(error.value)  # the hostile value is not echoed
