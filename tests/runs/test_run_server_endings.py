"""What a real model server run must leave behind, played against the local server.

Each test runs the real Robotouille env through the composition root against
:class:`~harecap.llm.testserver.OpenAICompatServer`: how a ReAct episode ends after invalid
actions, what a refused call leaves in the trajectory, what a cached rerun records as latency,
and that the two reply-length settings are one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from harecap.config import RunConfig, config_from_data
from harecap.errors import ConfigError
from harecap.llm.testserver import OpenAICompatServer, Step
from harecap.report.build import build_report
from harecap.runs.layout import RunDir
from harecap.runs.results import EpisodeResult
from harecap.runs.runner import run_suite
from harecap.trajectory import Episode, FailedCall, LLMCall, read_episode

FLY = Step(content="Reasoning: I will fly.\nAction: Fly to the moon", prompt_tokens=50)
FINISH = Step(content="Reasoning: done.\nAction: Finish", prompt_tokens=50, delay_s=0.2)
CHECK = Step(content="OK", prompt_tokens=5)
"""The reply to the server check that a run sends before its first episode."""


def config(
    server: OpenAICompatServer, data: Path, kind: str = "react", **sections: Any
) -> RunConfig:
    agent = {"kind": kind, "prompt_pack": "robotouille_sync"}
    base: dict[str, Any] = {
        "env": {"kind": "robotouille", "data_dir": str(data)},
        "suite": {"name": "robotouille/synchronous",
                  "tasks": ["synchronous/0_cheese_sandwich/*"], "limit": 1},
        "model": {"kind": "openai", "base_url": server.base_url, "model": "test-model",
                  "max_retries": 2, "api_key_env": "HARECAP_NO_KEY"},
        "agent": agent,
        "grounder": {"kind": "exact" if kind == "recap" else "none"},
    }  # fmt: skip
    for name, update in sections.items():
        base[name] = {**base.get(name, {}), **update}
    return config_from_data(base)


def play(cfg: RunConfig, root: Path) -> tuple[EpisodeResult, Episode]:
    run_dir = RunDir(root)
    (result,) = run_suite(cfg, run_dir, workers=1)
    return result, read_episode(run_dir.root / result.episode_file)


def test_react_that_never_gives_a_valid_action_ends_with_invalid_action(
    tmp_path: Path, robotouille_data: Path
) -> None:
    with OpenAICompatServer([FLY], repeat_last=True, model="test-model") as server:
        result, episode = play(config(server, robotouille_data), tmp_path / "run")
        requests = len(server.chat_requests)
    assert (result.status, result.termination, result.n_calls) == ("done", "invalid_action", 15)
    assert requests == 1 + 15  # the server check, then 3 strikes of 5 tries
    assert episode.end is not None
    assert episode.end.error is not None
    assert episode.end.error.startswith("3 steps ran out of their 5 tries without a valid action")
    assert "Fly to the moon" in episode.end.error


def test_an_agent_that_finishes_says_why(tmp_path: Path, robotouille_data: Path) -> None:
    with OpenAICompatServer([CHECK, FINISH], model="test-model") as server:
        result, _ = play(config(server, robotouille_data), tmp_path / "run")
    assert result.termination == "agent_done"
    assert result.error == "the agent finished: agent_finished"


@pytest.mark.parametrize(
    ("agent", "step", "status", "retries"),
    [
        ("react", Step(status=400, error="unsupported value: 'temperature'"), 400, 0),
        ("recap", Step(status=500, retry_after_s=0.01), 500, 2),
    ],
)
def test_a_call_that_gets_no_reply_is_recorded(
    tmp_path: Path, robotouille_data: Path, agent: str, step: Step, status: int, retries: int
) -> None:
    with OpenAICompatServer([CHECK, step], repeat_last=True, model="test-model") as server:
        result, episode = play(config(server, robotouille_data, agent), tmp_path / "run")
        sent = server.chat_requests[-1].body["messages"]
    assert (result.status, result.n_calls, result.n_failed_calls) == ("error", 0, 1)
    (failed,) = episode.of_kind(FailedCall)
    assert (failed.call_id, failed.status, failed.retries, failed.model) == (
        0,
        status,
        retries,
        "test-model",
    )
    assert failed.error_type == "LLMError"
    assert f"HTTP {status}" in failed.error
    assert failed.latency_s > 0
    assert [{"role": m.role, "content": m.content} for m in episode.request(failed)] == sent
    assert (failed.node_id, failed.depth) == (("n0", 0) if agent == "recap" else (None, None))
    assert episode.end is not None
    assert episode.end.n_failed_calls == 1
    assert episode.of_kind(LLMCall) == []


def test_a_cached_rerun_records_the_time_it_took_and_the_original_latency(
    tmp_path: Path, robotouille_data: Path
) -> None:
    cache = {"cache": True, "cache_dir": str(tmp_path / "cache")}
    with OpenAICompatServer([FINISH], model="test-model") as server:  # no check with a cache
        cfg = config(server, robotouille_data, model=cache)
        _, first = play(cfg, tmp_path / "first")
        _, again = play(cfg, tmp_path / "again")
        requests = len(server.chat_requests)
    assert requests == 1
    (sent,) = first.of_kind(LLMCall)
    (cached,) = again.of_kind(LLMCall)
    assert not sent.from_cache
    assert sent.original_latency_s is None
    assert sent.latency_s >= 0.2  # the server's delay
    assert cached.from_cache
    assert cached.original_latency_s == sent.latency_s
    assert cached.latency_s != sent.latency_s
    assert first.end is not None
    assert again.end is not None
    assert first.end.llm_latency_s == sent.latency_s
    assert again.end.llm_latency_s == 0.0  # no request was sent


def test_the_reply_length_is_one_setting(tmp_path: Path, robotouille_data: Path) -> None:
    with OpenAICompatServer([CHECK, FINISH], model="test-model") as server:
        cfg = config(server, robotouille_data, model={"max_tokens": 256})
        _, episode = play(cfg, tmp_path / "run")
        body = server.chat_requests[1].body
        with pytest.raises(ConfigError, match=r"model.max_tokens=256 and agent.max_generation"):
            config(server, robotouille_data, model={"max_tokens": 256},
                   agent={"max_generation_tokens": 2048})  # fmt: skip
    assert body["max_tokens"] == 256
    assert cfg.agent.max_generation_tokens == 256
    assert episode.start.settings["agent"]["max_generation_tokens"] == 256


def test_the_report_of_a_run_whose_calls_all_failed_says_what_is_true(
    tmp_path: Path, robotouille_data: Path
) -> None:
    refused = Step(status=400, error="unsupported value: 'temperature'")
    with OpenAICompatServer([CHECK, refused], repeat_last=True, model="test-model") as server:
        play(config(server, robotouille_data), tmp_path / "run")
    report = build_report([tmp_path / "run"])
    assert (
        "'react' on robotouille/synchronous has no episodes that count (1 ended in an error), "
        "so it appears in no figure and no paired table." in report.notes
    )
    assert not any("no baseline run" in note for note in report.notes)
    endings = report.table("endings")
    (row,) = endings.rows
    counts = dict(zip([c.name for c in endings.columns], row, strict=True))
    assert (counts["Scored"], counts["error"], counts["failed calls"]) == (0, 1, 1)
