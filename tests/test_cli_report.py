"""`harecap report` end to end on hand-written run directories."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harecap.cli import app, main
from harecap.trajectory import EpisodeEnd, EpisodeStart, JsonlRecorder, LLMCall, UsageRecord

runner = CliRunner()


def episode(run: Path, task: str, *, method: str, ok: bool, calls: int, simulated: bool = False,
            support: int | None = None) -> None:  # fmt: skip
    rec = JsonlRecorder(run / "episodes" / f"{task}.jsonl")
    settings = {"grounder": {"min_support": support}} if support else {}
    rec.record(
        EpisodeStart(episode_id=task, task_id=task, env="alfworld", suite="alfworld/tiny",
                     goal="g", max_steps=49, method=method, model="m", simulated_model=simulated,
                     settings=settings)
    )  # fmt: skip
    for i in range(calls):
        rec.record(LLMCall(call_id=i, prompt_kind="down", messages=[], raw="x",
                           usage=UsageRecord(prompt_tokens=100, completion_tokens=10)))  # fmt: skip
    rec.record(EpisodeEnd(success=ok, steps=calls, termination="goal" if ok else "max_steps"))
    rec.close()


def runs(tmp_path: Path, *, simulated: bool = False) -> tuple[Path, Path]:
    base, method = tmp_path / "base", tmp_path / "method"
    for task, ok, calls in (("a", True, 10), ("b", True, 20), ("c", False, 30)):
        episode(base, task, method="recap", ok=ok, calls=calls, simulated=simulated)
    for task, ok, calls in (("a", True, 5), ("b", True, 15), ("c", True, 10)):
        episode(method, task, method="harecap", ok=ok, calls=calls, support=2,
                simulated=simulated)  # fmt: skip
    return base, method


def test_report_prints_markdown_and_writes_files(tmp_path: Path) -> None:
    base, method = runs(tmp_path)
    out = tmp_path / "out"
    result = runner.invoke(app, ["report", str(base), str(method), "-o", str(out), "--markdown"])
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert text.startswith("# harecap report")
    assert "| m | recap | 66.7% ± 27.2 (n=3) |" in text
    assert "| m | harecap s=2 | 100.0% ± 0.0 (n=3) |" in text
    # Both solve a and b: 30 vs 20 calls, 3,300 vs 2,200 tokens on average... per task:
    # ReCAP (10 + 20) / 2 = 15 calls, HaReCAP (5 + 15) / 2 = 10 calls: a 33.33% reduction.
    assert "| m | alfworld/tiny | 2 | harecap s=2 | 2 | 1,100 ± 550 | 33.33% |" in text
    assert "SIMULATED" not in text
    assert "| Model | Suite | m | Method |" in text  # one name for the support threshold
    assert "m: HaReCAP's support threshold (labels write it s=m" in text
    assert (out / "report.md").read_text() == text
    for name in ("success", "cost_both_success", "paired_tests", "call_composition"):
        assert (out / f"{name}.csv").exists()
        assert (out / f"{name}.tex").exists()
    assert (out / "call_composition.png").read_bytes().startswith(b"\x89PNG")


def test_report_marks_simulated_runs(tmp_path: Path) -> None:
    base, method = runs(tmp_path, simulated=True)
    result = runner.invoke(app, ["report", str(base), str(method), "-o", str(tmp_path / "o"),
                                 "--no-plots", "--markdown"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "**SIMULATED MODEL:" in result.stdout
    assert "| m [SIMULATED] | recap |" in result.stdout


def test_report_with_explicit_baseline(tmp_path: Path) -> None:
    base, method = runs(tmp_path)
    result = runner.invoke(
        app, ["report", str(method), "--baseline", str(base), "-o", str(tmp_path / "o"),
              "--no-plots", "--markdown"]
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "harecap s=2 vs recap" in result.stdout


def test_report_on_a_missing_directory_is_an_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sys, "argv", ["harecap", "report", str(tmp_path / "nope")])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    err = " ".join(capsys.readouterr().err.split())  # the error line may wrap
    assert "nope: no such file or directory" in err


def test_a_report_that_fails_leaves_no_empty_output_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "new" / "report"
    argv = ["harecap", "report", str(tmp_path / "nope"), "-o", str(out)]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    assert not out.exists()
    existing = tmp_path / "kept"
    existing.mkdir()
    monkeypatch.setattr(
        sys, "argv", ["harecap", "report", str(tmp_path / "nope"), "-o", str(existing)]
    )
    with pytest.raises(SystemExit):
        main()
    assert existing.is_dir()  # a folder the user had is never removed
