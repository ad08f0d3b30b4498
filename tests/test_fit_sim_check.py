"""``benchmarks/fit_sim.py check``'s table: each ReCAP target of a played run beside the paper's."""

from __future__ import annotations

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
