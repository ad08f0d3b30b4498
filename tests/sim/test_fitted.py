"""The fitted profiles: what they were fitted to, and that each benchmark gets its own rates."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from harecap.envs.robotouille import RobotouilleEnv, load_suite
from harecap.report.published import published
from harecap.sim import SimConfig, SimModel
from harecap.sim.config import FITTED, PROFILES

Play = Callable[..., Any]
TARGETS = Path(__file__).resolve().parents[2] / "benchmarks" / "sim_fit_targets.json"


def _targets() -> dict[str, object]:
    document: dict[str, object] = json.loads(TARGETS.read_text("utf-8"))
    return document


def test_the_fit_targets_hold_no_harecap_number() -> None:
    models = _targets()["models"]
    assert isinstance(models, dict)
    paper = {
        (p.table, p.model, p.suite, p.method, p.support, p.scope, p.metric): p.value
        for p in published()
    }
    harecap_values = {v for k, v in paper.items() if k[3] == "harecap"}
    rows = [(model, row) for model, listed in models.items() for row in listed]
    assert len(rows) == sum(1 for k in paper if k[3] == "recap")  # every ReCAP row, no other
    for model, row in rows:
        assert row["method"] == "recap", row
        key = (row["table"], model, row["suite"], "recap", row["support"], row["scope"])
        assert paper[(*key, row["metric"])] == row["value"], row  # the paper's own value
        assert row["value"] not in harecap_values, row


def test_the_fit_targets_library_is_the_papers() -> None:
    library = _targets()["library"]
    assert isinstance(library, dict)
    assert (library["rules"], library["source_trajectories"]) == (329, 121)


def test_every_fitted_profile_is_a_profile_with_rates_per_benchmark() -> None:
    assert set(FITTED) == {"qwen3.5-27b", "qwen3.5-9b", "gemma4-26b"} <= set(PROFILES)
    for name, by_benchmark in FITTED.items():
        config = SimConfig(profile=name)
        for benchmark, overrides in by_benchmark.items():
            rates = config.effective_rates(benchmark)
            given = overrides.model_dump(exclude_none=True)
            assert {k: getattr(rates, k) for k in given} == given
            assert rates.flat_drift == PROFILES["default"].flat_drift  # the fit sees ReCAP only
        assert config.effective_rates() == PROFILES["default"]


def test_a_users_rate_wins_over_the_fitted_one() -> None:
    config = SimConfig(profile="qwen3.5-27b", rates={"detour": 0.5})
    assert config.effective_rates("robotouille/asynchronous").detour == 0.5


@pytest.mark.parametrize("split", ["synchronous", "asynchronous"])
def test_a_fitted_profile_plays_a_robotouille_split_with_that_splits_rates(
    play: Play, sim_factory: Callable[..., SimModel], robotouille_data: Path, split: str
) -> None:
    benchmark = f"robotouille/{split}"
    fitted = FITTED["qwen3.5-27b"][benchmark]  # type: ignore[index]
    task = load_suite(benchmark, robotouille_data)[1]  # task 0 at seed 84: short, and it slips
    by_profile = play(sim_factory(profile="qwen3.5-27b"), RobotouilleEnv(robotouille_data), task)
    by_rates = play(
        sim_factory(rates=fitted.model_dump(exclude_none=True)),
        RobotouilleEnv(robotouille_data),
        task,
    )
    plain = play(sim_factory(), RobotouilleEnv(robotouille_data), task)
    replies = [c.raw for c in by_profile.calls]
    assert replies == [c.raw for c in by_rates.calls]
    assert by_profile.calls[0].model == "sim:qwen3.5-27b"
    assert replies != [c.raw for c in plain.calls]
