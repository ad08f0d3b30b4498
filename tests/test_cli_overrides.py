"""`--set` mistakes are named as the user wrote them, and never dropped."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import HarecapCommand

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "recap-robotouille-sync.yaml"


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--set", "agent.max_callz=3"], "--set 'agent.max_callz=3': agent has no key "
         "'max_callz'; did you mean agent.max_calls?"),
        (["--set", "modl.model=x"], "--set 'modl.model=x': the config has no key 'modl'; did "
         "you mean model?"),
        (["--set", "model.max_tokens=abc", "--model", "sim"], "--set 'model.max_tokens=abc': "
         "--model sim replaces the whole model section, so this --set would be lost"),
        (["--set", "model.latency_s=1", "--model", "sim"], "--set 'model.latency_s=1': --model "
         "sim replaces the whole model section"),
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
    done = harecap("experiment", CONFIG, "--model", "sim", "--set", "agent.max_callz=3",
                   "-o", tmp_path / "exp")  # fmt: skip
    assert done.code == 2
    assert "did you mean agent.max_calls?" in done.err_line
