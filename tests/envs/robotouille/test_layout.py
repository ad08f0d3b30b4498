"""Procedural layouts: the seed + 1 retry and the placement rules."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from harecap.envs.robotouille import load_instance, parse_problem
from harecap.envs.robotouille.layout import (
    MAX_RETRIES,
    GenerationError,
    generate_layout,
    name_entities,
    randomize,
)
from harecap.errors import ConfigError


def _problem(stations: int, width: int, height: int) -> Any:
    return parse_problem(
        {
            "version": "1.0.0",
            "width": width,
            "height": height,
            "stations": [{"name": "table", "x": 0, "y": i} for i in range(stations)],
            "items": [],
            "players": [{"name": "robot", "x": 0, "y": 0, "direction": [0, 1]}],
            "goal_description": "g",
            "goal": [],
        },
        source="<test>",
    )


def test_failed_seeds_are_retried_with_the_next_seed(robotouille_data: Path) -> None:
    instance = load_instance(
        "asynchronous/9_onion_potato_soup_and_fried_onion_ring_lettuce_burger_and_onion_"
        "cheese_sandwich",
        126,
        robotouille_data,
    )
    assert instance.requested_seed == 126
    assert instance.failed_seeds == (126, 127)
    assert instance.effective_seed == 128
    assert instance.generator_log == (
        "Encountered error when creating environment with seed 126.\n"
        "No replaceable stations found\n"
        "Encountered error when creating environment with seed 127.\n"
        "No replaceable stations found\n"
        "Successfully created environment with seed 128.\n"
    )


def test_a_layout_that_never_fits_gives_up_with_a_config_error() -> None:
    # Two stations cannot both be reachable on a 1 x 1 grid: every seed fails.
    problem = _problem(2, 1, 1)
    with pytest.raises(GenerationError, match="No replaceable stations found"):
        randomize(problem, 0)
    with pytest.raises(ConfigError, match=f"no valid layout for seeds 5..{5 + MAX_RETRIES - 1}"):
        generate_layout(problem, 5)


def test_no_seed_keeps_the_files_layout(robotouille_data: Path) -> None:
    instance = load_instance("synchronous/0_cheese_sandwich", None, robotouille_data)
    assert instance.effective_seed is None
    assert instance.generator_log == ""
    names = [o.name for o in instance.state.objects]
    assert names[:3] == ["table1", "table2", "table3"]
    assert ("loc", "robot1", "table1") in instance.state.atoms


def test_names_number_each_base_name_in_position_order() -> None:
    problem = _problem(3, 4, 4)
    layout = generate_layout(problem, 7)
    named = name_entities(layout.entities)
    stations = named["stations"]
    assert [(s.x, s.y) for s in stations] == sorted((s.x, s.y) for s in stations)
    tables = [s.name for s in stations if s.name.startswith("table")]
    assert tables == [f"table{i}" for i in range(1, len(tables) + 1)]
    assert named["players"][0].name == "robot1"
