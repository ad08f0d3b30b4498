"""ModelConfig validation, secrets, thinking mode and make_model."""

from __future__ import annotations

import json

import pytest
from pydantic import ValidationError

from harecap.core import Message
from harecap.errors import ConfigError
from harecap.llm import ModelConfig, OpenAICompatModel, ScriptedModel, make_model
from harecap.llm.config import check_consistent, resolve_api_key, thinking_for_count
from harecap.llm.wire import request_identity


def test_defaults() -> None:
    config = ModelConfig(base_url="http://localhost:8000/v1/", model="m")
    assert config.base_url == "http://localhost:8000/v1"  # trailing slash dropped
    assert (config.max_tokens, config.api_key_env, config.tokenizer) == (
        2048,
        "OPENAI_API_KEY",
        "none",
    )
    assert (config.cache, config.json_mode, config.enable_thinking) == (False, None, None)


def test_is_frozen_and_rejects_unknown_keys() -> None:
    config = ModelConfig()
    with pytest.raises(ValidationError):
        config.model = "x"  # type: ignore[misc]
    with pytest.raises(ValidationError, match="temprature"):
        ModelConfig.model_validate({"temprature": 0.5})


def test_every_field_has_a_docstring() -> None:
    for name, field in ModelConfig.model_fields.items():
        assert field.description, f"ModelConfig.{name} has no docstring"


def test_api_key_env_must_name_a_variable() -> None:
    with pytest.raises(ValidationError, match="not hold the key itself"):
        ModelConfig(api_key_env="sk-live-abcdef0123456789")


def test_base_url_rejects_credentials_and_non_http() -> None:
    with pytest.raises(ValidationError, match="must not contain credentials"):
        ModelConfig(base_url="https://user:secret@api.example.com/v1")
    with pytest.raises(ValidationError, match="http"):
        ModelConfig(base_url="localhost:8000")


def test_dump_contains_no_secret(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MY_KEY", "sk-very-secret")
    config = ModelConfig(base_url="https://api.example.com/v1", model="m", api_key_env="MY_KEY")
    assert resolve_api_key(config) == "sk-very-secret"
    assert "sk-very-secret" not in json.dumps(config.model_dump(mode="json"))
    assert "sk-very-secret" not in json.dumps(request_identity(config))


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "[::1]"])
def test_local_servers_get_a_placeholder_key(host: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    assert resolve_api_key(ModelConfig(base_url=f"http://{host}:8000/v1")) == "EMPTY"


def test_thinking_for_count() -> None:
    off = {"chat_template_kwargs": {"enable_thinking": False}}
    assert thinking_for_count(ModelConfig(extra_body=off)) is False
    assert thinking_for_count(ModelConfig(enable_thinking=True)) is True
    assert thinking_for_count(ModelConfig(extra_body={"reasoning_effort": "none"})) is False
    assert thinking_for_count(ModelConfig(extra_body={"reasoning_effort": "high"})) is None


def test_contradicting_thinking_settings_are_rejected() -> None:
    on = {"chat_template_kwargs": {"enable_thinking": True}}
    with pytest.raises(ConfigError, match="contradicts"):
        check_consistent(ModelConfig(enable_thinking=False, extra_body=on))
    check_consistent(ModelConfig(enable_thinking=True, extra_body=on))


def test_make_model_builds_each_kind() -> None:
    scripted = make_model(ModelConfig(kind="scripted", model="demo", replies=("x",)))
    assert isinstance(scripted, ScriptedModel)
    assert scripted.name == "demo"
    assert scripted.complete([Message("user", "hi")]).text == "x"
    http = make_model(ModelConfig(base_url="http://127.0.0.1:9/v1", model="m", tokenizer="qwen3"))
    assert isinstance(http, OpenAICompatModel)
    assert http.counter is not None
    assert http.counter.name == "qwen3"
    http.close()


def test_make_model_refuses_sim_with_a_pointer() -> None:
    with pytest.raises(ConfigError, match=r"built by harecap\.sim"):
        make_model(ModelConfig(kind="sim"))
