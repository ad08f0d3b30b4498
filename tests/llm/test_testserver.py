"""The local OpenAI-compatible test server, its script files and the `harecap serve` command."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from harecap.core import Completion, Message, Usage
from harecap.errors import ConfigError, LLMError
from harecap.llm import ModelConfig, OpenAICompatModel, get_counter
from harecap.llm.testserver import STATS_PATH, OpenAICompatServer, Step, load_script

StartServer = Callable[..., OpenAICompatServer]
MakeClient = Callable[..., OpenAICompatModel]

HI = [Message("user", "hi")]


def _get(url: str) -> Any:
    with urllib.request.urlopen(url, timeout=5) as response:
        return json.load(response)


def test_lists_its_model(serve: StartServer) -> None:
    server = serve([Step()], model="qwen-test")
    models = _get(server.base_url + "/models")
    assert [m["id"] for m in models["data"]] == ["qwen-test"]
    assert server.requests[0].method == "GET"
    assert server.chat_requests == ()


def test_binds_loopback_on_an_ephemeral_port(serve: StartServer) -> None:
    server = serve([Step()])
    assert server.base_url.startswith("http://127.0.0.1:")
    assert not server.base_url.endswith(":0/v1")


def test_stats_report_counts_and_handling_times(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="x")], repeat_last=True)
    model = client(server)
    model.complete(HI)
    model.complete(HI)
    stats = _get(server.base_url.removesuffix("/v1") + STATS_PATH)
    assert (stats["chat_requests"], stats["max_in_flight"]) == (2, 1)
    assert len(stats["handle_times_s"]) == 2
    assert all(t > 0 for t in stats["handle_times_s"])
    assert len(server.requests) == 2  # reading the stats is not recorded


def test_unknown_route_is_404(serve: StartServer) -> None:
    server = serve([Step()])
    with pytest.raises(urllib.error.HTTPError) as raised:
        _get(server.base_url + "/nothing")
    assert raised.value.code == 404
    raised.value.close()


def test_script_is_played_in_order_and_then_exhausted(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="one"), Step(content="two")])
    model = client(server)
    assert [model.complete(HI).text for _ in range(2)] == ["one", "two"]
    with pytest.raises(LLMError, match="script exhausted after 2 replies"):
        model.complete(HI)
    assert [r.index for r in server.chat_requests] == [0, 1, 2]


def test_repeat_last_keeps_answering(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="one"), Step(content="again")], repeat_last=True)
    model = client(server)
    assert [model.complete(HI).text for _ in range(4)] == ["one", "again", "again", "again"]


def test_retry_after_header_is_sent(serve: StartServer) -> None:
    server = serve([Step(status=429, retry_after_s=1.5, headers={"x-extra": "1"})])
    request = urllib.request.Request(
        server.base_url + "/chat/completions",
        json.dumps({"model": "m", "messages": [{"role": "user", "content": "hi"}]}).encode(),
        {"Content-Type": "application/json"},
    )
    with pytest.raises(urllib.error.HTTPError) as raised:
        urllib.request.urlopen(request, timeout=5)
    error = raised.value
    assert (error.code, error.headers["Retry-After"], error.headers["x-extra"]) == (429, "1.5", "1")
    assert json.load(error)["error"]["code"] == 429
    error.close()


def test_counts_usage_with_a_tokenizer_on_the_received_messages(
    serve: StartServer, client: MakeClient
) -> None:
    server = serve([Step(content="plan", count_with="qwen3", cached_tokens=3)])
    completion = client(server).complete(HI)
    counter = get_counter("qwen3")
    assert completion.usage == Usage(
        prompt_tokens=counter.count_prompt(HI), completion_tokens=1, cached_tokens=3
    )


def test_fixed_usage_numbers_win_over_counting(serve: StartServer, client: MakeClient) -> None:
    server = serve([Step(content="plan", count_with="qwen3", prompt_tokens=999)])
    usage = client(server).complete(HI).usage
    assert (usage.prompt_tokens, usage.completion_tokens) == (999, 1)


def test_rejects_bad_requests(serve: StartServer) -> None:
    server = serve([Step()])
    for body in (b"not json", json.dumps({"messages": [{"role": "tool"}]}).encode()):
        request = urllib.request.Request(server.base_url + "/chat/completions", body)
        with pytest.raises(urllib.error.HTTPError) as raised:
            urllib.request.urlopen(request, timeout=5)
        assert raised.value.code == 400
        raised.value.close()


def test_responder_answers_every_request(serve: StartServer, client: MakeClient) -> None:
    def responder(messages: list[Message], body: dict[str, Any]) -> Completion:
        return Completion(
            text=f"{body['model']}:{messages[-1].content}",
            usage=Usage(prompt_tokens=len(messages), completion_tokens=1, reasoning_tokens=0),
            model="sim",
            reasoning="simulated",
        )

    server = serve(responder=responder)
    completion = client(server, model="m1").complete(
        [Message("system", "s"), Message("user", "go")]
    )
    assert (completion.text, completion.model, completion.reasoning) == (
        "m1:go",
        "sim",
        "simulated",
    )
    assert completion.usage == Usage(prompt_tokens=2, completion_tokens=1, reasoning_tokens=0)


def test_responder_without_usage_sends_none(serve: StartServer, client: MakeClient) -> None:
    server = serve(
        responder=lambda messages, body: Completion(
            text="x", usage=Usage(), model="sim", usage_source="none"
        )
    )
    assert client(server).complete(HI).usage_source == "none"


def test_failing_responder_answers_500_with_its_reason_and_logs(
    serve: StartServer, client: MakeClient, caplog: pytest.LogCaptureFixture
) -> None:
    def responder(messages: list[Message], body: dict[str, Any]) -> Completion:
        raise ValueError("simulator broke")

    server = serve(responder=responder)
    with pytest.raises(LLMError, match=r"HTTP 500 .*the reply could not be made: ValueError: "
                       "simulator broke"):  # fmt: skip
        client(server, max_retries=0).complete(HI)
    assert "simulator broke" in caplog.text


def test_streaming_requests_are_refused(serve: StartServer) -> None:
    server = serve([Step()])
    body = {"model": "m", "stream": True, "messages": [{"role": "user", "content": "hi"}]}
    request = urllib.request.Request(
        server.base_url + "/chat/completions", json.dumps(body).encode()
    )
    with pytest.raises(urllib.error.HTTPError) as raised:
        urllib.request.urlopen(request, timeout=5)
    assert raised.value.code == 400
    assert "does not stream" in json.load(raised.value)["error"]["message"]
    raised.value.close()


def test_needs_exactly_one_source_of_replies() -> None:
    with pytest.raises(ConfigError, match="exactly one of script= or responder="):
        OpenAICompatServer()


# -- script files -----------------------------------------------------------------------------


def test_loads_a_yaml_list_of_steps(tmp_path: Path) -> None:
    path = tmp_path / "script.yaml"
    path.write_text("- content: hello\n  prompt_tokens: 5\n- status: 500\n", encoding="utf-8")
    script = load_script(path)
    assert script.steps == (Step(content="hello", prompt_tokens=5), Step(status=500))
    assert not script.repeat_last


def test_loads_a_json_mapping(tmp_path: Path) -> None:
    path = tmp_path / "script.json"
    data = {"model": "demo", "repeat_last": True, "steps": [{"content": "x", "fault": "drop"}]}
    path.write_text(json.dumps(data), encoding="utf-8")
    script = load_script(path)
    assert (script.model, script.repeat_last, script.steps[0].fault) == ("demo", True, "drop")


def test_invalid_script_names_the_file_and_key(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("- content: x\n  colour: red\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad.yaml: invalid server script.*colour"):
        load_script(path)
    with pytest.raises(ConfigError, match="cannot read"):
        load_script(tmp_path / "missing.yaml")
    path.write_text("[]\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="steps: Tuple should have at least 1 item"):
        load_script(path)


# -- the CLI ---------------------------------------------------------------------------------------


def test_cli_prints_the_base_url_first_and_serves_until_interrupted(tmp_path: Path) -> None:
    script = tmp_path / "replies.yaml"
    script.write_text(
        "model: demo\nsteps:\n  - content: served\n    prompt_tokens: 4\n", encoding="utf-8"
    )
    command = [
        sys.executable,
        "-c",
        "from harecap.cli import main; main()",
        "serve",
        "--script",
        str(script),
    ]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as p:
        assert p.stdout is not None
        base_url = p.stdout.readline().strip()
        try:
            assert base_url.startswith("http://127.0.0.1:")
            assert base_url.endswith("/v1")
            config = ModelConfig(base_url=base_url, model="demo", max_retries=0, timeout_s=10)
            with OpenAICompatModel(config) as model:
                completion = model.complete(HI)
            assert (completion.text, completion.usage.prompt_tokens) == ("served", 4)
        finally:
            p.send_signal(signal.SIGINT)
            _, stderr = p.communicate(timeout=20)
    assert p.returncode == 0
    assert "stopped after 1 chat request(s)" in stderr


@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGINT])
def test_cli_stops_cleanly_on_kill_also_started_with_ctrl_c_ignored(
    tmp_path: Path, stop: signal.Signals
) -> None:
    """A server started in the background by a shell without job control inherits SIGINT
    ignored; ``kill`` (SIGTERM) and ``kill -INT`` both still stop it with its last line."""
    script = tmp_path / "replies.yaml"
    script.write_text("model: demo\nsteps:\n  - content: served\n", encoding="utf-8")
    command = [sys.executable, "-c", "from harecap.cli import main; main()", "serve", "--script",
               str(script), "--port", "0"]  # fmt: skip

    def background() -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    with subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=background
    ) as p:
        assert p.stdout is not None
        assert p.stdout.readline().startswith("http://127.0.0.1:")
        p.send_signal(stop)
        try:
            _, stderr = p.communicate(timeout=30)
        finally:
            p.kill()
    assert p.returncode == 0
    assert "stopped after 0 chat request(s)" in stderr


def test_cli_reports_a_bad_script_in_one_line(tmp_path: Path) -> None:
    command = [
        sys.executable,
        "-c",
        "from harecap.cli import main; main()",
        "serve",
        "--script",
        str(tmp_path / "missing.yaml"),
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "cannot read the server script" in result.stderr
