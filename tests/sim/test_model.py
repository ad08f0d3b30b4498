"""The sim as a ChatModel: config, labels, usage like a server, determinism."""

from __future__ import annotations

import random

import pytest
from pydantic import ValidationError

from harecap.core import Message, Role
from harecap.llm import get_counter
from harecap.sim import PROFILES, SimConfig, SimModel, make_sim
from harecap.sim.errors import Dice, skill_of
from harecap.sim.model import NOT_AN_AGENT


def test_config_is_strict_and_frozen() -> None:
    config = SimConfig(seed=3, profile="sloppy", rates={"json_error": 0.5})
    assert config.kind == "sim"
    assert config.model_name == "sim:sloppy"
    assert config.effective_rates().json_error == 0.5
    assert config.effective_rates().detour == PROFILES["sloppy"].detour
    with pytest.raises(ValidationError):
        SimConfig(profile="brilliant")
    with pytest.raises(ValidationError):
        SimConfig(temperature=0.2)  # type: ignore[call-arg]
    with pytest.raises(ValidationError):
        SimConfig(rates={"json_error": 2.0})
    with pytest.raises(ValidationError):
        config.seed = 4  # type: ignore[misc]


def test_labelled_simulated() -> None:
    model = make_sim(SimConfig(tokenizer="none"))
    assert model.is_simulated
    completion = model.complete([Message("user", "What is 2 + 2?")])
    assert completion.text == NOT_AN_AGENT
    assert completion.model == "sim:default"
    assert completion.usage_source == "none"


def _conversation(seed: int) -> list[Message]:
    draw = random.Random(seed)
    words = ["Move robot1 from table1 to stove1", "tomato", "é", "  spaced  ", "\n\nnew", "{}", "ü"]
    messages = []
    for i in range(draw.randint(1, 8)):
        role: Role = "user" if i % 2 == 0 else "assistant"
        text = " ".join(draw.choice(words) for _ in range(draw.randint(0, 30)))
        messages.append(Message(role, text))
    if messages[-1].role != "user":
        messages.append(Message("user", "go on"))
    return messages


@pytest.mark.parametrize("family", ["qwen3.5", "qwen3"])
@pytest.mark.parametrize("thinking", [None, False, True])
def test_prompt_count_per_message_is_exact(family: str, thinking: bool | None) -> None:
    model = SimModel(SimConfig(tokenizer=family))
    counter = get_counter(family)
    for seed in range(25):
        messages = _conversation(seed)
        assert model.count_prompt(messages, enable_thinking=thinking) == counter.count_prompt(
            messages, enable_thinking=thinking
        )


def test_usage_is_reported_like_a_server() -> None:
    model = SimModel(SimConfig())
    messages = [Message("system", "Be brief."), Message("user", "hello")]
    completion = model.complete(messages)
    counter = get_counter("qwen3.5")
    assert completion.usage_source == "server"
    assert completion.usage.prompt_tokens == counter.count_prompt(messages)
    assert completion.usage.completion_tokens == counter.count_text(completion.text)
    assert completion.local_prompt_tokens == completion.usage.prompt_tokens
    assert completion.local_completion_tokens == completion.usage.completion_tokens
    assert completion.token_counter == "qwen3.5"
    # The HTTP hook honours the request's thinking switch, as a server's template would.
    body = {"chat_template_kwargs": {"enable_thinking": False}}
    served = model.responder(messages, body)
    assert served.usage.prompt_tokens == counter.count_prompt(messages, enable_thinking=False)


def test_skill_and_dice_are_deterministic() -> None:
    assert skill_of(1, "episode") == skill_of(1, "episode")
    skills = {round(skill_of(seed, "episode"), 6) for seed in range(50)}
    assert len(skills) > 40
    rates = PROFILES["default"]
    dice = Dice(rates=rates, seed=0, episode="e", request="r", skill=0.5)
    again = Dice(rates=rates, seed=0, episode="e", request="r", skill=0.5)
    assert [dice.slip("detour", 5, i) for i in range(200)] == [
        again.slip("detour", 5, i) for i in range(200)
    ]
    assert dice.rate("detour", 0) == pytest.approx(rates.detour)
    assert dice.rate("detour", rates.horizon) == pytest.approx(2 * rates.detour)
    perfect = Dice(rates=PROFILES["perfect"], seed=0, episode="e", request="r", skill=0.0)
    assert not any(perfect.slip("json_error", 100, i) for i in range(200))
