"""The official request through a whole run: JSON mode, its fallback, and a short server context.

Each run plays the simulated LLM behind the local OpenAI-compatible server, so the requests go
through the real HTTP client and the server records them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from harecap.config import config_from_data
from harecap.llm.testserver import OpenAICompatServer
from harecap.runs.layout import RunDir
from harecap.runs.notes import fidelity_notes
from harecap.runs.results import EpisodeResult
from harecap.runs.runner import run_suite
from harecap.sim import SimConfig, SimModel
from harecap.trajectory import LLMCall, WindowTrim, read_episode

JSON_OBJECT = {"type": "json_object"}


def _agent_bodies(server: OpenAICompatServer) -> list[dict[str, Any]]:
    """The request bodies of the agents' calls, without the one-token server check of each run."""
    return [r.body for r in server.chat_requests if r.body.get("max_tokens") != 1]


def _run(
    tmp_path: Path, robotouille_data: Path, server: OpenAICompatServer, **agent: Any
) -> tuple[list[EpisodeResult], RunDir]:
    kind = agent.pop("kind", "recap")
    cfg = config_from_data(
        {
            "env": {"kind": "robotouille", "data_dir": str(robotouille_data)},
            "suite": {"name": "robotouille/synchronous", "limit": 1},
            "model": {"kind": "openai", "base_url": server.base_url, "model": server.model,
                      "api_key_env": "HARECAP_NO_KEY", "max_retries": 0, "tokenizer": "qwen3.5"},
            "agent": {"kind": kind, "prompt_pack": "robotouille_sync", "max_calls": 16, **agent},
            "grounder": {"kind": "exact" if kind == "recap" else "none"},
        }
    )  # fmt: skip
    run_dir = RunDir(tmp_path / f"run-{kind}-{len(list(tmp_path.iterdir()))}")
    return run_suite(cfg, run_dir, workers=1), run_dir


@pytest.fixture
def sim(robotouille_data: Path) -> SimModel:
    return SimModel(SimConfig(robotouille_dir=robotouille_data))


def test_every_recap_request_asks_for_json_mode_and_the_baselines_do_not(
    tmp_path: Path, robotouille_data: Path, sim: SimModel
) -> None:
    with OpenAICompatServer(responder=sim.responder, model=sim.name) as server:
        results, _ = _run(tmp_path, robotouille_data, server)
        recap_requests = len(_agent_bodies(server))
        _run(tmp_path, robotouille_data, server, kind="react")
    bodies = _agent_bodies(server)
    assert results[0].status == "done"
    assert recap_requests > 3
    assert all(b["response_format"] == JSON_OBJECT for b in bodies[:recap_requests])
    assert all("response_format" not in b for b in bodies[recap_requests:])


def test_a_server_without_json_mode_is_asked_again_without_it(
    tmp_path: Path, robotouille_data: Path, sim: SimModel
) -> None:
    with OpenAICompatServer(
        responder=sim.responder, model=sim.name, reject_fields=["response_format"]
    ) as server:
        results, run_dir = _run(tmp_path, robotouille_data, server)
    bodies = _agent_bodies(server)
    assert bodies[0]["response_format"] == JSON_OBJECT  # refused with a 400
    assert bodies[1]["messages"] == bodies[0]["messages"]  # the same call, without the field
    assert all("response_format" not in b for b in bodies[1:])
    assert results[0].status == "done"
    assert results[0].n_calls == len(bodies) - 1
    assert results[0].deviations["json_mode_refused"] == 1
    episode = read_episode(run_dir.root / results[0].episode_file)
    assert episode.start.settings["model"]["json_mode"] is True
    assert any("JSON mode refused" in line for line in fidelity_notes(results, run_dir))


def _first_prompts(
    tmp_path: Path, robotouille_data: Path, sim: SimModel, **agent: Any
) -> list[int]:
    with OpenAICompatServer(responder=sim.responder, model=sim.name) as server:
        results, run_dir = _run(tmp_path, robotouille_data, server, **agent)
    calls = read_episode(run_dir.root / results[0].episode_file).of_kind(LLMCall)
    return [c.usage.prompt_tokens for c in calls]


def _refused_run(
    tmp_path: Path, robotouille_data: Path, sim: SimModel, size: int, **agent: Any
) -> tuple[list[EpisodeResult], RunDir, OpenAICompatServer]:
    """A run against a server that refuses prompts over ``size`` tokens without publishing it."""
    with OpenAICompatServer(
        responder=sim.responder, model=sim.name, context_size=size, publish_context=False
    ) as server:
        results, run_dir = _run(tmp_path, robotouille_data, server, **agent)
    return results, run_dir, server


def _went_on_after_refusals(
    results: list[EpisodeResult], run_dir: RunDir, size: int
) -> list[WindowTrim]:
    """Check the episode finished with its calls within ``size``; return its refusal trims."""
    assert results[0].status == "done", results[0].error
    episode = read_episode(run_dir.root / results[0].episode_file)
    trims = [t for t in episode.of_kind(WindowTrim) if t.reason == "server_context"]
    assert trims
    assert trims[0].n_dropped > 0
    calls = episode.of_kind(LLMCall)
    assert len(calls) > 6  # calls went on after the refusal
    assert all(c.usage.prompt_tokens <= size for c in calls)
    return trims


def test_a_context_refusal_trims_old_messages_and_the_episode_goes_on(
    tmp_path: Path, robotouille_data: Path, sim: SimModel
) -> None:
    size = _first_prompts(tmp_path, robotouille_data, sim)[5] - 1  # the sixth call is too long
    results, run_dir, _ = _refused_run(tmp_path, robotouille_data, sim, size)
    trims = _went_on_after_refusals(results, run_dir, size)
    assert results[0].deviations["server_context_keeps_init"] == len(trims)
    notes = fidelity_notes(results, run_dir)
    assert "context limit: 30,000 tokens (agent.max_context_tokens)" in notes


def test_a_published_context_size_sets_the_budget(
    tmp_path: Path, robotouille_data: Path, sim: SimModel
) -> None:
    prompts = _first_prompts(tmp_path, robotouille_data, sim)
    size = prompts[5] - 1 + 2048  # the budget reserves max_generation_tokens for the reply
    with OpenAICompatServer(responder=sim.responder, model=sim.name, context_size=size) as server:
        results, run_dir = _run(tmp_path, robotouille_data, server)
    episode = read_episode(run_dir.root / results[0].episode_file)
    assert episode.start.settings["context_limit"] == {"tokens": size, "source": "server"}
    reasons = {t.reason for t in episode.of_kind(WindowTrim)}
    assert "token_budget" in reasons
    assert "server_context" not in reasons
    assert f"context limit: {size:,} tokens" in fidelity_notes(results, run_dir)[0]


def test_a_context_refusal_trims_a_react_history_and_keeps_the_system_message(
    tmp_path: Path, robotouille_data: Path, sim: SimModel
) -> None:
    prompts = _first_prompts(tmp_path, robotouille_data, sim, kind="react", history="full")
    assert prompts[5] > prompts[0]  # the full history grows
    size = prompts[5] - 1  # the sixth call is one token too long for this server
    results, run_dir, server = _refused_run(
        tmp_path, robotouille_data, sim, size, kind="react", history="full"
    )
    trims = _went_on_after_refusals(results, run_dir, size)
    assert len(trims) == 1  # the kept history is trimmed too: later steps are not refused again
    sent = [b["messages"] for b in _agent_bodies(server)]
    assert len(sent) == results[0].n_calls + 1  # the refused request, sent again shorter
    system = sent[0][0]
    assert system["role"] == "system"
    assert "Your current task" not in system["content"]
    assert all(messages[0] == system for messages in sent)  # pinned through every trim
    refused = next(i for i, m in enumerate(sent) if len(sent[i + 1]) < len(m))
    assert sent[refused + 1][-1] == sent[refused][-1]  # the step being asked is kept


def test_server_context_drop_0_ends_a_react_episode_with_the_servers_error(
    tmp_path: Path, robotouille_data: Path, sim: SimModel
) -> None:
    size = _first_prompts(tmp_path, robotouille_data, sim, kind="react", history="full")[5] - 1
    results, _, _ = _refused_run(
        tmp_path, robotouille_data, sim, size, kind="react", history="full", server_context_drop=0
    )
    assert results[0].status == "error"
    assert (results[0].error or "").startswith("ContextLengthExceeded:")


def test_a_refused_cot_request_with_nothing_to_drop_ends_with_max_tokens(
    tmp_path: Path, robotouille_data: Path, sim: SimModel
) -> None:
    # the system message and one step message: nothing that may be dropped
    size = _first_prompts(tmp_path, robotouille_data, sim, kind="cot")[0] - 1
    results, _, _ = _refused_run(tmp_path, robotouille_data, sim, size, kind="cot")
    assert results[0].termination == "max_tokens"
    assert "refused the request as longer than its context" in (results[0].error or "")
    assert "only the 1 pinned message(s) and the prompt" in (results[0].error or "")
