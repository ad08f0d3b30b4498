"""RunConfig: YAML loading, --set overrides, errors naming the key, the config hash."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.agents.config import RecapConfig
from harecap.config import (
    ModelConfig,
    RunConfig,
    SimConfig,
    config_hash,
    identity,
    load_config,
)
from harecap.errors import ConfigError
from harecap.sim import config as sim_config

YAML = """\
method: recap
env: {kind: robotouille}
suite: {name: robotouille/synchronous}
model: {kind: openai, base_url: "http://127.0.0.1:8000/v1", model: Qwen/Qwen3.5-27B}
agent: {kind: recap, prompt_pack: robotouille_sync}
grounder: {kind: exact}
"""


def write(tmp_path: Path, text: str = YAML) -> Path:
    path = tmp_path / "run.yaml"
    path.write_text(text)
    return path


def test_load_config_reads_yaml_into_frozen_config(tmp_path: Path) -> None:
    cfg = load_config(write(tmp_path))
    assert isinstance(cfg, RunConfig)
    assert (cfg.method, cfg.env.kind, cfg.agent.kind, cfg.grounder.kind) == (
        "recap", "robotouille", "recap", "exact"
    )  # fmt: skip
    assert isinstance(cfg.model, ModelConfig)
    assert cfg.model.base_url == "http://127.0.0.1:8000/v1"
    assert cfg.display_label == "recap"
    with pytest.raises(ValueError, match="frozen"):
        cfg.workers = 3  # type: ignore[misc]


def test_overrides_parse_json_and_fall_back_to_text(tmp_path: Path) -> None:
    cfg = load_config(
        write(tmp_path),
        [
            "agent.ctx_len=16",
            "model.model=Qwen/Qwen3.5-9B",
            'suite.tasks=["synchronous/0_*"]',
            "model.extra_body.chat_template_kwargs.enable_thinking=false",
            "workers=4",
        ],
    )
    assert isinstance(cfg.agent, RecapConfig)
    assert cfg.agent.ctx_len == 16
    assert isinstance(cfg.model, ModelConfig)
    assert cfg.model.model == "Qwen/Qwen3.5-9B"
    assert cfg.suite.tasks == ("synchronous/0_*",)
    assert cfg.model.extra_body == {"chat_template_kwargs": {"enable_thinking": False}}
    assert cfg.workers == 4


def test_typo_in_yaml_names_the_path_to_the_key(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        YAML.replace("prompt_pack: robotouille_sync", "prompt_pack: robotouille_sync, ctx_lenn: 3"),
    )
    with pytest.raises(ConfigError, match=r"run\.yaml: invalid config:\n  agent\.ctx_lenn: Extra"):
        load_config(path)


def test_bad_value_from_override_names_the_key(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"workers: Input should be greater than or equal to 1"):
        load_config(write(tmp_path), ["workers=0"])


def test_malformed_override_says_how_to_write_it(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"key\.path=value"):
        load_config(write(tmp_path), ["workers"])


def test_missing_file_and_non_mapping_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="mapping"):
        load_config(write(tmp_path, "- a\n- b\n"))
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(write(tmp_path, "a: [\n"))


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["method=harecap"], "needs a rule library"),
        (["grounder.kind=exact+rules", "grounder.library=lib.json"], "set method: harecap"),
        (["method=react"], "needs agent.kind 'react'"),
        (["agent.prompt_pack=alfworld"], "does not fit env.kind"),
        (["suite.name=alfworld/eval_out_of_distribution"], "is not a suite of env.kind"),
        (["suite.shard=0/4"], "i/n with 1 <= i <= n"),
        (["method=harecap", "grounder.kind=rules"], "needs a library file"),
        (
            [
                "suite.budget=robotouille",
                "env.kind=alfworld",
                "agent.prompt_pack=alfworld",
                "suite.name=alfworld/tiny",
            ],
            "suite.budget is a Robotouille setting",
        ),
    ],
)
def test_inconsistent_configs_are_rejected(
    tmp_path: Path, overrides: list[str], message: str
) -> None:
    with pytest.raises(ConfigError, match=message):
        load_config(write(tmp_path), overrides)


def test_harecap_label_names_the_support_threshold(tmp_path: Path) -> None:
    cfg = load_config(
        write(tmp_path),
        ["method=harecap", "grounder.kind=exact+rules", "grounder.library=l.json",
         "grounder.min_support=2"],
    )  # fmt: skip
    assert cfg.display_label == "harecap s=2"
    assert load_config(write(tmp_path), ["label=mine"]).display_label == "mine"


def test_config_hash_ignores_selection_workers_caps_and_transport(tmp_path: Path) -> None:
    base = config_hash(load_config(write(tmp_path)))
    same = load_config(
        write(tmp_path),
        ["workers=8", "suite.limit=3", "suite.shard=2/4", 'suite.tasks=["x*"]',
         "limits.run_max_tokens=1000", "model.cache=true", "model.base_url=http://127.0.0.1:9/v1",
         "model.max_concurrency=64"],
    )  # fmt: skip
    assert config_hash(same) == base
    for change in ["agent.ctx_len=16", "model.model=other", "suite.max_steps=5",
                   "agent.max_calls=9", "model.temperature=0.5", "repeats=2"]:  # fmt: skip
        assert config_hash(load_config(write(tmp_path), [change])) != base, change
    assert "workers" not in identity(same)
    assert len(base) == 16


def test_model_kind_sim_is_the_simulated_llm(tmp_path: Path) -> None:
    text = YAML.replace(
        'model: {kind: openai, base_url: "http://127.0.0.1:8000/v1", model: Qwen/Qwen3.5-27B}',
        "model: {kind: sim, profile: careful, seed: 3}",
    )
    sim = load_config(write(tmp_path, text))
    assert isinstance(sim.model, SimConfig)
    assert (sim.model.profile, sim.model.seed) == ("careful", 3)
    assert sim.model.model_name == "sim:careful"
    assert isinstance(load_config(write(tmp_path), ["model.kind=scripted"]).model, ModelConfig)
    with pytest.raises(ConfigError, match=r"model\.base_url: Extra inputs"):
        load_config(write(tmp_path), ["model.kind=sim"])  # base_url is not a sim setting


def test_config_hash_of_a_fitted_profile_follows_its_fitted_rates(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    text = YAML.replace(
        'model: {kind: openai, base_url: "http://127.0.0.1:8000/v1", model: Qwen/Qwen3.5-27B}',
        "model: {kind: sim, profile: PROFILE}",
    )
    fitted = load_config(write(tmp_path, text.replace("PROFILE", "qwen3.5-27b")))
    default = load_config(write(tmp_path, text.replace("PROFILE", "default")))
    before = (config_hash(fitted), config_hash(default))
    assert identity(fitted)["model"]["fitted_rates"]["alfworld"]["false_finish"] == 0.014142
    assert "fitted_rates" not in identity(default)["model"]
    refit = dict(sim_config.FITTED["qwen3.5-27b"])
    refit["robotouille/asynchronous"] = sim_config.scaled_rates(99.0)
    monkeypatch.setitem(sim_config.FITTED, "qwen3.5-27b", refit)
    # A refit of one benchmark makes every run of the profile another config; other profiles
    # keep their hash.
    assert config_hash(fitted) != before[0]
    assert config_hash(default) == before[1]


def test_a_bad_reply_length_is_named_once_where_it_was_given(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as bad:
        load_config(write(tmp_path), ["model.max_tokens=many"])
    lines = str(bad.value).splitlines()[1:]
    assert [line.split(":")[0].strip() for line in lines] == ["model.max_tokens"], lines
    assert "(from --set 'model.max_tokens=many')" in lines[0]
    # Both given and both bad: each is named.
    with pytest.raises(ConfigError) as both:
        load_config(write(tmp_path), ["model.max_tokens=x", "agent.max_generation_tokens=x"])
    named = [line.split(":")[0].strip() for line in str(both.value).splitlines()[1:]]
    assert named == ["model.max_tokens", "agent.max_generation_tokens"]


@pytest.mark.parametrize("value", ["-5", "0"])
def test_a_bad_reserved_length_is_named_at_the_key_given_not_at_its_copy(
    tmp_path: Path, value: str
) -> None:
    # agent.max_generation_tokens alone is copied into model.max_tokens; the error names the
    # key the user wrote, once, even where only the copy's own bound (> 0) refuses the value.
    with pytest.raises(ConfigError) as bad:
        load_config(write(tmp_path), [f"agent.max_generation_tokens={value}"])
    lines = str(bad.value).splitlines()[1:]
    assert [line.split(":")[0].strip() for line in lines] == ["agent.max_generation_tokens"]
    assert f"(from --set 'agent.max_generation_tokens={value}')" in lines[0]
    assert ("model.max_tokens, which follows it" in lines[0]) == (value == "0")


def test_a_sim_config_without_inline_steps_keeps_its_hash(tmp_path: Path) -> None:
    # Computed before the setting existed: sim run directories made then still resume.
    text = YAML.replace(
        'model: {kind: openai, base_url: "http://127.0.0.1:8000/v1", model: Qwen/Qwen3.5-27B}',
        "model: {kind: sim, profile: default, rates: {detour: 0.1}}",
    )
    cfg = load_config(write(tmp_path, text))
    assert config_hash(cfg) == "625054fe94e3b161"
    assert not {"inline_steps", "finish_left"} & set(identity(cfg)["model"]["rates"])
    inlined = load_config(write(tmp_path, text), ["model.rates.inline_steps=99"])
    assert identity(inlined)["model"]["rates"]["inline_steps"] == 99
    assert config_hash(inlined) != config_hash(cfg)
