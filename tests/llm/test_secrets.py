"""API keys stay out of everything harecap keeps: errors, replies, configs, run folders."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.config import load_config
from harecap.errors import ConfigError, LLMError
from harecap.llm import ModelConfig
from harecap.llm.testserver import OpenAICompatServer, Step
from tests.conftest import HarecapCommand
from tests.llm.conftest import MakeClient, StartServer
from tests.test_cli_server_check import args

KEY = "sk-live-7f3a9c2e4b1d8a6f0e5c3b2a"


@pytest.fixture
def key(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setenv("HARECAP_TEST_API_KEY", KEY)
    return KEY


def _messages() -> list:  # type: ignore[type-arg]
    from harecap.core import Message

    return [Message("user", "Make tea.")]


def test_an_error_body_echoing_the_key_is_redacted(
    serve: StartServer, client: MakeClient, key: str
) -> None:
    server = serve([Step(status=400, echo_headers=True, error="bad request; you sent")])
    with pytest.raises(LLMError) as raised:
        client(server, max_retries=0).complete(_messages())
    assert server.chat_requests[0].headers["authorization"] == f"Bearer {key}"  # it was echoed
    message = str(raised.value)
    assert "HTTP 400" in message
    assert key not in message
    assert "[REDACTED]" in message


def test_a_reply_echoing_the_key_keeps_no_key(
    serve: StartServer, client: MakeClient, key: str
) -> None:
    server = serve([Step(content="ok", echo_headers=True)])
    completion = client(server).complete(_messages())
    assert completion.text.startswith("ok")
    assert key not in completion.text


@pytest.mark.parametrize(
    "name", ["hf_AbCdEfGhIjKlMnOpQrStUvWxYz12", "ghp_abcdefghijklmnopqrstuvwxyz0123456789"]
)
def test_a_key_given_as_the_variable_name_is_refused_without_echo(
    name: str, tmp_path: Path
) -> None:
    with pytest.raises(ValueError, match="looks like a key") as raised:
        ModelConfig(base_url="http://127.0.0.1:8000/v1", model="m", api_key_env=name)
    assert name not in str(raised.value)
    config = tmp_path / "c.yaml"
    config.write_text(
        "env: {kind: robotouille}\nsuite: {name: robotouille/synchronous}\n"
        f"model: {{kind: openai, base_url: 'http://127.0.0.1:8000/v1', model: m, "
        f"api_key_env: {name}}}\n",
        encoding="utf-8",
    )
    with pytest.raises(ConfigError, match="looks like a key") as loaded:
        load_config(config)
    assert name not in str(loaded.value)


@pytest.mark.parametrize(
    "url",
    ["http://127.0.0.1:8000/v1?api_key=s3cr3tvalue", "https://h.example/v1?key=s3cr3tvalue&x=1",
     "https://h.example/v1?access_token=s3cr3tvalue"],
)  # fmt: skip
def test_a_key_in_the_base_url_is_refused_without_echo(url: str, tmp_path: Path) -> None:
    config = tmp_path / "c.yaml"
    config.write_text(
        f"env: {{kind: robotouille}}\nsuite: {{name: robotouille/synchronous}}\n"
        f"model: {{kind: openai, base_url: '{url}', model: m}}\n",
        encoding="utf-8",
    )
    with pytest.raises(ConfigError, match="must not carry a key in its query string") as raised:
        load_config(config)
    assert "s3cr3tvalue" not in str(raised.value)


def test_a_plain_azure_style_query_is_allowed() -> None:
    config = ModelConfig(base_url="https://h.example/v1?api-version=2024-06-01", model="m")
    assert config.base_url is not None


def test_a_run_against_a_server_echoing_the_key_stores_it_nowhere(
    harecap: HarecapCommand,
    robotouille_data: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    step = Step(status=500, echo_headers=True, retry_after_s=0.001)
    with OpenAICompatServer([step], repeat_last=True, model="test-model") as server:
        done = harecap(*args(server.base_url, robotouille_data, tmp_path / "run", "--limit", "2"))
        assert any(r.headers.get("authorization") == f"Bearer {KEY}" for r in server.chat_requests)
    assert done.code != 0  # every episode failed on the server's error
    files = [p for p in (tmp_path / "run").rglob("*") if p.is_file()]
    assert any(p.name == "results.jsonl" for p in files)
    assert any(b"HTTP 500" in p.read_bytes() for p in files)  # the error was kept ...
    for path in files:
        assert KEY.encode() not in path.read_bytes(), path  # ... without the key
    assert KEY not in done.out + done.err_line
