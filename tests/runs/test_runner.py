"""run_episode and run_suite on the runner's own doubles (a walk env, a step agent, a model)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest

from harecap.config import RunConfig, config_from_data
from harecap.core import ChatModel, Message, Task
from harecap.errors import ConfigError
from harecap.runs.components import Components
from harecap.runs.episode import EpisodeModel, RunHeader, episode_id, run_episode, start_event
from harecap.runs.layout import RunDir
from harecap.runs.progress import RunTotals
from harecap.runs.runner import run_suite
from harecap.sim import config as sim_config
from harecap.testing import WALK_IDS, StepAgent, WalkEnv, WalkModel, walk_tasks
from harecap.trajectory import (
    Action,
    EpisodeEnd,
    EpisodeStart,
    LLMCall,
    Recorder,
    read_episode,
    read_episodes,
)

HEADER = RunHeader(method="recap", model="walk-model", config_hash="h", id_syntax=WALK_IDS)


def make_cfg(**sections: Any) -> RunConfig:
    data: dict[str, Any] = {
        "method": "recap",
        "env": {"kind": "robotouille"},
        "suite": {"name": "robotouille/walk"},
        "model": {"kind": "scripted", "model": "walk-model"},
        "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
        "grounder": {"kind": "exact"},
    }
    data.update(sections)
    return config_from_data(data)


def components(
    tasks: Sequence[Task], model: ChatModel | None = None, *, envs: list[WalkEnv] | None = None
) -> Components:
    shared = model or WalkModel()
    made = envs if envs is not None else []

    def make_env() -> WalkEnv:
        made.append(WalkEnv())
        return made[-1]

    def make_agent(m: ChatModel, recorder: Recorder, task: Task, k: int) -> StepAgent:
        return StepAgent(m, recorder, episode_id=episode_id(task.id, k), sample_index=k)

    return Components(
        tasks=list(tasks), model=shared, make_env=make_env, make_agent=make_agent, header=HEADER
    )


def table(run_dir: RunDir) -> list[tuple[object, ...]]:
    rows = run_dir.read_results().values()
    return sorted(
        (r.task_id, r.sample_index, r.status, r.success, r.termination, r.steps, r.n_calls,
         r.prompt_tokens, r.completion_tokens, r.cached_tokens)
        for r in rows
    )  # fmt: skip


# -- run_episode ---------------------------------------------------------------------------------


def play(task: Task, model: ChatModel, **model_caps: int) -> tuple[Recorder, EpisodeEnd]:
    recorder = Recorder()
    agent = StepAgent(EpisodeModel(model, **model_caps), recorder)  # type: ignore[arg-type]
    run_episode(WalkEnv(), agent, task, recorder=recorder, header=HEADER)
    end = recorder.events[-1]
    assert isinstance(end, EpisodeEnd)
    return recorder, end


def test_run_episode_reaches_goal_and_records_every_step() -> None:
    recorder, end = play(walk_tasks(1, target=3)[0], WalkModel())
    start = recorder.events[0]
    assert isinstance(start, EpisodeStart)
    assert (start.method, start.model, start.id_pattern) == (
        "recap",
        "walk-model",
        WALK_IDS.pattern,
    )
    actions = [e for e in recorder.events if isinstance(e, Action)]
    assert [a.t for a in actions] == [1, 2, 3]
    assert actions[0].valid_actions == ["forward", "wait"]
    assert actions[0].observation == "You stand on cell1. The goal is cell3."
    assert [a.success for a in actions] == [False, False, True]
    assert (end.success, end.termination, end.steps, end.n_calls) == (True, "goal", 3, 3)


def test_run_episode_totals_come_from_recorded_calls() -> None:
    recorder, end = play(walk_tasks(1, target=2)[0], WalkModel())
    calls = [e for e in recorder.events if isinstance(e, LLMCall)]
    assert end.usage.prompt_tokens == sum(c.usage.prompt_tokens for c in calls) > 0
    assert end.usage.completion_tokens == 2
    assert end.usage.cached_tokens == sum(c.usage.cached_tokens or 0 for c in calls)
    assert end.n_grounding_calls == 2


def test_run_episode_stops_at_step_budget() -> None:
    _, end = play(walk_tasks(1, target=9, max_steps=4)[0], WalkModel(lambda m: "wait"))
    assert (end.success, end.termination, end.steps) == (False, "max_steps", 4)


def test_run_episode_agent_finish_is_agent_done() -> None:
    _, end = play(walk_tasks(1)[0], WalkModel(lambda m: "finish"))
    assert (end.termination, end.steps, end.n_calls) == ("agent_done", 0, 1)


def test_run_episode_unparsable_replies_end_with_parse_error() -> None:
    _, end = play(walk_tasks(1)[0], WalkModel(lambda m: "fly"))
    assert (end.termination, end.n_calls) == ("parse_error", 3)
    assert end.error is not None


def test_run_episode_token_cap_ends_with_max_tokens() -> None:
    _, end = play(walk_tasks(1, target=9)[0], WalkModel(), max_tokens=1)
    assert (end.termination, end.n_calls) == ("max_tokens", 1)


# -- run_suite -----------------------------------------------------------------------------------


def test_run_suite_writes_manifest_results_and_trajectories(tmp_path: Path) -> None:
    cfg = make_cfg()
    run_dir = RunDir(tmp_path / "run")
    results = run_suite(cfg, run_dir, components=components(walk_tasks(3)), command=["x"])
    assert [r.task_id for r in results] == ["walk/0", "walk/1", "walk/2"]
    assert all(r.success and r.status == "done" for r in results)
    manifest = json.loads(run_dir.manifest_path.read_text())
    assert manifest["config"]["method"] == "recap"
    assert manifest["versions"]["harecap"]
    assert manifest["sessions"][0]["command"] == ["x"]
    episodes = read_episodes([run_dir.root])
    assert len(episodes) == 3
    assert all(e.finished for e in episodes)
    assert episodes[0].start.config_hash == HEADER.config_hash
    assert results[0].episode_file == "episodes/walk__0.jsonl"


def test_run_suite_records_a_failing_episode_and_goes_on(tmp_path: Path) -> None:
    tasks = walk_tasks(3)
    tasks[1] = Task(id="walk/1", env="robotouille", suite="robotouille/walk", goal="g",
                    max_steps=10, meta={"target": 3, "explode_at": 2})  # fmt: skip
    envs: list[WalkEnv] = []
    run_dir = RunDir(tmp_path / "run")
    results = run_suite(make_cfg(), run_dir, components=components(tasks, envs=envs))
    assert [r.status for r in results] == ["done", "error", "done"]
    assert results[1].error == "RuntimeError: the walk env exploded at step 2"
    episode = read_episode(run_dir.root / results[1].episode_file)
    assert episode.end is not None
    assert episode.end.termination == "error"
    assert episode.end.traceback is not None
    assert "exploded" in episode.end.traceback
    assert episode.end.steps == 1
    assert episode.end.n_calls == 2
    assert len(envs) == 2
    assert all(env.closed for env in envs)


def test_run_suite_resume_skips_finished_episodes(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "run")
    first = run_suite(make_cfg(), run_dir, components=components(walk_tasks(2)))
    model = WalkModel()
    again = run_suite(make_cfg(), run_dir, components=components(walk_tasks(3), model))
    assert again[:2] == first
    assert model.calls == 3  # only walk/2 was played
    assert len(run_dir.results_path.read_text().splitlines()) == 3
    assert len(json.loads(run_dir.manifest_path.read_text())["sessions"]) == 2


def test_run_suite_redoes_an_interrupted_episode_and_keeps_its_prefix(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "run")
    run_suite(make_cfg(), run_dir, components=components(walk_tasks(2)))
    # Simulate a kill during walk/1: its result row is missing and its file has no end.
    lines = run_dir.results_path.read_text().splitlines(keepends=True)
    run_dir.results_path.write_text(lines[0] + lines[1][:20])  # and a torn row
    path = run_dir.episode_path("walk/1")
    path.write_text("".join(path.read_text().splitlines(keepends=True)[:3]))
    model = WalkModel()
    results = run_suite(make_cfg(), run_dir, components=components(walk_tasks(2), model))
    assert model.calls == 3
    assert all(r.success for r in results)
    assert (run_dir.root / "interrupted" / "walk__1.1.jsonl").exists()
    assert read_episode(path).finished
    assert len(run_dir.read_results()) == 2
    assert all(line.endswith("}") for line in run_dir.results_path.read_text().splitlines())


def test_run_suite_recovers_a_finished_episode_whose_row_was_lost(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "run")
    first = run_suite(make_cfg(), run_dir, components=components(walk_tasks(2)))
    lines = run_dir.results_path.read_text().splitlines(keepends=True)
    run_dir.results_path.write_text(lines[0])
    model = WalkModel()
    again = run_suite(make_cfg(), run_dir, components=components(walk_tasks(2), model))
    assert model.calls == 0
    assert again == first


def test_run_suite_refuses_a_run_dir_of_another_config(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "run")
    run_suite(make_cfg(), run_dir, components=components(walk_tasks(1)))
    other = make_cfg(limits={"max_tokens": 7})
    with pytest.raises(ConfigError, match="another config"):
        run_suite(other, run_dir, components=components(walk_tasks(1)))
    run_suite(other, run_dir, components=components(walk_tasks(1)), force=True)
    # Selection, workers and run caps are not part of the identity: no error.
    run_suite(
        make_cfg(limits={"max_tokens": 7, "run_max_calls": 100}, workers=3,
                 suite={"name": "robotouille/walk", "limit": 1}),
        run_dir,
        components=components(walk_tasks(1)),
    )  # fmt: skip


def test_a_refit_profile_is_another_config_and_the_error_says_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run_dir = RunDir(tmp_path / "run")
    cfg = make_cfg(model={"kind": "sim", "profile": "qwen3.5-27b"})
    run_suite(cfg, run_dir, components=components(walk_tasks(1)))
    with pytest.raises(ConfigError, match="another config") as other:
        run_suite(make_cfg(model={"kind": "sim", "profile": "gemma4-26b"}), run_dir,
                  components=components(walk_tasks(1)))  # fmt: skip
    assert "read the same" not in str(other.value)
    refit = {**sim_config.FITTED["qwen3.5-27b"], "alfworld": sim_config.scaled_rates(9.0)}
    monkeypatch.setitem(sim_config.FITTED, "qwen3.5-27b", refit)
    with pytest.raises(ConfigError, match="another config") as same:
        run_suite(cfg, run_dir, components=components(walk_tasks(1)))
    assert "The two configs read the same, so what changed is harecap itself" in str(same.value)


def test_run_suite_refuses_a_run_dir_played_with_another_library(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "run")
    first = dataclasses.replace(components(walk_tasks(1)), library_hash="aaa")
    run_suite(make_cfg(), run_dir, components=first)
    run_suite(make_cfg(), run_dir, components=first)
    other = dataclasses.replace(components(walk_tasks(1)), library_hash="bbb")
    with pytest.raises(ConfigError, match="another rule library"):
        run_suite(make_cfg(), run_dir, components=other)


def test_run_suite_run_cap_records_the_rest_as_not_run_and_resume_plays_them(
    tmp_path: Path,
) -> None:
    run_dir = RunDir(tmp_path / "run")
    capped = make_cfg(limits={"run_max_calls": 5})
    results = run_suite(capped, run_dir, components=components(walk_tasks(4)), workers=1)
    # walk/0 (3 calls), walk/1 (3 calls: 6 >= 5), then stop.
    assert [r.status for r in results] == ["done", "done", "not_run", "not_run"]
    assert results[2].termination == "run_budget"
    model = WalkModel()
    results = run_suite(make_cfg(), run_dir, components=components(walk_tasks(4), model))
    assert [r.status for r in results] == ["done"] * 4
    assert model.calls == 6


def test_run_suite_retry_errors_and_no_resume_move_old_files_aside(tmp_path: Path) -> None:
    tasks = [Task(id="walk/0", env="robotouille", suite="robotouille/walk", goal="g",
                  max_steps=10, meta={"explode_at": 1})]  # fmt: skip
    run_dir = RunDir(tmp_path / "run")
    assert run_suite(make_cfg(), run_dir, components=components(tasks))[0].status == "error"
    assert run_suite(make_cfg(), run_dir, components=components(tasks))[0].status == "error"
    fixed = walk_tasks(1)
    again = run_suite(make_cfg(), run_dir, components=components(fixed), retry_errors=True)
    assert again[0].status == "done"
    assert (run_dir.root / "replaced" / "walk__0.1.jsonl").exists()
    model = WalkModel()
    run_suite(make_cfg(), run_dir, components=components(fixed, model), resume=False)
    assert model.calls == 3
    assert (run_dir.root / "replaced" / "walk__0.2.jsonl").exists()


def test_run_suite_parallel_workers_share_one_model_and_match_serial(tmp_path: Path) -> None:
    model = WalkModel()
    envs: list[WalkEnv] = []
    serial = RunDir(tmp_path / "serial")
    parallel = RunDir(tmp_path / "parallel")
    run_suite(make_cfg(), serial, components=components(walk_tasks(12)), workers=1)
    run_suite(make_cfg(), parallel, components=components(walk_tasks(12), model, envs=envs),
              workers=4)  # fmt: skip
    assert table(parallel) == table(serial)
    assert model.calls == 36
    assert 1 <= len(envs) <= 4


def test_run_suite_repeats_play_each_task_per_sample_index(tmp_path: Path) -> None:
    run_dir = RunDir(tmp_path / "run")
    results = run_suite(make_cfg(repeats=2, sample_index=1), run_dir,
                        components=components(walk_tasks(1)))  # fmt: skip
    assert [(r.task_id, r.sample_index) for r in results] == [("walk/0", 1), ("walk/0", 2)]
    starts = sorted(e.start.episode_id for e in read_episodes([run_dir.root]))
    assert starts == ["walk/0@1", "walk/0@2"]


class _Recording:
    def __init__(self) -> None:
        self.seen: list[RunTotals] = []

    def start(self, totals: RunTotals) -> None:
        self.seen.append(totals)

    def update(self, totals: RunTotals) -> None:
        self.seen.append(totals)

    def stop(self, totals: RunTotals) -> None:
        self.seen.append(totals)


def test_run_suite_reports_progress_with_calls_tokens_and_successes(tmp_path: Path) -> None:
    progress = _Recording()
    run_suite(make_cfg(), RunDir(tmp_path / "r"), components=components(walk_tasks(2)),
              progress=progress)  # fmt: skip
    last = progress.seen[-1]
    assert (last.total, last.finished, last.successes, last.calls) == (2, 2, 2, 6)
    assert last.tokens > 0
    assert last.success_rate == 1.0
    assert [t.calls for t in progress.seen] == sorted(t.calls for t in progress.seen)


def test_episode_model_counts_calls_and_forwards_the_name() -> None:
    model = EpisodeModel(WalkModel(name="m"))
    model.complete([Message("user", "Valid actions: wait")])
    assert (model.name, model.calls) == ("m", 1)


def test_env_reset_facts_are_recorded_in_episode_start() -> None:
    task = Task(id="t", env="alfworld", suite="s", goal="g", max_steps=3)
    header = RunHeader(method="recap", model="m")
    info = {"native_dialect": "move", "dialect": "put", "game": {"not": "a scalar"}}
    event = start_event(task, header, sample_index=0, goal="g", info=info)
    assert event.env_info == {"native_dialect": "move", "dialect": "put"}
