"""Totals never mix in tokens that are not the server's own numbers without saying so."""

from __future__ import annotations

import json
from pathlib import Path

from harecap.llm.testserver import OpenAICompatServer
from tests.conftest import HarecapCommand
from tests.test_cli_server_check import WAIT, args

NO_USAGE = WAIT.model_copy(update={"usage": False})


def test_calls_without_usage_are_counted_locally_and_said_so(
    harecap: HarecapCommand, robotouille_data: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    # The server check, then one call with usage and the rest without.
    with OpenAICompatServer([WAIT, WAIT, NO_USAGE], repeat_last=True) as server:
        done = harecap(*args(server.base_url, robotouille_data, out, "--limit", "1", "--set",
                             "model.tokenizer=qwen3.5", model="scripted-model"))  # fmt: skip
    assert done.code == 0, done.err
    row = json.loads((out / "results.jsonl").read_text().splitlines()[0])
    assert row["n_calls"] == 2
    assert row["n_local_usage_calls"] == 1
    assert 0 < row["local_usage_tokens"] < row["prompt_tokens"] + row["completion_tokens"]
    assert row["n_unmetered_calls"] == 0
    assert "local token counts: 1 of 2 calls had no usage from the server" in done.out

    report = harecap("report", out, "-o", tmp_path / "report", "--no-plots")
    assert report.code == 0, report.err
    markdown = (tmp_path / "report" / "report.md").read_text(encoding="utf-8")
    assert "1 of 2 calls had no usage from the server" in markdown
    assert f"their {row['local_usage_tokens']:,} tokens" in markdown


def test_calls_without_any_count_are_named_unmetered(
    harecap: HarecapCommand, robotouille_data: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    with OpenAICompatServer([WAIT, NO_USAGE], repeat_last=True) as server:
        done = harecap(*args(server.base_url, robotouille_data, out, "--limit", "1",
                             model="scripted-model"))  # fmt: skip
    assert done.code == 0, done.err
    row = json.loads((out / "results.jsonl").read_text().splitlines()[0])
    assert (row["n_calls"], row["n_unmetered_calls"], row["prompt_tokens"]) == (2, 2, 0)
    assert "unmetered calls: 2 of 2 calls had no usage from the server" in done.out
