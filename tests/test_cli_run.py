"""`harecap run` end to end: presets, flags, the run directory, resume, errors."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harecap.cli import app, main
from harecap.cli.run import Shorthands
from harecap.config import config_from_data, load_config
from harecap.errors import ConfigError
from harecap.experiments.demo import DEMO_CONFIGS
from harecap.llm.testserver import OpenAICompatServer, Step
from harecap.report.build import build_report
from harecap.report.document import Report
from harecap.report.tables import Cell
from harecap.sim import SimConfig
from tests.conftest import HarecapCommand

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
runner = CliRunner()

WAIT = Step(content=json.dumps({"think": "wait", "subtasks": ["Do nothing", "Do nothing"]}),
            prompt_tokens=50, completion_tokens=5)  # fmt: skip


@pytest.fixture
def server() -> Iterator[OpenAICompatServer]:
    with OpenAICompatServer([WAIT], repeat_last=True, model="test-model") as s:
        yield s


def content_lines(path: Path) -> list[str]:
    lines = path.read_text().splitlines()
    return [line for line in lines if line.strip() and not line.lstrip().startswith("#")]


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_preset_loads(path: Path) -> None:
    cfg = load_config(path)
    method = path.name.split("-")[0]
    assert cfg.method == ("recap" if method == "demo" else method)
    assert cfg.suite.name.startswith(cfg.env.kind + "/")


@pytest.mark.parametrize("name", sorted(DEMO_CONFIGS))
def test_demo_presets_are_the_demo_baselines(name: str) -> None:
    assert load_config(CONFIGS / f"demo-{name}.yaml") == config_from_data(DEMO_CONFIGS[name])
    assert load_config(CONFIGS / f"demo-{name}.yaml").model.kind == "sim"


@pytest.mark.parametrize(
    "command",
    [["experiment", str(CONFIGS / "experiments" / "default.yaml"), "--model", "sim"], ["demo"]],
)
def test_without_matplotlib_experiment_and_demo_stop_before_any_run(
    tmp_path: Path,
    no_matplotlib: None,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    command: list[str],
) -> None:
    monkeypatch.setattr(sys, "argv", ["harecap", *command, "-o", str(tmp_path / "out")])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    assert "pip install 'harecap[plots]'" in " ".join(capsys.readouterr().err.split())
    assert not (tmp_path / "out").exists()


def both_success(report: Report) -> dict[object, tuple[Cell, ...]]:
    return {row[3]: row for row in report.table("cost_both_success").rows}


@pytest.mark.slow
def test_demo_on_alfworld_shows_rules_firing_and_savings(
    tmp_path: Path, alfworld_engine: None
) -> None:
    result = runner.invoke(app, ["demo", "--only", "alfworld", "-o", str(tmp_path), "-q"])
    assert result.exit_code == 0, result.output
    assert result.stdout.count("[SIMULATED] every number below") == 1
    report = build_report(sorted(p for p in tmp_path.glob("alfworld/*") if p.name != "rules"))
    composition = {row[2]: row for row in report.table("call_composition").rows}
    assert composition["recap"][8] == 0.0
    fires, token_cut, call_cut = (
        composition["harecap s=1"][8],
        *(both_success(report)["harecap s=1"][i] for i in (6, 9)),
    )
    assert isinstance(fires, float)
    assert fires > 0  # rule fires per episode
    assert isinstance(token_cut, float)
    assert token_cut > 0  # fewer tokens on tasks both solve
    assert isinstance(call_cut, float)
    assert call_cut > 0  # fewer calls
    assert (tmp_path / "report" / "report.md").exists()


@pytest.mark.parametrize("twin", ["robotouille-sync", "robotouille-async", "alfworld"])
def test_recap_and_harecap_presets_differ_in_the_grounder_line_only(twin: str) -> None:
    recap = content_lines(CONFIGS / f"recap-{twin}.yaml")
    harecap = content_lines(CONFIGS / f"harecap-{twin}.yaml")
    assert len(recap) == len(harecap)
    differing = [(a, b) for a, b in zip(recap, harecap, strict=True) if a != b]
    assert len(differing) == 1
    assert all(line.startswith("grounder:") for line in differing[0])


def run_args(server: OpenAICompatServer, data: Path, *extra: str) -> list[str]:
    return [
        "run",
        str(CONFIGS / "recap-robotouille-sync.yaml"),
        "--base-url", server.base_url,
        "--model", "test-model",
        "--set", f"env.data_dir={data}",
        "--set", "model.tokenizer=none",
        "--set", "model.api_key_env=HARECAP_NO_KEY",
        "--set", "agent.max_calls=2",
        "--tasks", "synchronous/0_*",
        "--limit", "3",
        "--workers", "2",
        *extra,
    ]  # fmt: skip


@pytest.mark.slow
def test_run_writes_a_run_directory_resumes_and_reports(
    tmp_path: Path, server: OpenAICompatServer, robotouille_data: Path
) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, run_args(server, robotouille_data, "-o", str(out)))
    assert result.exit_code == 0, result.output
    assert "recap on robotouille/synchronous: done 3/3 · solved 0 (0.0%) · errors 0 · left 0" in (
        result.stdout
    )
    assert f"report: harecap report {out}" in result.stdout
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["model"]["base_url"] == server.base_url
    assert manifest["config"]["suite"]["limit"] == 3
    assert manifest["config"]["workers"] == 2
    assert len((out / "results.jsonl").read_text().splitlines()) == 3
    requests = len(server.chat_requests)
    assert requests == 1 + 3 * 2  # the server check, then two calls per episode

    again = runner.invoke(app, run_args(server, robotouille_data, "-o", str(out)))
    assert again.exit_code == 0, again.output
    assert len(server.chat_requests) == requests  # all resumed: no call, no server check
    assert len(json.loads((out / "manifest.json").read_text())["sessions"]) == 2

    report = runner.invoke(
        app, ["report", str(out), "-o", str(tmp_path / "report"), "--no-plots", "--markdown"]
    )
    assert report.exit_code == 0, report.output
    assert "| test-model | recap | 0.0% ± 0.0 (n=3) |" in report.stdout
    assert (tmp_path / "report" / "success.csv").exists()


@pytest.mark.slow
def test_run_default_directory_is_stable_per_config_and_shard(
    tmp_path: Path,
    server: OpenAICompatServer,
    robotouille_data: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    for shard in ("1/2", "2/2"):
        result = runner.invoke(app, [*run_args(server, robotouille_data, "--shard", shard), "-q"])
        assert result.exit_code == 0, result.output
    shards = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(shards) == 2
    assert shards[0].startswith("recap-robotouille-sync-")
    assert shards[0].endswith("-shard1of2")
    assert shards[1].endswith("-shard2of2")
    counts = [
        len((tmp_path / "runs" / s / "results.jsonl").read_text().splitlines()) for s in shards
    ]
    assert counts == [2, 1]  # the first 3 tasks, round robin
    report = runner.invoke(
        app, ["report", *(f"runs/{s}" for s in shards), "--no-plots", "--markdown"]
    )
    assert report.exit_code == 0, report.output
    assert "(n=3)" in report.stdout  # the shards merge into one group


def test_bad_config_is_one_line_error_with_exit_code_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "bad.yaml"
    config.write_text((CONFIGS / "recap-robotouille-sync.yaml").read_text() + "wokers: 3\n")
    monkeypatch.setattr(sys, "argv", ["harecap", "run", str(config)])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    err = " ".join(capsys.readouterr().err.split())  # the error line may wrap
    assert "wokers: Extra inputs are not permitted" in err


def test_run_help_has_an_example() -> None:
    result = runner.invoke(app, ["run", "--help"])
    assert result.exit_code == 0
    assert "Example:" in result.stdout
    assert "--shard" in result.stdout


@pytest.mark.slow
def test_experiment_runs_every_stage_and_prints_the_report(
    tmp_path: Path, server: OpenAICompatServer, robotouille_data: Path
) -> None:
    args = [
        "experiment",
        str(CONFIGS / "experiments" / "default.yaml"),
        "--base-url", server.base_url,
        "--model", "test-model",
        "--set", f"baseline.env.data_dir={robotouille_data}",
        "--set", "baseline.model.tokenizer=none",
        "--set", "baseline.agent.max_calls=2",
        "--tasks", "synchronous/0_*",
        "--limit", "2",
        "--set", "grounder.supports=[1, 2]",
        "-o", str(tmp_path / "exp"),
        "-q", "--set", "report.markdown=true",
    ]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    stages = sorted(p.name for p in (tmp_path / "exp").iterdir())
    assert stages == ["harecap-s1", "harecap-s2", "harecap-s2-heldout-1",
                      "harecap-s2-heldout-2", "recap", "report", "rules"]  # fmt: skip
    assert "| test-model | harecap s=2 held-out |" in result.stdout
    assert (tmp_path / "exp" / "report" / "report.md").exists()


def test_model_sim_replaces_the_server_model_of_a_preset(
    tmp_path: Path, alfworld_data: Path
) -> None:
    out = tmp_path / "run"
    args = ["run", str(CONFIGS / "recap-alfworld.yaml"), "--model", "sim", "--sim-seed", "5",
            "--sim-profile", "careful", "--limit", "1", "-o", str(out), "-q",
            "--set", f"env.data_dir={alfworld_data}"]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "SIMULATED MODEL" in result.stdout
    model = json.loads((out / "manifest.json").read_text())["config"]["model"]
    assert (model["kind"], model["seed"], model["profile"]) == ("sim", 5, "careful")
    start = json.loads(next((out / "episodes").glob("*.jsonl")).read_text().splitlines()[0])
    assert start["simulated_model"] is True


def test_sim_flags_on_a_sim_config_and_their_errors(tmp_path: Path) -> None:
    demo = CONFIGS / "demo-alfworld.yaml"
    cfg = load_config(demo, updates=Shorthands(sim_seed=7, sim_profile="sloppy").updates())
    assert isinstance(cfg.model, SimConfig)
    assert (cfg.model.seed, cfg.model.profile) == (7, "sloppy")
    with pytest.raises(ConfigError, match="add --model sim"):
        Shorthands(model="Qwen/Qwen3.5-27B", sim_seed=1).updates()
    with pytest.raises(ConfigError, match="not a profile; choose one of perfect"):
        Shorthands(model="sim", sim_profile="lucky").updates()
    with pytest.raises(ConfigError, match="--base-url and --no-cache are for a model server"):
        Shorthands(model="sim", base_url="http://localhost:8000/v1").updates()


@pytest.mark.slow
def test_experiment_with_model_sim(tmp_path: Path, robotouille_data: Path) -> None:
    args = ["experiment", str(CONFIGS / "experiments" / "default.yaml"), "--model", "sim",
            "--set", "baseline.model.seed=3", "--set", f"baseline.env.data_dir={robotouille_data}",
            "--tasks", "synchronous/0_*", "--limit", "2", "--set", "grounder.supports=[1]",
            "--set", 'libraries=[{"source": "in_sample"}]',
            "-o", str(tmp_path / "exp"), "-q"]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert 5 <= len(lines) <= 30  # a summary, not the whole report
    assert lines[0].startswith("[SIMULATED] every number below")
    assert f"full report: {tmp_path / 'exp' / 'report' / 'report.md'}" in result.stdout
    assert f"also: {tmp_path / 'exp' / 'report' / 'libraries.md'}" in result.stdout
    assert "|" not in result.stdout  # no Markdown table
    stage_lines = [line for line in result.stderr.splitlines() if " -> " in line]
    assert [line.split(" -> ")[1] for line in stage_lines] == [
        str(tmp_path / "exp" / "recap"),
        str(tmp_path / "exp" / "harecap-s1"),
    ]
    for stage in ("recap", "harecap-s1"):
        model = json.loads((tmp_path / "exp" / stage / "manifest.json").read_text())["config"]
        assert (model["model"]["kind"], model["model"]["seed"]) == ("sim", 3)


def test_data_dir_is_one_option_of_run_and_a_wrong_one_says_so(
    harecap: HarecapCommand,
    robotouille_data: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("HARECAP_DATA_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    config = CONFIGS / "recap-robotouille-sync.yaml"
    missing = harecap("run", config, "--model", "sim", "--limit", "1", "-o", tmp_path / "a", "-q")
    assert missing.code == 2
    assert "no robotouille data found" in missing.err_line
    assert "pass --data-dir DIR (or set HARECAP_DATA_DIR)" in missing.err_line
    wrong = harecap("run", config, "--model", "sim", "--limit", "1", "-o", tmp_path / "b", "-q",
                    "--data-dir", tmp_path)  # fmt: skip
    assert wrong.code == 2
    assert f"the data folder {tmp_path} (--data-dir or env.data_dir) holds no" in wrong.err_line
    done = harecap("run", config, "--model", "sim", "--limit", "1", "-o", tmp_path / "c", "-q",
                   "--data-dir", robotouille_data)  # fmt: skip
    assert done.code == 0, done.err
    assert len((tmp_path / "c" / "results.jsonl").read_text().splitlines()) == 1
