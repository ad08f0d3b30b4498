"""`harecap run` against a broken server: a check before the first episode, a stop when the
server goes away mid-run, exit codes that say whether the job was done."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest

from harecap.llm.testserver import OpenAICompatServer, Step
from tests.conftest import HarecapCommand

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "recap-robotouille-sync.yaml"
WAIT = Step(content=json.dumps({"think": "wait", "subtasks": ["Do nothing", "Do nothing"]}),
            prompt_tokens=50, completion_tokens=5)  # fmt: skip


def args(base_url: str, data: Path, out: Path, *extra: str, model: str = "test-model") -> list[str]:
    return [
        "run", str(CONFIG),
        "--base-url", base_url,
        "--model", model,
        "--set", f"env.data_dir={data}",
        "--set", "model.tokenizer=none",
        "--set", "model.max_retries=0",
        "--set", "agent.max_calls=2",
        "--tasks", "synchronous/0_*",
        "--workers", "1",
        "-q", "-o", str(out),
        *extra,
    ]  # fmt: skip


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_nothing_listening_stops_before_the_first_episode(
    harecap: HarecapCommand, robotouille_data: Path, tmp_path: Path
) -> None:
    url = f"http://127.0.0.1:{free_port()}/v1"
    done = harecap(*args(url, robotouille_data, tmp_path / "run", "--limit", "3"))
    assert done.code == 2
    assert f"error: cannot reach the model server at {url}" in done.err_line
    assert "start the server, or fix --base-url" in done.err_line
    assert not (tmp_path / "run").exists()  # nothing written


def test_a_refused_key_stops_with_one_line(
    harecap: HarecapCommand, robotouille_data: Path, tmp_path: Path
) -> None:
    with OpenAICompatServer([Step(status=401)], repeat_last=True, model="test-model") as server:
        done = harecap(*args(server.base_url, robotouille_data, tmp_path / "run", "--limit", "3"))
        assert len(server.chat_requests) == 1  # the one test request, no episode
    assert done.code == 2
    assert "refused the API key (HTTP 401)" in done.err_line
    assert "OPENAI_API_KEY" in done.err_line
    assert [line for line in done.err.splitlines() if not line.startswith("run directory")] == [
        done.err.splitlines()[-1]
    ]  # one line
    assert not (tmp_path / "run").exists()


def test_an_unknown_model_names_the_served_ones(
    harecap: HarecapCommand, robotouille_data: Path, tmp_path: Path
) -> None:
    with OpenAICompatServer([WAIT], repeat_last=True, known_models=["test-model"]) as server:
        out = tmp_path / "run"
        done = harecap(*args(server.base_url, robotouille_data, out, "--limit", "3", model="nosu"))
    assert done.code == 2
    assert f"{server.base_url} does not serve the model 'nosu'" in done.err_line
    assert "it serves 'test-model': fix --model" in done.err_line
    assert not out.exists()


def test_one_errored_episode_makes_the_exit_code_1(
    harecap: HarecapCommand, robotouille_data: Path, tmp_path: Path
) -> None:
    # The server check, then a failure on the first episode's first call, then good replies.
    with OpenAICompatServer([WAIT, Step(status=403), WAIT], repeat_last=True) as server:
        out = tmp_path / "run"
        done = harecap(*args(server.base_url, robotouille_data, out, "--limit", "3",
                             model="scripted-model"))  # fmt: skip
    assert done.code == 1, done.err
    assert "done 3/3 · solved 0 (0.0%) · errors 1 · left 0" in done.out
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert [r["status"] for r in rows] == ["error", "done", "done"]


@pytest.mark.slow
def test_a_server_that_goes_away_stops_the_run_and_retry_errors_finishes_it(
    harecap: HarecapCommand, robotouille_data: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    with OpenAICompatServer([WAIT, Step(status=503)], repeat_last=True) as server:
        done = harecap(*args(server.base_url, robotouille_data, out, "--limit", "8",
                             model="scripted-model"))  # fmt: skip
    assert done.code == 3
    assert "stopped: 5 episodes in a row failed with the same server error" in done.err_line
    assert "HTTP 503" in done.err_line
    assert "3 episodes not started" in done.err_line
    assert "--retry-errors" in done.err_line
    rows = (out / "results.jsonl").read_text().splitlines()
    assert len(rows) == 5  # the failed ones are kept; the rest were never scheduled
    assert not (out / "run.lock").exists()

    with OpenAICompatServer([WAIT], repeat_last=True) as server:
        again = harecap(*args(server.base_url, robotouille_data, out, "--limit", "8",
                              "--retry-errors", model="scripted-model"))  # fmt: skip
    assert again.code == 0, again.err
    assert "done 8/8 · solved 0 (0.0%) · errors 0 · left 0" in again.out


def test_run_help_documents_the_exit_codes(harecap: HarecapCommand) -> None:
    done = harecap("run", "--help")
    assert done.code == 0
    text = " ".join(done.out.split())
    assert "Exit codes: 0 every selected episode finished without error; 1 some" in text
    assert "3 stopped because episodes kept failing" in text


@pytest.mark.parametrize("glob", ["nosuch/*", "0_cheese*"])
def test_a_task_glob_matching_nothing_is_an_error_showing_the_ids(
    harecap: HarecapCommand, robotouille_data: Path, tmp_path: Path, glob: str
) -> None:
    done = harecap("run", CONFIG, "--model", "sim", "--tasks", glob, "-o", tmp_path / "run",
                   "--set", f"env.data_dir={robotouille_data}")  # fmt: skip
    assert done.code == 2
    assert f"--tasks {glob!r} matches no task of the suite" in done.err_line
    assert "ids look like 'synchronous/0_cheese_sandwich/" in done.err_line
    assert not (tmp_path / "run").exists()
