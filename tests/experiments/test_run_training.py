"""Libraries learned away from the evaluation: source tasks and the experiment stages."""

from __future__ import annotations

import json
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harecap.cli import app, main
from harecap.config import RunConfig, config_from_data
from harecap.core import Task
from harecap.errors import ConfigError
from harecap.experiments.experiment import run_experiment
from harecap.experiments.library_audit import audit_experiment, audit_markdown
from harecap.experiments.plan import Calibration, Design, GrounderSettings, Library
from harecap.experiments.stages import certify_plan
from harecap.experiments.training import calibration_tasks, source_tasks
from harecap.rules import load_library
from harecap.runs.tasks import suite_tasks

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
PLANS = CONFIGS / "experiments"
runner = CliRunner()


def _robotouille(data: Path, tasks: list[str], seeds: list[int] | None = None) -> RunConfig:
    return config_from_data(
        {
            "env": {"kind": "robotouille", "data_dir": str(data), "goal_line": False},
            "suite": {"name": "robotouille/synchronous", "tasks": tasks, "seeds": seeds or []},
            "model": {"kind": "sim", "robotouille_dir": str(data)},
            "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
            "grounder": {"kind": "exact"},
            "workers": 1,
        }
    )


def _alfworld(suite: str, data: Path | None = None) -> RunConfig:
    env = {"kind": "alfworld", **({"data_dir": str(data)} if data else {})}
    return config_from_data(
        {
            "env": env,
            "suite": {"name": suite},
            "model": {"kind": "sim"},
            "agent": {"kind": "recap", "prompt_pack": "alfworld"},
            "grounder": {"kind": "none"},
        }
    )


def test_robotouille_train_source_is_the_train_task_at_non_evaluation_seeds(
    robotouille_data: Path,
) -> None:
    cfg = _robotouille(robotouille_data, ["synchronous/[0-4]_*"])
    evaluation = suite_tasks(cfg)
    tasks = source_tasks(cfg, "train", 20, evaluation=evaluation)
    assert len(tasks) == 20
    assert {t.suite for t in tasks} == {"robotouille/synchronous_train"}
    seeds = [t.seed for t in tasks]
    assert seeds[0] == 26
    assert 42 not in seeds
    assert len(set(seeds)) == 20
    assert tasks[1].id == "synchronous_train/0_cheese_onion_sandwich/27"
    assert tasks[1].max_steps == 88  # 22 steps x 4, the train suite's own budget


def test_seeds_source_plays_the_evaluated_recipes_at_other_seeds(robotouille_data: Path) -> None:
    cfg = _robotouille(robotouille_data, ["synchronous/[0-1]_*"])
    evaluation = suite_tasks(cfg)
    tasks = source_tasks(cfg, "seeds", 3, evaluation=evaluation)
    names = Counter(str(t.meta["task_name"]) for t in tasks)
    assert names == {"synchronous/0_cheese_sandwich": 3, "synchronous/1_lettuce_sandwich": 3}
    assert not {t.id for t in tasks} & {t.id for t in evaluation}
    assert {t.suite for t in tasks} == {"robotouille/synchronous@seeds"}


def test_alfworld_train_games_spread_over_task_types(alfworld_data: Path) -> None:
    cfg = _alfworld("alfworld/eval_out_of_distribution", alfworld_data)
    games = source_tasks(cfg, "train", 12, evaluation=suite_tasks(cfg))
    assert len(games) == 12
    assert {g.suite for g in games} == {"alfworld/train"}
    assert len({g.meta["task_type"] for g in games}) == 6


def test_a_source_that_is_the_evaluation_is_refused(alfworld_engine: None) -> None:
    cfg = _alfworld("alfworld/tiny")
    with pytest.raises(ConfigError, match="also evaluated"):
        source_tasks(cfg, "train", 3, evaluation=suite_tasks(cfg))
    with pytest.raises(ConfigError, match="ALFWorld has no seeds"):
        source_tasks(cfg, "seeds", 3, evaluation=[])
    with pytest.raises(ConfigError, match=">= 1"):
        source_tasks(cfg, "train", 0, evaluation=[])


@pytest.mark.slow
def test_experiment_learns_a_library_on_other_seeds_and_plays_with_it(
    robotouille_data: Path, tmp_path: Path
) -> None:
    cfg = _robotouille(robotouille_data, ["synchronous/0_*"], seeds=[42, 84])
    libraries = (Library(source="in_sample"), Library(source="seeds", size=2))
    design = Design(libraries=libraries, grounder=GrounderSettings(supports=(1,)))
    done = run_experiment(cfg, tmp_path, design)
    labels = [s.label for s in done.stages]
    assert labels == ["recap", "harecap s=1", "recap (seeds tasks)", "harecap s=1 seeds-library"]
    source = done.stages[2]
    assert sorted(r.task_id for r in source.results) == [
        "synchronous/0_cheese_sandwich/26",
        "synchronous/0_cheese_sandwich/27",
    ]
    library = load_library(tmp_path / "rules" / "seeds.json")
    learned = {e.split("@")[0] for rule in library for e in rule.episodes}
    assert learned
    assert all("/26" in e or "/27" in e for e in learned)  # never an evaluated episode
    heads = [
        json.loads(p.read_text().splitlines()[0])
        for p in (tmp_path / "harecap-s1-seeds" / "episodes").glob("*.jsonl")
    ]
    assert sorted(h["task_id"] for h in heads) == [
        "synchronous/0_cheese_sandwich/42",
        "synchronous/0_cheese_sandwich/84",
    ]
    audits = {a.label: a for a in audit_experiment(done)}
    assert set(audits) == {"harecap s=1", "harecap s=1 seeds-library"}
    in_sample = audits["harecap s=1"]
    assert in_sample.leaf_calls == audits["harecap s=1 seeds-library"].leaf_calls > 0
    assert in_sample.fired > 0
    assert "| harecap s=1 seeds-library | 1 |" in audit_markdown(list(audits.values()))


def _evaluated(seeds: list[int]) -> list[Task]:
    return [
        Task(
            id=f"synchronous/{name}/{seed}",
            env="robotouille",
            suite="robotouille/synchronous",
            goal="g",
            seed=seed,
            meta={"task_name": f"synchronous/{name}"},
        )
        for name in ("0_cheese_sandwich", "1_lettuce_sandwich")
        for seed in seeds
    ]


def test_calibration_seeds_avoid_the_evaluation_and_the_library_source(tmp_path: Path) -> None:
    cfg = _robotouille(tmp_path, ["synchronous/[0-1]_*"])
    evaluation = _evaluated([42, 27])  # 27: an evaluation seed given by the user
    sources = [replace(t, seed=s, id=f"x/{s}") for t in evaluation[:1] for s in (26, 28)]
    tasks = calibration_tasks(cfg, 3, evaluation=evaluation, source=sources)
    assert [t.id for t in tasks] == [
        f"synchronous/{name}/{seed}"
        for name in ("0_cheese_sandwich", "1_lettuce_sandwich")
        for seed in (29, 30, 31)
    ]
    assert {t.suite for t in tasks} == {"robotouille/synchronous@calibration"}
    played = {t.seed for t in (*evaluation, *sources)}
    assert not played & {t.seed for t in tasks}
    with pytest.raises(ConfigError, match=r"calibration\.size must be >= 1"):
        calibration_tasks(cfg, 0, evaluation=evaluation)


def test_certify_is_refused_on_alfworld() -> None:
    with pytest.raises(ConfigError, match="ALFWorld games have none"):
        calibration_tasks(_alfworld("alfworld/tiny"), 3, evaluation=[])


def test_certify_plan_names_one_certified_stage_per_threshold() -> None:
    rules = Path("rules")
    design = Design(
        libraries=(Library(source="in_sample"), Library(source="seeds")),
        grounder=GrounderSettings(supports=(1, 2)),
        calibration=Calibration(max_error=0.01, pool="action_key"),
    )
    plan = certify_plan(design, rules)
    assert [(s.name, s.label, s.library, s.calibrated, s.min_support) for s in plan] == [
        ("harecap-s1-seeds-certified", "harecap s=1 seeds-library certified 0.01",
         rules / "seeds.json", rules / "seeds-cal-s1.json", 1),
        ("harecap-s2-seeds-certified", "harecap s=2 seeds-library certified 0.01",
         rules / "seeds.json", rules / "seeds-cal-s2.json", 2),
    ]  # fmt: skip
    assert plan[0].certify == {"max_error": 0.01, "pool": "action_key"}
    in_sample_only = Design(
        grounder=GrounderSettings(supports=(2,)), calibration=Calibration(max_error=0.05)
    )
    (in_sample,) = certify_plan(in_sample_only, rules)
    assert (in_sample.name, in_sample.library) == ("harecap-s2-certified", rules / "all.json")


def test_experiment_refuses_certify_before_playing_anything(
    alfworld_engine: None, tmp_path: Path
) -> None:
    design = Design(calibration=Calibration(max_error=0.01))
    with pytest.raises(ConfigError, match="ALFWorld games have none"):
        run_experiment(_alfworld("alfworld/tiny"), tmp_path, design)
    assert not list(tmp_path.iterdir())


def test_experiment_certify_calibrates_away_from_the_evaluation_and_reports_risk(
    robotouille_data: Path, tmp_path: Path
) -> None:
    out = tmp_path / "exp"
    args = [
        "experiment", str(PLANS / "default.yaml"), "--model", "sim",
        "--set", f"baseline.env.data_dir={robotouille_data}",
        "--set", f"baseline.model.robotouille_dir={robotouille_data}",
        "--tasks", "synchronous/0_*", "--limit", "1", "--set", "grounder.supports=[1]",
        "--set", 'libraries=[{"source": "in_sample"}, {"source": "seeds", "size": 1}]',
        "--set", 'calibration={"max_error": 0.5, "pool": "library", "size": 2}',
        "-w", "2", "-o", str(out), "-q",
    ]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    calibration = sorted(p.name for p in (out / "recap-calibration" / "episodes").iterdir())
    assert calibration == [  # neither the evaluation seed (42) nor the source seed (26)
        "synchronous__0_cheese_sandwich__27.jsonl",
        "synchronous__0_cheese_sandwich__28.jsonl",
    ]
    calibrated = load_library(out / "rules" / "seeds-cal-s1.json")
    assert sum(r.checks for r in calibrated) > 0
    (head,) = [
        json.loads(p.read_text().splitlines()[0])
        for p in (out / "harecap-s1-seeds-certified" / "episodes").glob("*.jsonl")
    ]
    assert head["task_id"] == "synchronous/0_cheese_sandwich/42"
    grounder = head["settings"]["grounder"]
    assert grounder["certify"]["max_error"] == 0.5
    assert grounder["certify"]["pool"] == "library"
    assert grounder["library"].endswith("seeds-cal-s1.json")
    report = (out / "report" / "report.md").read_text()
    assert "risk-coverage" in report
    assert "harecap s=1 seeds-library certified 0.5" in report


def test_experiment_certify_on_alfworld_exits_2(
    tmp_path: Path,
    alfworld_engine: None,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = ["experiment", str(PLANS / "default.yaml"),
            "--set", f"baseline={CONFIGS / 'demo-alfworld.yaml'}",
            "--set", "calibration.max_error=0.01", "-o", str(tmp_path / "exp"), "-q"]  # fmt: skip
    monkeypatch.setattr(sys, "argv", ["harecap", *args])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    assert "ALFWorld games have none" in " ".join(capsys.readouterr().err.split())
    assert not (tmp_path / "exp").exists()
