"""``benchmarks/success_divergence.py``: the sim's false-finish odds with the rates it played."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from harecap.sim.config import FITTED, PROFILES
from harecap.trajectory import Action, LLMCall, read_episodes
from tests.conftest import HarecapCommand, benchmark_script

REPO = Path(__file__).resolve().parents[1]


def _as_profile(run: Path, profile: str, out: Path) -> Path:
    """A copy of ``run``'s episodes whose ``episode_start`` names another sim profile."""
    (out / "episodes").mkdir(parents=True)
    for episode in (run / "episodes").glob("*.jsonl"):
        lines = episode.read_text("utf-8").splitlines()
        start = json.loads(lines[0])
        start["settings"]["model"]["profile"] = profile
        text = "\n".join([json.dumps(start), *lines[1:]]) + "\n"
        (out / "episodes" / episode.name).write_text(text, "utf-8")
    return out


def test_a_fitted_profile_is_read_with_its_rates_for_the_benchmark(
    tmp_path: Path, harecap: HarecapCommand, alfworld_data: Path
) -> None:
    script = benchmark_script("success_divergence")
    run = tmp_path / "fitted"
    done = harecap("run", REPO / "configs" / "recap-alfworld.yaml", "--model", "sim",
                   "--sim-profile", "qwen3.5-27b", "--set", "model.tokenizer=none",
                   "--set", f"env.data_dir={alfworld_data}", "--limit", "2",
                   "-o", run, "-q")  # fmt: skip
    assert done.code in (0, 1), done.err
    fitted, _, decisions = script.false_finish_odds(list(read_episodes([run])))
    plain = _as_profile(run, "default", tmp_path / "plain")
    unscaled, _, same = script.false_finish_odds(list(read_episodes([plain])))
    assert decisions == same > 0
    # The fitted ALFWorld rate is the default's times the fitted scale (far from the cap of 1).
    fitted_rate = FITTED["qwen3.5-27b"]["alfworld"].false_finish
    assert fitted_rate is not None
    scale = fitted_rate / PROFILES["default"].false_finish
    assert scale > 2
    assert fitted == pytest.approx(scale * unscaled)


def test_the_odds_are_the_sims_own_with_the_plan_left_in_the_scope(
    tmp_path: Path,
    harecap: HarecapCommand,
    robotouille_data: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # qwen3.5-27b on Robotouille puts the plan left in a false finish's scope (finish_left):
    # the script draws what the sim drew, root decision by root decision.
    script = benchmark_script("success_divergence")
    monkeypatch.setenv("HARECAP_DATA_DIR", str(robotouille_data))
    run = tmp_path / "flat"
    done = harecap("run", REPO / "configs" / "recap-robotouille-sync.yaml", "--model", "sim",
                   "--sim-profile", "qwen3.5-27b", "--set", "model.tokenizer=none",
                   "--set", "model.rates.false_finish=0.004", "--limit", "10",
                   "-o", run, "-q")  # fmt: skip
    assert done.code in (0, 1), done.err
    episodes = list(read_episodes([run]))
    expected, drawn, decisions = script.false_finish_odds(episodes)
    finishes = sum(
        call.depth == 0 and "seems to be in place" in call.raw
        for episode in episodes
        for call in episode.of_kind(LLMCall)
    )
    assert drawn == finishes > 0
    assert decisions > sum(len(e.of_kind(Action)) for e in episodes) / 2  # flat: root judges
    plain = _as_profile(run, "default", tmp_path / "plain")  # scope: the steps done only
    assert script.false_finish_odds(list(read_episodes([plain])))[0] < expected / 2


def test_an_experiment_of_several_baselines_is_read_baseline_by_baseline(
    tmp_path: Path,
    harecap: HarecapCommand,
    robotouille_data: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    script = benchmark_script("success_divergence")
    run = tmp_path / "run"
    done = harecap("run", REPO / "configs" / "recap-robotouille-sync.yaml", "--model", "sim",
                   "--set", "model.tokenizer=none", "--set", f"env.data_dir={robotouille_data}",
                   "--tasks", "synchronous/0_*", "--limit", "2", "-o", run, "-q")  # fmt: skip
    assert done.code == 0, done.err
    # A plan with two baselines writes one folder of runs per baseline.
    experiment = tmp_path / "experiment"
    for baseline in ("robotouille-async", "robotouille-sync"):
        for stage in ("recap", "harecap-s2"):
            shutil.copytree(run, experiment / baseline / stage)
    capsys.readouterr()
    assert script.main([str(experiment)]) == 0
    out = capsys.readouterr().out
    assert out.index("== robotouille-async") < out.index("== robotouille-sync")
    assert out.count("recap: 2/2 solved") == 2
    assert out.count("harecap-s2: 2/2 solved (baseline 2); lost 0, gained 0") == 2
    # No false finish was drawn, so the expected success is the solved count less the odds.
    found = re.search(r"recap: 2/2 solved; .*expected ([0-9.]+), drawn 0; expected success "
                      r"([0-9.]+)/2", out)  # fmt: skip
    assert found is not None, out
    assert float(found[1]) > 0
    assert float(found[2]) == pytest.approx(2 - float(found[1]), abs=0.06)
    # One baseline's folder is read as before, with no header.
    assert script.main([str(experiment / "robotouille-sync")]) == 0
    assert "==" not in capsys.readouterr().out


def test_a_folder_that_is_no_experiment_is_one_line_and_code_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = benchmark_script("success_divergence")
    (tmp_path / "notes").mkdir()
    (tmp_path / "elsewhere" / "recap").mkdir(parents=True)
    (tmp_path / "linked").mkdir()  # its one baseline is a link out of it: not followed
    (tmp_path / "linked" / "sync").symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    for given in ("notes", "missing", "linked"):
        assert script.main([str(tmp_path / given)]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith(f"error: {tmp_path / given}: not an experiment folder")


def test_the_expected_success_puts_the_odds_in_place_of_the_false_finishes_drawn() -> None:
    script = benchmark_script("success_divergence")
    assert script.expected_success(40, 55, 50.5) == pytest.approx(44.5)
    assert script.expected_success(40, 45, 50.5) == pytest.approx(34.5)
    assert script.expected_success(3, 0, 0.0) == 3
