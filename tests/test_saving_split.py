"""``benchmarks/saving_split.py``: saved calls split into leaf grounding calls and the rest."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.report.episodes import EpisodeRow
from tests.conftest import benchmark_script
from tests.test_cli_report import runs


def row(task: str, calls: int, grounding: int) -> EpisodeRow:
    return EpisodeRow(
        task_id=task, sample_index=0, suite="s", model="m", method="recap", label="recap",
        simulated=False, support=None, success=True, termination="goal", steps=1,
        prompt_tokens=0, completion_tokens=0, cached_tokens=None, calls_reporting_cache=0,
        path=Path(task), n_calls=calls, n_grounding_calls=grounding,
    )  # fmt: skip


def test_the_parts_add_up_to_the_saving_and_name_the_grounding_calls_replaced() -> None:
    script = benchmark_script("saving_split")
    pairs = [(row("a", 30, 10), row("a", 20, 2)), (row("b", 10, 4), row("b", 8, 4))]
    found = script.split(pairs)
    assert (found.episodes, found.calls, found.grounding) == (2, 20, 7)
    # Grounding: 7 per episode before, 3 after; calls: 20 before, 14 after.
    assert found.saved_grounding == pytest.approx(4)
    assert found.saved_other == pytest.approx(2)
    assert found.replaced == pytest.approx(4 / 7)
    assert script.split([]) is None
    cells = script._row("s", "harecap s=2", found)
    assert cells[3:] == ("20.00", "7.00 (35.0 %)", "6.00 (30.0 %)", "4.00 (20.0 %)",
                         "2.00 (10.0 %)", "57 %")  # fmt: skip


def test_it_reads_run_folders_and_pairs_the_tasks_both_solve(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = benchmark_script("saving_split")
    base, method = runs(tmp_path)  # both solve a (10 -> 5 calls) and b (20 -> 15)
    assert script.main([str(base), str(method)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[2].split(" | ")[1:4] == ["harecap s=2", "2", "15.00"]
    assert "5.00 (33.3 %)" in table[2]


def test_folders_without_a_pair_are_one_line_and_code_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base, _ = runs(tmp_path)
    assert benchmark_script("saving_split").main([str(base)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("error: ")
