"""The sim served over HTTP (the test server's responder hook) plays exactly as in-process."""

from __future__ import annotations

import json
import subprocess
import sys
import urllib.request
from collections.abc import Callable
from pathlib import Path
from typing import Any

from harecap.core import Message
from harecap.envs.alfworld import AlfworldEnv
from harecap.envs.alfworld import load_suite as alfworld_suite
from harecap.envs.robotouille import RobotouilleEnv, load_suite
from harecap.llm import ModelConfig, OpenAICompatModel
from harecap.llm.chat_template import render_prompt
from harecap.llm.testserver import OpenAICompatServer
from harecap.sim import SimModel
from harecap.sim.prefix import common_prefix

Play = Callable[..., Any]


def _client(server: OpenAICompatServer, name: str) -> OpenAICompatModel:
    config = ModelConfig(base_url=server.base_url, model=name, tokenizer="qwen3.5", max_retries=0)
    return OpenAICompatModel(config)


def test_http_gives_the_same_trajectory(
    sim_factory: Callable[..., SimModel],
    robotouille_data: Path,
    household: AlfworldEnv,
    play: Play,
) -> None:
    local, served = sim_factory(seed=5), sim_factory(seed=5)
    task = load_suite("robotouille/synchronous", robotouille_data)[10]  # lettuce sandwich
    tiny = alfworld_suite("alfworld/tiny")[2]  # clean a mug
    with OpenAICompatServer(responder=served.responder, model=served.name) as server:
        client = _client(server, served.name)
        for env, t in ((RobotouilleEnv(robotouille_data), task), (household, tiny)):
            direct = play(local, env, t)
            remote = play(client, env, t)
            assert remote.signature() == direct.signature()
            assert [a.action for a in remote.actions] == [a.action for a in direct.actions]
            assert remote.end.success == direct.end.success
            assert remote.end.usage.prompt_tokens == direct.end.usage.prompt_tokens
            assert remote.end.usage.completion_tokens == direct.end.usage.completion_tokens
            assert all(c.model == "sim:default" for c in remote.calls)
            assert all(c.usage_source == "server" for c in remote.calls)
            assert all(c.local_prompt_tokens == c.usage.prompt_tokens for c in remote.calls)
        client.close()
    assert len(server.chat_requests) == len(direct.calls) + len(
        play(local, RobotouilleEnv(robotouille_data), task).calls
    )


def test_served_sim_reports_cached_tokens_as_a_shared_prefix_cache_replies_unchanged(
    sim_factory: Callable[..., SimModel], robotouille_data: Path, play: Play
) -> None:
    """Over HTTP the cache is the server's: the longest prefix shared with recent requests."""
    task = load_suite("robotouille/synchronous", robotouille_data)[0]
    kitchen = RobotouilleEnv(robotouille_data)
    bare = play(sim_factory(), kitchen, task)  # in-process, no episode named: no cache
    served = sim_factory()
    with OpenAICompatServer(responder=served.responder, model=served.name) as server:
        client = _client(server, served.name)
        remote = play(client, kitchen, task)
        again = play(client, kitchen, task)  # a second client run of the same task
        client.close()
    assert remote.signature() == bare.signature() == again.signature()
    assert [a.action for a in remote.actions] == [a.action for a in bare.actions]
    assert all(c.usage.cached_tokens is None for c in bare.calls)
    counter = served.counter
    assert counter is not None
    prompts = [
        counter.encode(
            render_prompt(
                [Message(m["role"], m["content"]) for m in r.body["messages"]],
                family="qwen3.5",
                enable_thinking=served.config.enable_thinking,
            )
        )
        for r in server.chat_requests
    ]
    expected = [0] + [
        min(len(ids) - 1, max(common_prefix(ids, old) for old in prompts[max(0, i - 64) : i]))
        for i, ids in enumerate(prompts[1:], start=1)
    ]
    reported = [c.usage.cached_tokens for c in (*remote.calls, *again.calls)]
    assert reported == expected
    assert sum(reported[1:]) > 0
    # The second run of the task finds every prompt but the last token cached.
    assert [c.usage.cached_tokens for c in again.calls][:3] == [
        c.usage.prompt_tokens - 1 for c in again.calls[:3]
    ]


def test_harecap_serve_sim_answers(robotouille_data: Path) -> None:
    command = [sys.executable, "-c", "from harecap.cli import main; main()", "serve", "--sim"]
    command += ["--robotouille-dir", str(robotouille_data)]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as p:
        try:
            assert p.stdout is not None
            base_url = p.stdout.readline().strip()
            assert base_url.startswith("http://127.0.0.1:")
            with urllib.request.urlopen(base_url + "/models") as reply:
                assert json.load(reply)["data"][0]["id"] == "sim:default"
            body = {"model": "sim:default", "messages": [{"role": "user", "content": "hi"}]}
            request = urllib.request.Request(
                base_url + "/chat/completions",
                json.dumps(body).encode(),
                {"Content-Type": "application/json"},
            )
            with urllib.request.urlopen(request) as reply:
                answer = json.load(reply)
            assert answer["model"] == "sim:default"
            assert "simulated LLM" in answer["choices"][0]["message"]["content"]
            assert answer["usage"]["prompt_tokens"] > 0
        finally:
            p.terminate()
