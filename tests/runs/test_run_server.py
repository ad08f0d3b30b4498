"""A whole run through the composition root against the local OpenAI-compatible server.

The server injects 429s, 500s, a timeout, a malformed body and a reply that is not a plan;
the run must finish with every episode either done or recorded as an error.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harecap.config import config_from_data
from harecap.llm.testserver import OpenAICompatServer, Step
from harecap.runs.layout import RunDir
from harecap.runs.runner import run_suite
from harecap.trajectory import LLMCall, read_episode

WAIT = Step(content=json.dumps({"think": "wait", "subtasks": ["Do nothing", "Do nothing"]}),
            prompt_tokens=100, completion_tokens=10, cached_tokens=60)  # fmt: skip
SCRIPT = [
    # The server check before the first episode (a one-token request).
    WAIT,
    # Episode 1: every call needs one retry (429, 500, a malformed 200 body).
    Step(status=429, retry_after_s=0.01), WAIT,
    Step(status=500, retry_after_s=0.01), WAIT,
    Step(fault="malformed"), WAIT,
    # Episode 2: a reply that is not a plan (the agent asks again), a timed-out attempt.
    Step(content="this is not JSON", prompt_tokens=100, completion_tokens=5),
    Step(delay_s=2.0), WAIT,
    WAIT,
    # Episode 3: the server fails three times in a row: past the retry budget.
    Step(status=500, retry_after_s=0.01), Step(status=500, retry_after_s=0.01),
    Step(status=500, retry_after_s=0.01),
]  # fmt: skip


@pytest.mark.slow
def test_run_against_a_faulty_server_finishes_every_episode(
    tmp_path: Path, robotouille_data: Path
) -> None:
    with OpenAICompatServer(SCRIPT, model="test-model") as server:
        cfg = config_from_data(
            {
                "method": "recap",
                "env": {"kind": "robotouille", "data_dir": str(robotouille_data)},
                "suite": {"name": "robotouille/synchronous",
                          "tasks": ["synchronous/0_cheese_sandwich/*"], "limit": 3},
                "model": {"kind": "openai", "base_url": server.base_url, "model": "test-model",
                          "timeout_s": 0.5, "max_retries": 2, "api_key_env": "HARECAP_NO_KEY"},
                "agent": {"kind": "recap", "prompt_pack": "robotouille_sync", "max_calls": 3},
                "grounder": {"kind": "exact"},
            }
        )  # fmt: skip
        run_dir = RunDir(tmp_path / "run")
        results = run_suite(cfg, run_dir, workers=1)
    assert [r.status for r in results] == ["done", "done", "error"]
    assert [r.termination for r in results] == ["max_calls", "max_calls", "error"]
    assert results[2].error is not None
    assert results[2].error.startswith("LLMError")
    episodes = [read_episode(run_dir.root / r.episode_file) for r in results]
    assert all(e.finished for e in episodes)
    first = episodes[0].of_kind(LLMCall)
    assert [c.retries for c in first] == [1, 1, 1]
    assert [c.usage.cached_tokens for c in first] == [60, 60, 60]
    assert results[0].prompt_tokens == 300
    assert results[0].cached_tokens == 180
    assert results[0].steps == 3  # each plan's "Do nothing" ran through the exact shortcut
    second = episodes[1].of_kind(LLMCall)
    assert second[0].parse_error is not None
    assert [c.retries for c in second] == [0, 1, 0]
    assert episodes[2].end is not None
    assert episodes[2].end.traceback is not None
    assert len(server.chat_requests) == len(SCRIPT)
    assert episodes[0].start.id_pattern  # the composition root recorded the env's id syntax
    assert episodes[0].start.settings["grounder"]["kind"] == "exact"
