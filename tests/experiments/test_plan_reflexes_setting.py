"""grounder.plan_reflexes: validation, the config hash, the factory, compose, the CLI flags."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.config import config_hash, identity, load_config
from harecap.core import Observation
from harecap.envs.robotouille import ROBOTOUILLE_IDS
from harecap.errors import ConfigError
from harecap.experiments.experiment import Players, run_experiment
from harecap.experiments.plan import Design, GrounderSettings
from harecap.experiments.stages import harecap_config, with_plan_reflexes
from harecap.rules.factory import GrounderConfig, make_planner
from harecap.rules.library import LibrarySettings, RuleLibrary
from harecap.rules.plan_rule import PlanRule
from harecap.rules.plans import PlanGrounder
from harecap.runs.facts import plan_line
from tests.conftest import HarecapCommand
from tests.experiments.test_run_experiment import BASE, Builder
from tests.runs.test_run_config import write

HARECAP = ["method=harecap", "grounder.kind=exact+rules", "grounder.library=l.json"]
PLAN = PlanRule(
    task_key="bring tomato# to sink#",
    parents=2,
    subtasks=("Move {F0} to {P1}", "place {P0} on {P1}"),
    keys=("move {F0} to {P1}", "place {P0} on {P1}"),
    binders=(("only:robot",),),
    support=3,
)


def library(path: Path, plans: tuple[PlanRule, ...] = (PLAN,)) -> Path:
    settings = LibrarySettings(env="robotouille", id_pattern=ROBOTOUILLE_IDS.pattern)
    RuleLibrary([], settings=settings, plans=plans).save(path)
    return path


def test_hashes_of_configs_without_plan_reflexes_are_unchanged(tmp_path: Path) -> None:
    # Computed before the setting existed: run directories made then still resume.
    assert config_hash(load_config(write(tmp_path))) == "1dc9a2b75a6698c5"
    harecap = load_config(write(tmp_path), HARECAP)
    assert config_hash(harecap) == "4f170609ba4684dc"
    assert "plan_reflexes" not in identity(harecap)["grounder"]
    planned = load_config(write(tmp_path), [*HARECAP, "grounder.plan_reflexes=true"])
    assert identity(planned)["grounder"]["plan_reflexes"] is True
    assert config_hash(planned) != config_hash(harecap)


def test_plan_reflexes_need_a_rule_library(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="plan_reflexes needs a rule library"):
        load_config(write(tmp_path), ["grounder.plan_reflexes=true"])
    cfg = load_config(write(tmp_path), [*HARECAP, "grounder.plan_reflexes=true"])
    assert cfg.display_label == "harecap s=2 +plans"
    assert load_config(write(tmp_path), HARECAP).display_label == "harecap s=2"


def test_make_planner_builds_the_plan_grounder_at_the_support_gate(tmp_path: Path) -> None:
    path = library(tmp_path / "lib.json")
    off = GrounderConfig(kind="rules", library=path)
    assert make_planner(off, ROBOTOUILLE_IDS, env="robotouille") is None
    on = GrounderConfig(kind="rules", library=Path("lib.json"), plan_reflexes=True, min_support=3)
    planner = make_planner(on, ROBOTOUILLE_IDS, base_dir=tmp_path, env="robotouille")
    assert isinstance(planner, PlanGrounder)
    assert planner.min_support == 3
    seen = Observation(text="robot1 is at table1\ntomato1 is at table1\nsink1 is a sink")
    decision = planner.plan("bring tomato1 to sink1", seen)
    assert decision.subtasks == ("Move robot1 to sink1", "place tomato1 on sink1")
    strict = on.model_copy(update={"min_support": 4})
    gated = make_planner(strict, ROBOTOUILLE_IDS, base_dir=tmp_path, env="robotouille")
    assert gated is not None
    assert gated.plan("bring tomato1 to sink1", seen).reason == "below_support"


def test_make_planner_without_plans_abstains_and_refuses_another_env(tmp_path: Path) -> None:
    empty = GrounderConfig(
        kind="rules", library=library(tmp_path / "old.json", ()), plan_reflexes=True
    )
    planner = make_planner(empty, ROBOTOUILLE_IDS, env="robotouille")
    assert planner is not None
    seen = Observation(text="robot1 is at table1\ntomato1 is at table1\nsink1 is a sink")
    assert planner.plan("bring tomato1 to sink1", seen).reason == "no_plan"
    other = GrounderConfig(kind="rules", library=library(tmp_path / "l.json"), plan_reflexes=True)
    with pytest.raises(ConfigError, match="alfworld"):
        make_planner(other, ROBOTOUILLE_IDS, env="alfworld")


def test_experiment_twins_with_plan_reflexes(tmp_path: Path) -> None:
    baseline = load_config(write(tmp_path))
    twin = harecap_config(baseline, library=tmp_path / "l.json", min_support=2)
    planned = with_plan_reflexes(twin)
    assert planned.grounder.plan_reflexes
    assert planned.display_label == "harecap s=2 +plans"
    labelled = harecap_config(baseline, library=tmp_path / "l.json", min_support=2, label="x")
    assert with_plan_reflexes(labelled).display_label == "x +plans"


def test_plan_line() -> None:
    assert plan_line(1, {}) == "plan reflexes reused 1 decomposition"
    assert plan_line(0, {"no_plan": 2, "ambiguous": 1}) == (
        "plan reflexes reused 0 decompositions; declined 3: no_plan 2, ambiguous 1"
    )


def test_cli_flags_need_a_harecap_config(tmp_path: Path, harecap: HarecapCommand) -> None:
    done = harecap("run", write(tmp_path), "--plan-reflexes", "-o", tmp_path / "r")
    assert done.code == 2
    assert "plan_reflexes needs a rule library" in done.err_line


def test_experiment_turns_plan_reflexes_on_in_every_harecap_stage(tmp_path: Path) -> None:
    builder = Builder()
    design = Design(grounder=GrounderSettings(supports=(2,), plan_reflexes=True))
    experiment = run_experiment(BASE, tmp_path / "exp", design, players=Players(build=builder))
    assert [s.label for s in experiment.stages] == [
        "recap", "harecap s=2 +plans", *["harecap s=2 held-out +plans"] * 2
    ]  # fmt: skip
    assert [p.name for p in experiment.run_dirs] == [
        "recap", "harecap-s2-plans", "harecap-s2-heldout-1-plans", "harecap-s2-heldout-2-plans"
    ]  # fmt: skip
    played = [cfg.grounder.plan_reflexes for cfg in builder.configs]
    assert played == [False, False, True, True, True]  # selection, baseline, then the stages
