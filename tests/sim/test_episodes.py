"""ReCAP and the baselines on the simulated LLM: real agents, envs and runner, end to end."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from harecap.envs.alfworld import AlfworldEnv
from harecap.envs.alfworld import load_suite as alfworld_suite
from harecap.envs.robotouille import RobotouilleEnv, load_suite
from harecap.sim import SimModel

Play = Callable[..., Any]

SYNC = (0, 10, 30, 40, 50)
"""Synchronous tasks 0, 1, 3, 4, 5 at seed 42 (the short ones; CI time is precious)."""
ASYNC = (0, 10, 50)
"""Asynchronous tasks 0, 1 and 5 at seed 42."""


def _robotouille(
    play: Play, model: SimModel, data: Path, split: str, indices: tuple[int, ...]
) -> list[Any]:
    tasks = load_suite(f"robotouille/{split}", data)
    return [play(model, RobotouilleEnv(data), tasks[i]) for i in indices]


@pytest.mark.slow
def test_recap_solves_most_robotouille_episodes(
    play: Play, sim: SimModel, robotouille_data: Path
) -> None:
    outcomes = _robotouille(play, sim, robotouille_data, "synchronous", SYNC)
    outcomes += _robotouille(play, sim, robotouille_data, "asynchronous", ASYNC)
    solved = [o for o in outcomes if o.end.success]
    assert len(solved) >= len(outcomes) - 2
    for o in solved:
        assert o.depth >= 2, o.task.id
        assert o.grounding >= 2, o.task.id
        assert all(c.model == "sim:default" for c in o.calls)
    share = sum(o.grounding for o in outcomes) / sum(len(o.calls) for o in outcomes)
    assert 0.15 < share < 0.45  # strict leaf grounding calls (paper: 23.7 % and 29.6 %)
    shortcuts = sum(o.end.n_shortcuts for o in outcomes)
    assert shortcuts > 0  # some leaves are written as the exact action


def test_recap_is_deterministic(
    play: Play, sim_factory: Callable[..., SimModel], robotouille_data: Path
) -> None:
    task = load_suite("robotouille/synchronous", robotouille_data)[40]
    first = play(sim_factory(seed=11), RobotouilleEnv(robotouille_data), task)
    second = play(sim_factory(seed=11), RobotouilleEnv(robotouille_data), task)
    assert first.signature() == second.signature()
    other = play(sim_factory(seed=12), RobotouilleEnv(robotouille_data), task)
    assert other.signature() != first.signature()


def test_perfect_profile_makes_no_mistakes(
    play: Play, sim_factory: Callable[..., SimModel], robotouille_data: Path
) -> None:
    perfect = sim_factory(profile="perfect")
    tasks = load_suite("robotouille/synchronous", robotouille_data)
    for i in (0, 30):
        outcome = play(perfect, RobotouilleEnv(robotouille_data), tasks[i])
        assert outcome.end.success
        assert all(c.parse_error is None for c in outcome.calls)
        assert not any(c.prompt_kind == "fail" for c in outcome.calls)


def test_inline_steps_lists_short_segments_as_actions(
    play: Play, sim_factory: Callable[..., SimModel], robotouille_data: Path
) -> None:
    """A model that plans in finer steps: the same episode, fewer nodes and fewer calls."""
    tasks = load_suite("robotouille/synchronous", robotouille_data)

    def episode(i: int, inline: int) -> Any:
        model = sim_factory(profile="perfect", rates={"inline_steps": inline})
        return play(model, RobotouilleEnv(robotouille_data), tasks[i])

    nested, flat = episode(10, 0), episode(10, 99)  # 14 steps, segments of 5 and more
    assert nested.end.success
    assert flat.end.success
    assert [a.action for a in flat.actions] == [a.action for a in nested.actions]
    assert flat.depth == 1 < nested.depth  # every subtask of the root is an action
    assert len(flat.calls) < len(nested.calls)
    assert flat.grounding == nested.grounding  # the same leaves, worded the same
    assert len(episode(10, 4).calls) == len(nested.calls)  # no segment is that short
    short = episode(40, 4)  # 12 steps in segments of at most 4
    assert short.end.success
    assert short.depth == 1
    assert len(short.calls) < len(episode(40, 0).calls)


def test_finish_left_puts_the_plan_left_in_a_false_finish_scope(
    play: Play, sim_factory: Callable[..., SimModel], robotouille_data: Path
) -> None:
    """The same rare slip: by the steps done it spares the episode, with the plan left it ends
    the episode at the first root judgement (a long plan makes it certain)."""
    task = load_suite("robotouille/synchronous", robotouille_data)[10]  # 14 steps
    rates = {"false_finish": 0.001, "inline_steps": 99}  # flat: the root judges every step
    done = play(sim_factory(profile="perfect", rates=rates), RobotouilleEnv(robotouille_data), task)
    assert done.end.success
    weighted = sim_factory(profile="perfect", rates={**rates, "finish_left": 1000.0})
    cut = play(weighted, RobotouilleEnv(robotouille_data), task)
    assert not cut.end.success
    assert cut.end.termination == "agent_done"
    assert len(cut.actions) == 1  # the first root judgement declared the goal reached


def test_one_search_serves_an_episode_in_a_trimmed_window(
    play: Play, sim_factory: Callable[..., SimModel], robotouille_data: Path
) -> None:
    """Old messages drop out of a small context; the sim still finds its place on the plan."""
    perfect = sim_factory(profile="perfect")
    task = load_suite("robotouille/asynchronous", robotouille_data)[10]  # 27 steps, timers
    # About 8k tokens of history beside the demo and INIT (both pinned, 11.8k tokens).
    outcome = play(perfect, RobotouilleEnv(robotouille_data), task, context_tokens=24000)
    trims = [e for e in outcome.events.events if e.kind == "window_trim"]
    assert trims  # the window did slide
    assert outcome.end.success
    assert len(perfect.kitchen._plans) == 1  # the plan of the first state, followed throughout


def test_sloppy_profile_exercises_the_repair_paths(
    play: Play, sim_factory: Callable[..., SimModel], robotouille_data: Path
) -> None:
    sloppy = sim_factory(profile="sloppy", rates={"json_error": 0.2, "ground_inexact": 0.3})
    tasks = load_suite("robotouille/synchronous", robotouille_data)
    outcomes = [play(sloppy, RobotouilleEnv(robotouille_data), tasks[i]) for i in (10, 40)]
    kinds = [c.prompt_kind for o in outcomes for c in o.calls]
    assert "retry" in kinds  # malformed JSON was asked again
    assert "fail" in kinds  # an inexact action went through the FAIL path
    assert any(c.parse_error for o in outcomes for c in o.calls)


@pytest.mark.slow
def test_recap_plays_the_tiny_alfworld_games(
    play: Play, sim_factory: Callable[..., SimModel], household: AlfworldEnv
) -> None:
    games = alfworld_suite("alfworld/tiny")
    outcomes = [play(sim_factory(seed=s), household, t) for s in (0, 1) for t in games]
    assert sum(o.end.success for o in outcomes) >= 8  # of 12; some fail, as they should
    for o in outcomes:
        if o.end.success:
            assert o.depth >= 2
    share = sum(o.grounding for o in outcomes) / sum(len(o.calls) for o in outcomes)
    assert 0.3 < share < 0.6  # no exact shortcut in ALFWorld (paper: 45.7 %)


@pytest.mark.slow
@pytest.mark.alfworld
def test_recap_plays_real_alfworld_games(play: Play, sim: SimModel, alfworld_data: Path) -> None:
    tasks = alfworld_suite("alfworld/eval_out_of_distribution", alfworld_data)
    picked = [tasks[0], tasks[30], tasks[80]]  # examine, put, heat
    with AlfworldEnv(alfworld_data) as env:
        outcomes = [play(sim, env, t) for t in picked]
    assert sum(o.end.success for o in outcomes) >= 2
    searched = {a.action for o in outcomes for a in o.actions if a.action.startswith("go to ")}
    assert len(searched) >= 4  # it looked in several places, not straight at the object


@pytest.mark.parametrize("method", ["react", "cot"])
def test_flat_baselines_answer_in_their_format(
    play: Play, sim: SimModel, robotouille_data: Path, household: AlfworldEnv, method: str
) -> None:
    task = load_suite("robotouille/synchronous", robotouille_data)[0]
    outcome = play(sim, RobotouilleEnv(robotouille_data), task, method=method)
    assert outcome.actions
    assert all("\nAction: " in c.raw or c.parse_error for c in outcome.calls)
    tiny = play(sim, household, alfworld_suite("alfworld/tiny")[0], method=method)
    assert tiny.actions
