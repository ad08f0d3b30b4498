"""The simulated LLM served over HTTP is recorded and reported as simulated."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harecap.cli import app
from harecap.core import Message
from harecap.errors import LLMError
from harecap.llm.config import ModelConfig
from harecap.llm.openai_compat import OpenAICompatModel
from harecap.llm.testserver import MAX_BODY_BYTES, OpenAICompatServer, Step
from harecap.sim import SimConfig, make_sim
from harecap.trajectory import read_episodes
from tests.conftest import HarecapCommand

REPO = Path(__file__).resolve().parents[1]


def client(server: OpenAICompatServer) -> OpenAICompatModel:
    config = ModelConfig(kind="openai", base_url=server.base_url, model=server.model,
                         api_key_env="HARECAP_NO_KEY", tokenizer="none", max_retries=0)  # fmt: skip
    return OpenAICompatModel(config)


def test_the_served_sim_says_what_it_is_and_a_real_server_does_not() -> None:
    sim = make_sim(SimConfig(tokenizer="none"))
    with OpenAICompatServer(responder=sim.responder, model=sim.name, simulated=True) as server:
        assert client(server).is_simulated
    with OpenAICompatServer([Step(content="ok")], model="qwen") as server:
        assert not client(server).is_simulated


@pytest.mark.slow
def test_a_run_against_the_served_sim_is_labelled_simulated(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("HARECAP_DATA_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    sim = make_sim(SimConfig(tokenizer="none"))
    out = tmp_path / "run"
    with OpenAICompatServer(responder=sim.responder, model=sim.name, simulated=True) as server:
        result = CliRunner().invoke(app, [
            "run", str(REPO / "configs" / "recap-robotouille-sync.yaml"),
            "--base-url", server.base_url, "--model", sim.name,
            "--set", "suite.name=robotouille/tiny", "--set", "model.tokenizer=none",
            "--set", "model.api_key_env=HARECAP_NO_KEY", "--limit", "1", "-o", str(out), "-q",
        ])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "SIMULATED MODEL" in result.output
    (episode,) = read_episodes([out])
    assert episode.start.simulated_model
    report = CliRunner().invoke(
        app, ["report", str(out), "-o", str(tmp_path / "report"), "--markdown"]
    )
    assert report.exit_code == 0, report.output
    assert f"{sim.name} [SIMULATED]" in report.stdout
    rows = (out / "results.jsonl").read_text().splitlines()
    assert json.loads(rows[0])["status"] == "done"


def test_serve_sim_without_robotouille_data_is_one_line_before_serving(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, harecap: HarecapCommand
) -> None:
    monkeypatch.delenv("HARECAP_DATA_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    done = harecap("serve", "--sim", "--port", "0")
    assert done.code == 2
    assert done.out == ""  # no base URL: it never started serving
    assert "harecap serve --sim: no Robotouille data found" in done.err_line
    assert "harecap data fetch robotouille" in done.err_line
    assert "--data-dir DIR" in done.err_line
    given = harecap("serve", "--sim", "--robotouille-dir", tmp_path)
    assert given.code == 2
    assert f"--data-dir {tmp_path} holds no domain/robotouille.json" in given.err_line


def test_a_failing_responder_reaches_the_client_as_an_http_error_with_its_reason() -> None:
    def broken(messages: object, body: object) -> None:
        raise FileNotFoundError("domain/robotouille.json is missing")

    with OpenAICompatServer(responder=broken, model="m") as server:  # type: ignore[arg-type]
        model = client(server)
        with pytest.raises(LLMError) as raised:
            model.complete([Message("user", "hi")])
    message = str(raised.value)
    assert "HTTP 500" in message
    assert "the reply could not be made: FileNotFoundError: domain/robotouille.json" in message
    assert raised.value.status == 500


def test_a_served_model_keeps_a_bounded_request_log() -> None:
    with OpenAICompatServer([Step(content="ok")], repeat_last=True, keep_requests=5) as server:
        model = client(server)
        for _ in range(20):
            model.complete([Message("user", "x" * 1000)])
        assert server.chat_count == 20
        assert len(server.requests) == 5
        assert [r.index for r in server.chat_requests] == [15, 16, 17, 18, 19]
        assert len(server.handle_times_s) == 5


def test_an_oversized_request_body_is_refused_without_reading_it() -> None:
    with OpenAICompatServer([Step(content="ok")], repeat_last=True) as server:
        host, port = server.base_url.split("//")[1].split("/")[0].split(":")
        with socket.create_connection((host, int(port))) as conn:
            conn.sendall(
                b"POST /v1/chat/completions HTTP/1.1\r\nHost: x\r\n"
                + f"Content-Length: {MAX_BODY_BYTES + 1}\r\n\r\n".encode()
            )
            status = conn.recv(200).split(b"\r\n")[0]
        assert status.startswith(b"HTTP/1.1 413")
        assert server.chat_count == 0


@pytest.mark.slow
@pytest.mark.shared_data
def test_a_reproduction_on_a_server_named_like_the_papers_model_gets_its_scoreboard(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, robotouille_data: Path
) -> None:
    """A server that says nothing of simulation and serves ``Qwen/Qwen3.5-27B`` (as vLLM
    would): the run and the report, with no flag about the paper, hold the run against the
    paper's Qwen3.5-27B rows, unlabelled."""
    monkeypatch.setenv("HARECAP_DATA_DIR", str(robotouille_data))
    sim = make_sim(SimConfig(tokenizer="none"))
    out = tmp_path / "run"
    with OpenAICompatServer(responder=sim.responder, model="Qwen/Qwen3.5-27B") as server:
        result = CliRunner().invoke(app, [
            "run", str(REPO / "configs" / "recap-robotouille-sync.yaml"),
            "--base-url", server.base_url, "--model", "Qwen/Qwen3.5-27B", "--limit", "1",
            "-o", str(out), "-q",
        ])  # fmt: skip
    assert result.exit_code == 0, result.output
    (episode,) = read_episodes([out])
    assert not episode.start.simulated_model
    assert episode.end is not None
    assert episode.end.success
    report = CliRunner().invoke(app, ["report", str(out), "-o", str(tmp_path / "report")])
    assert report.exit_code == 0, report.output
    text = (tmp_path / "report" / "report.md").read_text(encoding="utf-8")
    assert "### The paper's figures beside ours" in text
    row = (
        "| robo-success | qwen3.5-27b | Qwen/Qwen3.5-27B | robotouille/synchronous | recap "
        "| n/a | success_rate | 75.00% | 100.00% | [20.65%, 100.00%] | 25.00% | yes |"
    )
    assert row in text
    assert "SIMULATED" not in text
