"""The paper's published figures as data, and the scoreboard that holds a report against them."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.errors import ConfigError
from harecap.report.build import build_report
from harecap.report.published import library_size, paper_model, published
from harecap.report.tables import Shown
from tests.report.test_report_build import HARECAP, RECAP, write_episode

SYNC = "robotouille/synchronous"


def test_the_published_file_holds_every_results_table() -> None:
    rows = published()
    by_table = {r.table for r in rows}
    assert by_table == {"robo-success", "robo-both-success", "alfworld-cross-model",
                        "alfworld-both-success", "robo-cross-model-success",
                        "robo-gemma-both-success", "fig-grounding-share"}  # fmt: skip

    def value(**keys: object) -> float:
        (found,) = [r for r in rows if all(getattr(r, k) == v for k, v in keys.items())]
        return found.value

    assert value(table="robo-success", suite=SYNC, method="recap") == 0.75
    assert value(table="robo-both-success", suite="robotouille/asynchronous", support=2,
                 metric="token_reduction") == 0.1793  # fmt: skip
    assert value(table="alfworld-both-success", model="qwen3.5-9b", method="harecap",
                 metric="avg_calls") == 22.65  # fmt: skip
    assert value(table="fig-grounding-share", suite="alfworld/eval_out_of_distribution") == 0.4573
    assert len(rows) == 124
    assert library_size()["rules"] == 329
    assert library_size()["source_trajectories"] == 121


def _runs(tmp_path: Path, model: str, *, simulated: bool = False) -> list[Path]:
    recap, harecap = tmp_path / "recap", tmp_path / "harecap"
    for task, spec in RECAP.items():
        write_episode(recap, task, spec, method="recap", model=model, simulated=simulated)
    for task, spec in HARECAP.items():
        write_episode(harecap, task, spec, method="harecap", model=model, simulated=simulated,
                      settings={"grounder": {"kind": "rules", "min_support": 2}})  # fmt: skip
    return [recap, harecap]


def test_a_reproduction_gets_its_scoreboard_without_a_flag(tmp_path: Path) -> None:
    report = build_report(_runs(tmp_path, "Qwen/Qwen3.5-27B"))
    table = report.table("paper")
    rows = {(r[4], r[6]): [c.value if isinstance(c, Shown) else c for c in r] for r in table.rows}
    success = rows["recap", "success_rate"]
    assert success[7] == 0.75  # published
    assert success[8] == 0.75  # ours: 3 of 4
    assert success[10] == 0.0  # the difference
    assert success[11] == "yes"
    assert rows["harecap s=2", "success_rate"][8] == 0.75
    assert rows["harecap s=2", "both_success_n"][8] == 2.0  # t1 and t2
    # ReCAP on the both-success tasks: 4 x 110 and 6 x 220 tokens, HaReCAP 2 x 110 and 4 x 220
    assert rows["recap", "avg_tokens"][8] == (440 + 1320) / 2
    assert rows["harecap s=2", "token_reduction"][8] == pytest.approx(1 - 1100 / 1760)
    assert all(r[3] == SYNC for r in table.rows)
    markdown = report.to_markdown()
    assert "### The paper's figures beside ours" in markdown
    # Each row in its metric's format: rates in percent, tokens whole, calls with decimals.
    assert (
        "| recap | n/a | success_rate | 75.00% | 75.00% | [30.06%, 95.44%] | 0.00% | yes |"
        in markdown
    )
    assert "| recap | 2 | avg_tokens | 772,053 | 880 | [18, 1,742] | -771,173 | no |" in markdown
    assert "| recap | 2 | avg_calls | 32.22 |" in markdown
    assert "| token_reduction | 14.67% | 37.50% |" in markdown
    csv = table.to_csv().splitlines()
    assert "Ours 95% CI_low,Ours 95% CI_high" in csv[0]
    assert any(",0.1467,0.375," in line for line in csv)  # raw fractions in the CSV


def test_no_scoreboard_for_an_unknown_model_and_a_labelled_one_for_a_chosen_sim(
    tmp_path: Path,
) -> None:
    assert "paper" not in {t.key for t in build_report(_runs(tmp_path / "a", "llama-3")).tables}
    sim = build_report(_runs(tmp_path / "b", "sim:default", simulated=True),
                       paper_model="qwen3.5-27b")  # fmt: skip
    table = sim.table("paper")
    assert table.rows[0][2] == "sim:default [SIMULATED]"
    assert any("[SIMULATED] rows compare harecap's simulated LLM" in n for n in table.notes)
    with pytest.raises(ConfigError, match=r"the paper's models are qwen3\.5-27b"):
        build_report(_runs(tmp_path / "c", "m"), paper_model="gpt-5")


def test_model_names_match_the_papers_models() -> None:
    assert paper_model("Qwen3.5-27B") == "qwen3.5-27b"
    assert paper_model("qwen3.5-9b-instruct-awq") == "qwen3.5-9b"
    assert paper_model("Qwen/Qwen3.5-90B") is None
    assert paper_model("sim:gemma4-26b") == "gemma4-26b"  # a profile fitted to it
    assert paper_model("sim:default") is None
