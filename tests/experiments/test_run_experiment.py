"""The experiment protocol: baseline, libraries, thresholds, held-out folds, resume."""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import pytest

from harecap.config import RunConfig, config_from_data
from harecap.core import ChatModel, Task
from harecap.errors import ConfigError
from harecap.experiments.demo import demo_parts
from harecap.experiments.experiment import Players, run_experiment
from harecap.experiments.plan import Design, GrounderSettings, LibrarySettings
from harecap.experiments.stages import assign_folds, harecap_config
from harecap.report.build import build_report
from harecap.rules import load_library
from harecap.runs.components import Components
from harecap.runs.compose import library_hash
from harecap.runs.episode import RunHeader, episode_id
from harecap.runs.tasks import select_tasks
from harecap.testing import WALK_IDS, StepAgent, WalkEnv, WalkModel, walk_tasks
from harecap.trajectory import Recorder

TASKS = walk_tasks(6, target=2)
BASE = config_from_data(
    {
        "env": {"kind": "robotouille"},
        "suite": {"name": "robotouille/walk", "limit": 6},
        "model": {"kind": "scripted", "model": "walk-model"},
        "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
        "grounder": {"kind": "exact"},
    }
)


def supports(*m: int) -> Design:
    """The default design (in-sample and held-out libraries) at these thresholds."""
    return Design(grounder=GrounderSettings(supports=m))


class Builder:
    """Builds a stage's parts from its config, as the composition root does, with doubles."""

    def __init__(self) -> None:
        self.model = WalkModel()
        self.configs: list[RunConfig] = []

    def __call__(self, cfg: RunConfig) -> Components:
        self.configs.append(cfg)
        s = cfg.suite
        tasks = select_tasks(TASKS, include=s.tasks, exclude=s.exclude, limit=s.limit)

        def make_agent(m: ChatModel, recorder: Recorder, task: Task, k: int) -> StepAgent:
            return StepAgent(
                m, recorder, episode_id=episode_id(task.id, k), node_task="go on: {action}"
            )

        settings: dict[str, Any] = {
            "label": cfg.display_label,
            "grounder": cfg.grounder.model_dump(mode="json"),
        }
        return Components(
            tasks=tasks,
            model=self.model,
            make_env=lambda: WalkEnv(named=True),
            make_agent=make_agent,
            header=RunHeader(
                method=cfg.method, model="walk-model", id_syntax=WALK_IDS, settings=settings
            ),
            library_hash=library_hash(cfg),
        )


def test_experiment_plays_every_stage_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "exp"
    builder = Builder()
    experiment = run_experiment(BASE, out, supports(1, 2), players=Players(build=builder))
    labels = [stage.label for stage in experiment.stages]
    assert labels == ["recap", "harecap s=1", "harecap s=2", *["harecap s=2 held-out"] * 2]
    assert [p.name for p in experiment.run_dirs] == [
        "recap", "harecap-s1", "harecap-s2", "harecap-s2-heldout-1", "harecap-s2-heldout-2"
    ]  # fmt: skip
    assert all(len(s.results) == 6 for s in experiment.stages[:3])

    everything = load_library(out / "rules" / "all.json")
    assert [(r.task_key, r.action_key, r.support) for r in everything.rules] == [
        ("go on step to cell#", "step to cell#", 6)
    ]
    fold1 = load_library(out / "rules" / "fold1.json")
    assert fold1.rules[0].support == 3

    harecap = builder.configs[2]
    assert (harecap.method, harecap.grounder.kind, harecap.grounder.min_support) == (
        "harecap", "exact+rules", 1
    )  # fmt: skip
    first, second = builder.configs[4], builder.configs[5]
    assert first.grounder.library == out / "rules" / "fold2.json"  # the other fold's rules
    assert second.grounder.library == out / "rules" / "fold1.json"
    assert set(first.suite.tasks).isdisjoint(second.suite.tasks)
    assert sorted((*first.suite.tasks, *second.suite.tasks)) == sorted(t.id for t in TASKS)

    report = build_report(experiment.run_dirs)
    groups = {g.label: len(g.rows) for g in report.groups}
    assert groups == {"recap": 6, "harecap s=1": 6, "harecap s=2": 6, "harecap s=2 held-out": 6}

    calls = builder.model.calls
    run_experiment(BASE, out, supports(1, 2), players=Players(build=Builder()))
    again = Builder()
    run_experiment(BASE, out, supports(1, 2), players=Players(build=again))
    assert again.model.calls == 0  # everything resumed
    assert calls == builder.model.calls
    manifest = json.loads((out / "harecap-s2" / "manifest.json").read_text())
    assert manifest["library_hash"] == library_hash(harecap)


def test_experiment_learns_every_library_with_its_key_settings(tmp_path: Path) -> None:
    out = tmp_path / "exp"
    keys = LibrarySettings(typed_ids=False, type_words=True)
    design = Design(grounder=GrounderSettings(supports=(2,)), library=keys)
    run_experiment(BASE, out, design, players=Players(build=Builder()))
    for name in ("all", "fold1", "fold2"):
        settings = load_library(out / "rules" / f"{name}.json").settings
        assert (settings.typed_ids, settings.type_words) == (False, True)


def test_a_stage_of_its_own_tasks_gives_the_runner_a_factory_worker_processes_can_call() -> None:
    from harecap.experiments.experiment import _parts
    from harecap.runs.compose import build_components

    parts, factory = _parts(BASE, None, TASKS[:2])
    assert parts is None  # parts built by the caller would play in threads only
    restored = pickle.loads(pickle.dumps(factory))  # the process executor sends it to workers
    assert (restored.func, restored.keywords) == (build_components, {"tasks": tuple(TASKS[:2])})
    built, none = _parts(BASE, Builder(), TASKS[:2])
    assert none is None
    assert built is not None
    assert built.tasks == tuple(TASKS[:2])


def test_experiment_needs_a_recap_baseline(tmp_path: Path) -> None:
    cfg = harecap_config(BASE, library=tmp_path / "l.json", min_support=2)
    with pytest.raises(ConfigError, match="starts from a ReCAP config"):
        run_experiment(cfg, tmp_path, players=Players(build=Builder()))


def test_harecap_twin_keeps_everything_but_the_grounder() -> None:
    twin = harecap_config(BASE, library=Path("lib.json"), min_support=4)
    assert twin.display_label == "harecap s=4"
    base, other = BASE.model_dump(), twin.model_dump()
    assert {k for k in base if base[k] != other[k]} == {"method", "grounder"}
    alfworld = BASE.model_copy(
        update={"grounder": BASE.grounder.model_copy(update={"kind": "none"})}
    )
    assert harecap_config(alfworld, library=Path("l"), min_support=2).grounder.kind == "rules"


def test_folds_alternate_within_each_task_type() -> None:
    tasks = [
        Task(id=f"{name}/{seed}", env="robotouille", suite="s", goal="g", seed=seed,
             meta={"task_name": name})
        for name in ("sync/0_a", "sync/1_b") for seed in (42, 84, 126)
    ]  # fmt: skip
    folds = assign_folds(tasks)
    assert [folds[t.id] for t in tasks] == [0, 1, 0, 1, 0, 1]
    singletons = [Task(id=f"t{i}", env="alfworld", suite="s", goal="g", meta={"task_type": f"k{i}"})
                  for i in range(4)]  # fmt: skip
    assert list(assign_folds(singletons).values()) == [0, 1, 0, 1]


def test_progress_lines_name_each_held_out_fold_and_its_run_folder(tmp_path: Path) -> None:
    shown: list[tuple[str, Path]] = []

    def progress(label: str, run_dir: Path) -> None:
        shown.append((label, run_dir))

    players = Players(build=Builder(), progress=progress)
    experiment = run_experiment(BASE, tmp_path / "exp", supports(1), players=players)
    assert [label for label, _ in shown] == [
        "recap",
        "harecap s=1",
        "harecap s=2 held-out fold 1/2 (rules of fold 2)",
        "harecap s=2 held-out fold 2/2 (rules of fold 1)",
    ]
    assert [run_dir for _, run_dir in shown] == [s.run_dir for s in experiment.stages]
    assert len({run_dir for _, run_dir in shown}) == 4  # each stage its own folder
    # the report still merges the folds into one group
    assert [s.label for s in experiment.stages][-2:] == ["harecap s=2 held-out"] * 2


def test_demo_plays_its_own_tiny_robotouille_tasks_without_upstream_data(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("HARECAP_DATA_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    parts = {p.name: p for p in demo_parts()}
    assert parts["robotouille"].config.suite.name == "robotouille/tiny"
    assert "harecap's own tiny tasks" in parts["robotouille"].note
    assert "\n" not in parts["robotouille"].note
    assert parts["alfworld"].note == ""
    with pytest.raises(ConfigError, match="--only nosuch: choose from robotouille, alfworld"):
        demo_parts(only=["nosuch"])


def test_demo_plays_the_upstream_tasks_when_present(robotouille_data: Path) -> None:
    (part,) = demo_parts(robotouille_data, only=["robotouille"])
    assert part.config.suite.name == "robotouille/synchronous"
    assert part.note == ""
