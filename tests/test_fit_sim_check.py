"""``benchmarks/fit_sim.py check``'s table: each ReCAP target of a played run beside the paper's."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from tests.conftest import HarecapCommand, benchmark_script

REPO = Path(__file__).resolve().parents[1]


def test_the_check_prints_each_target_of_a_played_run(
    tmp_path: Path, harecap: HarecapCommand, capsys: pytest.CaptureFixture[str]
) -> None:
    fit_sim = benchmark_script("fit_sim")
    run = tmp_path / "robotouille-sync" / "recap"
    done = harecap("run", REPO / "configs" / "recap-robotouille-sync.yaml", "--model", "sim",
                   "--set", "suite.name=robotouille/tiny", "--set", "model.tokenizer=none",
                   "--limit", "2", "-o", run, "-q")  # fmt: skip
    assert done.code == 0, done.err
    rows = [json.loads(line) for line in (run / "results.jsonl").read_text("utf-8").splitlines()]
    solved = [r for r in rows if r["success"]]
    assert solved, rows
    goals = fit_sim.targets("qwen3.5-27b")
    fit_sim.print_check(tmp_path, {"robotouille/synchronous": goals["robotouille/synchronous"]},
                        "qwen3.5-27b")  # fmt: skip
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("  robotouille/synchronous: ReCAP, 2 episodes")
    shown = {line.split()[0]: line.split() for line in lines[1:5]}
    assert set(shown) == {"success_rate", "avg_calls_won", "avg_tokens_won", "grounding_share"}
    success = len(solved) / 2
    assert shown["success_rate"][1:] == ["0.75", f"{success:.4g}", f"{100 * (success - 0.75):+.1f}",
                                         "points"]  # fmt: skip
    calls = sum(r["n_calls"] for r in solved) / len(solved)
    assert float(shown["avg_calls_won"][2]) == pytest.approx(calls, rel=1e-3)
    assert shown["avg_calls_won"][-1] == "%"
    assert "HaReCAP rows (not fitted)" in lines[-1]


@pytest.mark.parametrize(("start", "step", "tried"), [
    (0.0, 1.0, [1.0, 2.0, 4.0, 8.0, 5.6569, 4.7568]),  # doubling, then bisection
    (2.0, 0.25, [4.0, 4.7568, 5.6569, 5.1874, 4.9674]),  # finer, from near; stops when close
])  # fmt: skip
def test_the_fit_brackets_by_its_step_then_bisects_and_keeps_the_nearest(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, start: float, step: float, tried: list[float]
) -> None:
    fit_sim = benchmark_script("fit_sim")
    played: list[float] = []

    def run(folder: Path, benchmark: str, data: Path, extra: list[str]) -> object:
        scale = float(folder.name.split("-")[1])  # scale-<scale>[-n<sample>-tokens]
        played.append(scale)
        success = max(0.0, 1.0 - scale / 10.0)  # falls as the scale grows; 0.5 at scale 5
        return fit_sim.Measured(100, success, 0.0, 0.0, 0.0, 0.0, 0.0)

    monkeypatch.setattr(fit_sim, "_run", run)
    ns = argparse.Namespace(out=tmp_path, model="m", sample=10, tokens=True, seed=0, data=tmp_path,
                            start=start, step=step, steps=6, style={})  # fmt: skip
    best, got = fit_sim.fit("robotouille/synchronous", 0.5, ns)
    assert played == tried
    assert best == min(tried, key=lambda s: abs(5.0 - s))
    assert got.success == pytest.approx(1.0 - best / 10.0)


def test_the_fit_plays_its_style_knobs_beside_the_scale(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    fit_sim = benchmark_script("fit_sim")
    played: list[tuple[str, list[str]]] = []

    def run(folder: Path, benchmark: str, data: Path, extra: list[str]) -> object:
        played.append((folder.name, extra))
        return fit_sim.Measured(100, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0)

    monkeypatch.setattr(fit_sim, "_run", run)
    style = fit_sim.style_of(["inline_steps=99", "exact_leaf=0.7"])
    ns = argparse.Namespace(out=tmp_path, model="m", sample=10, tokens=True, seed=0, data=tmp_path,
                            start=1.0, step=1.0, steps=6, style=style)  # fmt: skip
    fit_sim.fit("robotouille/synchronous", 0.5, ns)
    [(name, extra)] = played  # success on the goal: one run
    assert name == "scale-2.0-n10-tokens-exact_leaf-0.7-inline_steps-99"  # its own folder
    sets = {extra[i + 1] for i, a in enumerate(extra) if a == "--set"}
    assert {"model.rates.inline_steps=99", "model.rates.exact_leaf=0.7"} <= sets
    assert "model.rates.false_finish=0.01" in sets  # the scaled rates as before
    for bad in (["inline_steps"], ["horizon=3"], ["exact_leaf=most"]):
        with pytest.raises(SystemExit, match="--style"):
            fit_sim.style_of(bad)
