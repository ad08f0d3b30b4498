"""Fixtures for the Robotouille tests: the upstream domain and small hand-made kitchens."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest

from harecap.envs.robotouille import Domain, State, build_instance, load_domain
from harecap.envs.robotouille.problem import parse_problem

Kitchen = Callable[..., State]


@pytest.fixture(scope="session")
def domain(robotouille_data: Path) -> Domain:
    return load_domain(robotouille_data / "domain" / "robotouille.json")


@pytest.fixture
def kitchen(domain: Domain) -> Kitchen:
    """Build the file's own layout (no randomisation) from a compact description.

    ``stations``: ``[(name, x, y)]`` on row y; ``items``: ``[(name, x, y, [predicates])]``;
    the robot stands at ``robot`` facing up; ``goal``: upstream goal literals.
    """

    def make(
        stations: Sequence[tuple[str, int, int]],
        items: Sequence[tuple[str, int, int, list[str]]] = (),
        containers: Sequence[tuple[str, int, int]] = (),
        *,
        robot: tuple[int, int] = (0, 0),
        goal: Sequence[dict[str, Any]] = (),
        width: int = 6,
        height: int = 3,
    ) -> State:
        data: dict[str, Any] = {
            "version": "1.0.0",
            "width": width,
            "height": height,
            "stations": [{"name": n, "x": x, "y": y} for n, x, y in stations],
            "items": [
                {"name": n, "x": x, "y": y, "stack-level": 0, "predicates": p}
                for n, x, y, p in items
            ],
            "players": [{"name": "robot", "x": robot[0], "y": robot[1], "direction": [0, 1]}],
            "containers": [{"name": n, "x": x, "y": y} for n, x, y in containers],
            "meals": [],
            "goal_description": "test goal",
            "goal": list(goal) or [{"predicate": "isrobot", "args": ["robot"], "ids": [1]}],
        }
        problem = parse_problem(data, source="<test kitchen>", name="test/kitchen")
        return build_instance(domain, problem, None).state

    return make
