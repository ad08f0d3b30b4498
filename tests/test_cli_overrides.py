"""`--set` mistakes are named as the user wrote them, and never dropped."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import HarecapCommand

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "recap-robotouille-sync.yaml"
PLAN = CONFIG.parent / "experiments" / "default.yaml"


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--set", "agent.max_callz=3"], "--set 'agent.max_callz=3': agent has no key "
         "'max_callz'; did you mean agent.max_calls?"),
        (["--set", "limits.max_calls=2"], "limits.max_calls: Value error, not a setting: the "
         "per-episode call cap is agent.max_calls; set that instead (from --set "
         "'limits.max_calls=2')"),
        (["--set", "modl.model=x"], "--set 'modl.model=x': the config has no key 'modl'; did "
         "you mean model?"),
        (["--set", "model.max_tokens=abc", "--model", "sim"], "--set 'model.max_tokens=abc': "
         "--model sim plays harecap's simulated LLM, which has no setting 'max_tokens'"),
        (["--set", "model.latency_z=1", "--model", "sim"], "which has no setting 'latency_z'; "
         "did you mean model.latency_s?"),
        (["--set", "model.latency_s=-1", "--model", "sim"], "--set 'model.latency_s=-1': "
         "latency_s: Input should be greater than or equal to 0"),
        (["--set", "suite.limit=2", "--limit", "3"], "--set 'suite.limit=2': --limit also sets "
         "suite.limit, so this --set would be lost"),
        (["--set", "model.base_url=http://a/v1", "--base-url", "http://b/v1"], "--base-url also "
         "sets model.base_url"),
    ],
)  # fmt: skip
def test_a_bad_set_is_one_line_naming_it(
    harecap: HarecapCommand, tmp_path: Path, args: list[str], expected: str
) -> None:
    done = harecap("run", CONFIG, *args, "-o", tmp_path / "run")
    assert done.code == 2
    assert expected in done.err_line
    assert not (tmp_path / "run").exists()


def test_a_bad_value_names_the_set_and_the_key_as_written(
    harecap: HarecapCommand, tmp_path: Path
) -> None:
    done = harecap("run", CONFIG, "--base-url", "http://127.0.0.1:9/v1", "--model", "m",
                   "--set", "model.max_tokens=abc", "-o", tmp_path / "run")  # fmt: skip
    assert done.code == 2
    assert "model.max_tokens: Input should be a valid integer" in done.err
    assert "(from --set 'model.max_tokens=abc')" in done.err
    assert "model.server" not in done.err  # no union tag the user never wrote


def test_keys_under_free_mappings_and_experiment_are_checked_the_same_way(
    harecap: HarecapCommand, tmp_path: Path
) -> None:
    done = harecap("experiment", PLAN, "--model", "sim", "--set", "baseline.agent.max_callz=3",
                   "-o", tmp_path / "exp")  # fmt: skip
    assert done.code == 2
    assert "--set 'baseline.agent.max_callz=3': agent has no key" in done.err_line
    assert "did you mean agent.max_calls?" in done.err_line
    done = harecap("experiment", PLAN, "--set", "grounder.suports=[2]", "-o", tmp_path / "exp")
    assert done.code == 2
    assert "invalid experiment plan: grounder.suports: Extra inputs" in done.err_line
    assert "did you mean grounder.supports? (from --set 'grounder.suports=[2]')" in done.err_line
    done = harecap("experiment", PLAN, "--set", "grounders.supports=[2]", "-o", tmp_path / "exp")
    assert "grounders: Extra inputs are not permitted; did you mean grounder? (from" in done.err
    assert not (tmp_path / "exp").exists()


def test_a_set_of_the_sim_models_own_setting_is_applied_not_dropped(
    harecap: HarecapCommand, tmp_path: Path, robotouille_data: Path
) -> None:
    done = harecap("run", CONFIG, "--model", "sim", "--set", "model.tokenizer=none",
                   "--set", "model.rates.json_error=1.0", "--data-dir", robotouille_data,
                   "--limit", "1", "-o", tmp_path / "run", "-q")  # fmt: skip
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    model = manifest["config"]["model"]
    assert (model["kind"], model["tokenizer"], model["rates"]["json_error"]) == ("sim", "none", 1.0)
    assert done.code in (0, 1), done.err
