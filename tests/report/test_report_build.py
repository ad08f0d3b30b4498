"""The report reproduces hand-computed tables on hand-written trajectories.

Fixture: ReCAP and HaReCAP (s=2) on the same 4 tasks. Every call of an episode has the same
prompt/completion tokens; half of each prompt is reported as cached.

| task | ReCAP: ok, calls x (prompt, completion), | HaReCAP: ok, calls, grounding calls,
|      |   grounding calls                       |   rule fires
| t1   | yes, 4 x (100, 10), 2                   | yes, 2 x (100, 10), 0, 2
| t2   | yes, 6 x (200, 20), 3                   | yes, 4 x (200, 20), 1, 2
| t3   | yes, 2 x (50, 5), 0                     | no,  3 x (50, 5), 0, 0
| t4   | no,  8 x (300, 30), 4                   | yes, 5 x (300, 30), 1, 3
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import pytest

from harecap.errors import HarecapError, TrajectoryError
from harecap.report.build import build_report, write_report
from harecap.report.document import SIMULATED_BANNER
from harecap.report.metrics import Interval, MeanSE
from harecap.trajectory import Action, EpisodeEnd, EpisodeStart, JsonlRecorder, LLMCall, UsageRecord
from tests.runs.failing_writes import fail_writes

SUITE = "robotouille/synchronous"
RECAP = {
    "t1": (True, 4, 100, 10, 2, 0),
    "t2": (True, 6, 200, 20, 3, 0),
    "t3": (True, 2, 50, 5, 0, 0),
    "t4": (False, 8, 300, 30, 4, 0),
}
HARECAP = {
    "t1": (True, 2, 100, 10, 0, 2),
    "t2": (True, 4, 200, 20, 1, 2),
    "t3": (False, 3, 50, 5, 0, 0),
    "t4": (True, 5, 300, 30, 1, 3),
}


def write_episode(
    run: Path,
    task: str,
    spec: tuple[bool, int, int, int, int, int],
    *,
    method: str,
    settings: dict[str, Any] | None = None,
    simulated: bool = False,
    model: str = "qwen",
    finished: bool = True,
    cached: bool = True,
    termination: str = "",
) -> None:
    success, n_calls, prompt, completion, grounding, fires = spec
    rec = JsonlRecorder(run / "episodes" / f"{task}.jsonl")
    rec.record(
        EpisodeStart(episode_id=task, task_id=task, env="robotouille", suite=SUITE, goal="g",
                     max_steps=50, method=method, model=model, simulated_model=simulated,
                     settings=settings or {})
    )  # fmt: skip
    for i in range(n_calls):
        usage = UsageRecord(
            prompt_tokens=prompt,
            completion_tokens=completion,
            cached_tokens=prompt // 2 if cached else None,
        )
        rec.record(LLMCall(call_id=i + 1, prompt_kind="down", messages=[], raw="x",
                           grounding=i < grounding, usage=usage))  # fmt: skip
    for t in range(fires):
        rec.record(Action(t=t + 1, action="a", source="rule", valid_actions=["a"], observation="o"))
    if finished:
        termination = termination or ("goal" if success else "max_steps")
        rec.record(EpisodeEnd(success=success, steps=fires, termination=termination))
    rec.close()


def write_runs(tmp_path: Path) -> tuple[Path, Path]:
    recap, harecap = tmp_path / "recap", tmp_path / "harecap"
    for task, spec in RECAP.items():
        write_episode(recap, task, spec, method="recap")
    for task, spec in HARECAP.items():
        write_episode(harecap, task, spec, method="harecap",
                      settings={"grounder": {"kind": "rules", "min_support": 2}})  # fmt: skip
    return recap, harecap


def rows(report: Any, key: str) -> list[tuple[Any, ...]]:
    return list(report.table(key).rows)


def test_success_table_is_paper_table_1(tmp_path: Path) -> None:
    report = build_report(list(write_runs(tmp_path)))
    se = math.sqrt(0.75 * 0.25 / 4)
    assert rows(report, "success") == [
        ("qwen", "recap", MeanSE(0.75, se, 4), 0),
        ("qwen", "harecap s=2", MeanSE(0.75, se, 4), 0),
    ]
    assert [c.name for c in report.table("success").columns] == [
        "Model", "Method", SUITE, "Errored (not scored)"
    ]  # fmt: skip


def test_errored_episodes_are_not_scored(tmp_path: Path) -> None:
    recap, harecap = write_runs(tmp_path)
    # two more tasks whose HaReCAP episodes hit a server outage (no calls answered)
    for task in ("t5", "t6"):
        write_episode(recap, task, (True, 4, 100, 10, 2, 0), method="recap")
        write_episode(harecap, task, (False, 0, 0, 0, 0, 0), method="harecap",
                      settings={"grounder": {"kind": "rules", "min_support": 2}},
                      termination="error")  # fmt: skip
    report = build_report([recap, harecap])
    success = {row[1]: row for row in rows(report, "success")}
    assert success["harecap s=2"][2] == MeanSE(0.75, math.sqrt(0.75 * 0.25 / 4), 4)
    assert success["harecap s=2"][3] == 2
    assert success["recap"][2].n == 6
    assert success["recap"][3] == 0
    assert any("Errored episodes" in n and "not scored" in n for n in report.table("success").notes)
    # the outage neither lowers success nor looks like savings: no pair holds an errored episode
    (comparison,) = report.comparisons
    assert {b.task_id for b, _ in comparison.pairs} == {"t1", "t2", "t3", "t4"}
    assert rows(report, "cost_all_tasks")[1][4] == 4
    names = [c.name for c in report.table("endings").columns]
    endings = {row[2]: dict(zip(names, row, strict=True)) for row in rows(report, "endings")}
    assert endings["harecap s=2"]["Scored"] == 4
    assert endings["harecap s=2"]["error"] == 2


def test_both_success_cost_table_is_paper_table_2(tmp_path: Path) -> None:
    report = build_report(list(write_runs(tmp_path)), seed=3)
    base, method = rows(report, "cost_both_success")
    # Both solve t1 and t2. Tokens: ReCAP 440 and 1320, HaReCAP 220 and 880.
    assert base[:5] == ("qwen", SUITE, 2, "recap", 2)
    assert base[5] == MeanSE(880.0, 440.0, 2)
    assert base[8] == MeanSE(5.0, 1.0, 2)
    assert method[:5] == ("qwen", SUITE, 2, "harecap s=2", 2)
    assert method[5] == MeanSE(550.0, 330.0, 2)
    assert method[6] == pytest.approx(1 - 550 / 880)  # 37.5%
    assert method[8] == MeanSE(3.0, 1.0, 2)
    assert method[9] == pytest.approx(1 - 3 / 5)  # 40%
    token_ci, call_ci = method[7], method[10]
    assert isinstance(token_ci, Interval)
    assert isinstance(call_ci, Interval)
    # Resamples are {t1,t1} (50%), {t2,t2} (33.3%) or mixed (37.5%).
    assert 1 / 3 - 1e-9 <= token_ci.low <= 0.375 <= token_ci.high <= 0.5 + 1e-9
    again = build_report(list(write_runs(tmp_path / "again")), seed=3)
    assert again.table("cost_both_success") == report.table("cost_both_success")


def test_all_tasks_cost_table(tmp_path: Path) -> None:
    report = build_report(list(write_runs(tmp_path)))
    base, method = rows(report, "cost_all_tasks")
    assert base[4] == 4
    assert base[5] == MeanSE(0.75, math.sqrt(0.75 * 0.25 / 4), 4)
    assert base[6].mean == pytest.approx(4510 / 4)
    assert method[6].mean == pytest.approx(2915 / 4)
    assert method[7] == pytest.approx(1 - 2915 / 4510)
    assert method[10] == pytest.approx(1 - 14 / 20)


def test_call_composition_is_paper_figure_1(tmp_path: Path) -> None:
    report = build_report(list(write_runs(tmp_path)))
    recap, harecap = rows(report, "call_composition")
    # ReCAP successes t1..t3: 12 calls, 5 grounding; all episodes: 20 calls, 9 grounding.
    assert recap[3:8] == (3, 12, 5, pytest.approx(5 / 12), pytest.approx(9 / 20))
    assert recap[8:] == (0.0, 0.0)
    # HaReCAP successes t1, t2, t4: 11 calls, 2 grounding; all: 14 calls, 2 grounding.
    assert harecap[3:8] == (3, 11, 2, pytest.approx(2 / 11), pytest.approx(2 / 14))
    assert harecap[8] == pytest.approx(7 / 4)


def test_tokens_per_success_and_cache_split(tmp_path: Path) -> None:
    report = build_report(list(write_runs(tmp_path)))
    recap, harecap = rows(report, "per_success")
    assert recap[3:] == (4, 3, 4510, pytest.approx(4510 / 3), pytest.approx(20 / 3))
    assert harecap[3:] == (4, 3, 2915, pytest.approx(2915 / 3), pytest.approx(14 / 3))
    recap_c, harecap_c = rows(report, "cached_tokens")
    assert recap_c[3:8] == (4100, 2050, 2050, 0.5, "20/20")
    assert recap_c[8] is None  # the baseline has no reduction of its own
    # Billable (uncached prompt + completion) on t1, t2: 240 + 720 vs 120 + 480.
    assert harecap_c[8] == pytest.approx(1 - 600 / 960)


def test_cache_columns_are_not_available_when_no_server_reports_them(tmp_path: Path) -> None:
    for task, spec in RECAP.items():
        write_episode(tmp_path / "r", task, spec, method="recap", cached=False)
    (row,) = rows(build_report([tmp_path / "r"]), "cached_tokens")
    assert row[4:8] == (None, None, None, "0/20")


def test_paired_tests_and_endings(tmp_path: Path) -> None:
    report = build_report(list(write_runs(tmp_path)))
    (test,) = rows(report, "paired_tests")
    # t1, t2 both; t3 only ReCAP; t4 only HaReCAP: b = c = 1, p = 2 * P(X <= 1 | n=2) = 1.
    assert test == ("qwen", SUITE, "harecap s=2 vs recap", 4, 2, 1, 1, 0, 0.0, 1.0)
    endings = rows(report, "endings")
    assert endings[0][3:5] == (4, 3)  # finished, goal
    assert endings[0][5] == 1  # max_steps


def test_simulated_runs_are_labelled_in_every_output(tmp_path: Path) -> None:
    for task, spec in RECAP.items():
        write_episode(tmp_path / "sim", task, spec, method="recap", model="sim", simulated=True)
    report = build_report([tmp_path / "sim"])
    assert report.simulated
    markdown = report.to_markdown()
    assert SIMULATED_BANNER in markdown
    assert all(SIMULATED_BANNER in t.notes for t in report.tables)
    assert rows(report, "success")[0][0] == "sim [SIMULATED]"
    write_report(report, tmp_path / "out")
    for table in report.tables:
        for suffix in (".csv", ".tex"):
            text = (tmp_path / "out" / f"{table.key}{suffix}").read_text()
            assert "SIMULATED" in text or (suffix == ".csv" and not table.rows), (table.key, suffix)
    assert SIMULATED_BANNER in (tmp_path / "out" / "report.md").read_text()
    assert "True" in (tmp_path / "out" / "episodes.csv").read_text()


def test_unfinished_episodes_are_left_out_and_noted(tmp_path: Path) -> None:
    recap, harecap = write_runs(tmp_path)
    write_episode(recap, "t5", (True, 3, 10, 1, 0, 0), method="recap", finished=False)
    report = build_report([recap, harecap])
    assert rows(report, "success")[0][2] == MeanSE(0.75, math.sqrt(0.75 * 0.25 / 4), 4)
    assert any("1 unfinished" in note for note in report.notes)
    assert rows(report, "endings")[0][-1] == 1


def test_shards_of_one_run_merge_and_duplicates_are_refused(tmp_path: Path) -> None:
    recap, harecap = write_runs(tmp_path)
    shard_a, shard_b = tmp_path / "h1", tmp_path / "h2"
    settings = {"grounder": {"min_support": 2}}
    for i, (task, spec) in enumerate(HARECAP.items()):
        write_episode(shard_a if i % 2 else shard_b, task, spec, method="harecap",
                      settings=settings)  # fmt: skip
    merged = build_report([recap, shard_a, shard_b])
    assert merged.table("cost_both_success") == build_report([recap, harecap]).table(
        "cost_both_success"
    )
    with pytest.raises(TrajectoryError, match="appears twice"):
        build_report([recap, harecap, shard_a])


def test_explicit_baseline_and_two_recap_runs(tmp_path: Path) -> None:
    recap, harecap = write_runs(tmp_path)
    other = tmp_path / "recap2"
    for task, spec in RECAP.items():
        write_episode(other, task, spec, method="recap", settings={"label": "recap-b"})
    with pytest.raises(TrajectoryError, match="--baseline"):
        build_report([recap, other, harecap])
    report = build_report([other, harecap], baselines=[recap])
    comparisons = {(c.baseline.label, c.method.label) for c in report.comparisons}
    assert comparisons == {("recap", "recap-b"), ("recap", "harecap s=2")}


def test_write_report_writes_markdown_csv_latex_and_png(tmp_path: Path) -> None:
    report = build_report(list(write_runs(tmp_path)))
    files = write_report(report, tmp_path / "out")
    names = {p.name for p in files}
    expected = {"report.md", "success.csv", "success.tex", "cost_both_success.csv",
                "call_composition.png", "success.png", "reductions.png",
                "episodes.csv"}  # fmt: skip
    assert expected <= names
    for path in files:
        if path.suffix == ".png":
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = list(
        csv.DictReader(io.StringIO((tmp_path / "out" / "cost_both_success.csv").read_text()))
    )
    assert float(table[1]["Avg. tokens"]) == 550.0
    assert float(table[1]["Avg. tokens_se"]) == 330.0
    assert float(table[1]["Token reduction"]) == pytest.approx(0.375)
    tex = (tmp_path / "out" / "cost_both_success.tex").read_text()
    assert "\\begin{tabular}" in tex
    assert "37.50\\%" in tex
    markdown = (tmp_path / "out" / "report.md").read_text()
    assert (
        "| qwen | robotouille/synchronous | 2 | harecap s=2 | 2 | 550 ± 330 | 37.50% |" in markdown
    )


def test_plots_without_matplotlib_say_how_to_install_it_and_write_nothing(
    tmp_path: Path, no_matplotlib: None
) -> None:
    report = build_report(list(write_runs(tmp_path)))
    with pytest.raises(HarecapError, match=r"pip install 'harecap\[plots\]'.*--no-plots"):
        write_report(report, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert {p.name for p in write_report(report, tmp_path / "out", plots=False)} >= {"report.md"}


def test_a_folder_of_run_directories_is_expanded(tmp_path: Path) -> None:
    recap, harecap = write_runs(tmp_path / "experiment")
    (recap / "results.jsonl").write_text('{"not": "a trajectory"}\n')
    aside = recap / "interrupted"
    aside.mkdir()
    (aside / "t1.1.jsonl").write_text((recap / "episodes" / "t1.jsonl").read_text())
    report = build_report([tmp_path / "experiment"])
    assert report.table("cost_both_success") == build_report([recap, harecap]).table(
        "cost_both_success"
    )


def test_a_group_without_finished_episodes_says_so(tmp_path: Path) -> None:
    react = tmp_path / "react"
    for task, spec in RECAP.items():
        write_episode(react, task, spec, method="react", finished=False)
    report = build_report([react])
    assert "0 finished episodes in 1 group (method x suite x model)." in report.notes
    assert (
        "'react' on robotouille/synchronous has no finished episodes, so it appears in no "
        "figure and no paired table." in report.notes
    )
    assert not any("no baseline run" in note for note in report.notes)


def test_a_write_that_fails_half_way_leaves_every_report_file_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A full disk while rewriting a report keeps the previous files as they were."""
    report = build_report(list(write_runs(tmp_path)))
    out = tmp_path / "out"
    before = {p.name: p.read_bytes() for p in write_report(report, out)}
    for name in ("report.md", "success.csv", "success.png"):

        def hidden_file_of(path: str, data: bytes, name: str = name) -> bool:
            return f".{name}." in path  # write_atomic's hidden file beside the report file

        with monkeypatch.context() as patch:  # the disk fills up half way through that file
            failed = fail_writes(
                patch, OSError(28, "No space left on device"), to=hidden_file_of, after_bytes=10
            )
            with pytest.raises(OSError, match="No space"):
                write_report(report, out)
        assert failed, name
        after = {p.name: p.read_bytes() for p in out.iterdir()}
        assert after == before, name
