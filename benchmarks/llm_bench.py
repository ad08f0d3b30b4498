"""Benchmark of the OpenAI-compatible client against the local test server.

Run: ``.venv/bin/python benchmarks/llm_bench.py [--calls 2000] [--latency 0.1] [--rounds 10]
[--server process|thread]``

The server runs as a separate process (``harecap serve``, like a real backend) by default, or in
a thread of this process (``--server thread``: it then shares the GIL with the client, a
pessimistic setting).

1. **Client overhead per call**: sequential calls against a server that answers at once. The
   overhead is the client's wall time per call minus the server's own time for the request
   (measured inside the server from the request line to the last byte of the reply, read back
   from ``GET /harecap/stats``). For reference it also prints a bare ``http.client`` round trip
   on a kept-alive connection, a 30-message conversation, the cost of the local token count and
   of a cache hit.
2. **Throughput**: N threads share one client (``max_concurrency=N``) and each sends ``rounds``
   requests to a server that answers ``latency`` seconds after each request arrives. The ratio
   compares the measured requests per second with the ideal ``N / latency``: in steady state
   (completions inside a window that skips the first and the last round, i.e. without the
   ramp-up of N threads released at once) and over the whole run.

Goals: overhead < 1 ms per call; throughput >= 0.95 of ideal at N=32.
"""

from __future__ import annotations

import argparse
import contextlib
import http.client
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal
from urllib.parse import urlsplit

from harecap.core import CallContext, Message
from harecap.errors import LLMError
from harecap.llm import CachedModel, ModelConfig, OpenAICompatModel, get_counter
from harecap.llm.testserver import STATS_PATH, OpenAICompatServer, Step

ServerMode = Literal["process", "thread"]

MESSAGES = [
    Message("system", "You are a recursive planner for a kitchen. " * 20),
    Message("user", "Observation: " + "lettuce1 is on table3; bun2 is on board1. " * 30),
]
LONG = [MESSAGES[0]] + [
    Message("user" if i % 2 == 0 else "assistant", f"turn {i}: " + "cut lettuce1 on board1. " * 8)
    for i in range(29)
]
REPLY = Step(
    content='{"think": "cut first", "subtasks": ["cut lettuce1"]}',
    prompt_tokens=600,
    completion_tokens=20,
)


@dataclass(frozen=True, slots=True)
class Timing:
    """Per-call times in milliseconds."""

    median_ms: float
    mean_ms: float
    cpu_ms: float = float("nan")
    """CPU time of this process per call (all threads), immune to other processes' load."""

    @classmethod
    def of(cls, seconds: list[float], cpu_s: float = float("nan")) -> Timing:
        n = len(seconds)
        return cls(
            statistics.median(seconds) * 1e3, statistics.fmean(seconds) * 1e3, cpu_s / n * 1e3
        )


@dataclass(frozen=True, slots=True)
class Backend:
    """A running test server: where it is and how to read its stats."""

    base_url: str

    def stats(self) -> dict[str, Any]:
        root = self.base_url.removesuffix("/v1")
        with urllib.request.urlopen(root + STATS_PATH, timeout=10) as response:
            stats: dict[str, Any] = json.load(response)
        return stats


@contextlib.contextmanager
def backend(step: Step, mode: ServerMode) -> Iterator[Backend]:
    """A server answering every request with ``step``, in another process or in a thread."""
    if mode == "thread":
        with OpenAICompatServer([step], repeat_last=True) as server:
            yield Backend(server.base_url)
        return
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "script.json"
        steps = [step.model_dump(mode="json")]
        script.write_text(json.dumps({"steps": steps, "repeat_last": True}), encoding="utf-8")
        command = [
            sys.executable,
            "-c",
            "from harecap.cli import main; main()",
            "serve",
            "--script",
            str(script),
        ]
        with subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
        ) as process:
            assert process.stdout is not None
            try:
                yield Backend(process.stdout.readline().strip())
            finally:
                process.terminate()
                process.wait(timeout=30)


def _config(server: Backend, **fields: Any) -> ModelConfig:
    return ModelConfig(
        base_url=server.base_url,
        model="bench",
        api_key_env="HARECAP_BENCH_KEY",
        max_retries=0,
        **fields,
    )


def _time_calls(call: Callable[[], object], n: int) -> list[float]:
    times = []
    for _ in range(n):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return times


def _measure(server: Backend, call: Callable[[], object], n: int) -> tuple[Timing, Timing]:
    """Client wall times (and CPU time) and the server's own times of ``n`` calls."""
    _time_calls(call, min(100, n))  # warm up
    mark = server.stats()["chat_requests"]
    cpu = time.process_time()
    wall = _time_calls(call, n)
    cpu = time.process_time() - cpu
    handled = server.stats()["handle_times_s"][mark : mark + n]
    return Timing.of(wall, cpu), Timing.of(handled)


def overhead(calls: int, mode: ServerMode) -> float:
    """Print the client's overhead per call against a zero-latency server; return its median."""
    with backend(REPLY, mode) as server:
        with OpenAICompatModel(_config(server)) as model:
            client, handler = _measure(server, lambda: model.complete(MESSAGES), calls)
            long_client, long_handler = _measure(server, lambda: model.complete(LONG), calls // 4)
        raw, raw_handler = _measure(server, _raw_http(server), calls)
        with OpenAICompatModel(_config(server, tokenizer="qwen3.5")) as counted:
            counted.complete(MESSAGES)  # loads the vocabulary
            counted_client, counted_handler = _measure(
                server, lambda: counted.complete(MESSAGES), calls // 4
            )
        with tempfile.TemporaryDirectory() as tmp, OpenAICompatModel(_config(server)) as inner:
            cached = CachedModel(inner, Path(tmp))
            context = CallContext(sample_index=0)
            cached.complete(MESSAGES, context=context)
            hit = Timing.of(_time_calls(lambda: cached.complete(MESSAGES, context=context), calls))
    counter = get_counter("qwen3.5")
    print(
        f"client overhead, {calls} sequential calls, zero server latency, server in a {mode}; "
        f"prompt {sum(len(m.content) for m in MESSAGES)} chars = "
        f"{counter.count_prompt(MESSAGES)} qwen3.5 tokens (2 messages):"
    )
    rows = [
        ("OpenAICompatModel.complete", client, handler),
        ("  same, 30-message conversation", long_client, long_handler),
        ("  same, with tokenizer=qwen3.5 counts", counted_client, counted_handler),
        ("bare http.client round trip (reference)", raw, raw_handler),
    ]
    print(f"  {'':<40} {'wall':>9} {'server':>9} {'overhead':>9} {'CPU':>9}")
    for label, wall, server_time in rows:
        print(
            f"  {label:<40} {wall.median_ms:7.3f}ms {server_time.median_ms:7.3f}ms "
            f"{wall.median_ms - server_time.median_ms:7.3f}ms {wall.cpu_ms:7.3f}ms"
        )
    print(f"  {'CachedModel hit (no request)':<40} {hit.median_ms:7.3f}ms")
    shared = " (includes the server thread's)" if mode == "thread" else ""
    print(
        "  columns: medians of the client's wall time, the server's own time and their "
        f"difference; the client process's CPU time per call{shared}"
    )
    result = client.median_ms - handler.median_ms
    verdict = "PASS" if result < 1.0 else "FAIL"
    print(
        f"  => overhead per call: {result:.3f} ms (median wall minus server), "
        f"{client.cpu_ms:.3f} ms client CPU (goal < 1 ms: {verdict})"
    )
    return result


def _raw_http(server: Backend) -> Callable[[], object]:
    url = urlsplit(server.base_url)
    messages = [{"role": m.role, "content": m.content} for m in MESSAGES]
    body = json.dumps({"model": "bench", "messages": messages}).encode()
    headers = {"Content-Type": "application/json"}
    connection = http.client.HTTPConnection(url.hostname or "127.0.0.1", url.port, timeout=10)

    def call() -> bytes:
        connection.request("POST", "/v1/chat/completions", body, headers)
        return connection.getresponse().read()

    return call


@dataclass(frozen=True, slots=True)
class Run:
    """When each request of a concurrent run finished."""

    start: float
    finished: list[float]


def throughput(n: int, latency_s: float, rounds: int, mode: ServerMode) -> float:
    """Print the ratios of measured to ideal throughput for ``n`` threads; return the
    steady-state one."""
    step = REPLY.model_copy(update={"delay_s": latency_s})
    with (
        backend(step, mode) as server,
        OpenAICompatModel(_config(server, max_concurrency=n)) as model,
    ):
        _run_threads(model, n, 1)  # warm up: opens n connections
        mark = server.stats()["chat_requests"]
        run = _run_threads(model, n, rounds)
        stats = server.stats()
    served_s = statistics.fmean(stats["handle_times_s"][mark:])
    ideal = n / latency_s
    total = len(run.finished) / (max(run.finished) - run.start)
    # Steady state: completions in a window that skips the first and last round.
    low, high = run.start + 1.5 * latency_s, max(run.finished) - 1.5 * latency_s
    inside = sum(low <= t < high for t in run.finished)
    steady = inside / (high - low)
    print(
        f"  N={n:<3} steady {steady:6.1f} req/s = {steady / ideal:.3f} of ideal {ideal:.0f}; "
        f"whole run {total:6.1f} req/s = {total / ideal:.3f}; server's mean time "
        f"{served_s * 1e3:.1f} ms; max in flight {stats['max_in_flight']}"
    )
    return steady / ideal


def _run_threads(model: OpenAICompatModel, n: int, rounds: int) -> Run:
    barrier = threading.Barrier(n + 1)
    failures: list[LLMError] = []
    finished: list[float] = []

    def work() -> None:
        barrier.wait()
        for _ in range(rounds):
            try:
                model.complete(MESSAGES)
            except LLMError as e:  # reported below: a benchmark with failures is invalid
                failures.append(e)
            finished.append(time.perf_counter())  # list.append is atomic

    threads = [threading.Thread(target=work) for _ in range(n)]
    for thread in threads:
        thread.start()
    barrier.wait()
    start = time.perf_counter()
    for thread in threads:
        thread.join()
    if failures:
        raise SystemExit(f"{len(failures)} of {n * rounds} requests failed, e.g. {failures[0]}")
    return Run(start, finished)


def main() -> None:
    """Parse options and run both benchmarks."""
    parser = argparse.ArgumentParser(description="Client overhead and concurrent throughput.")
    parser.add_argument("--calls", type=int, default=2000, help="sequential calls (overhead)")
    parser.add_argument("--latency", type=float, default=0.1, help="server latency in seconds")
    parser.add_argument("--rounds", type=int, default=20, help="requests per thread")
    parser.add_argument("--server", choices=["process", "thread"], default="process")
    args = parser.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"machine: {platform.node()}, {os.cpu_count()} CPUs, load average {load:.2f}; "
        f"Python {platform.python_version()}"
    )
    overhead(args.calls, args.server)
    print(
        f"throughput, server latency {args.latency * 1e3:.0f} ms, {args.rounds} requests per "
        f"thread, one shared client, server in a {args.server}:"
    )
    ratios = {n: throughput(n, args.latency, args.rounds, args.server) for n in (1, 8, 32)}
    verdict = "PASS" if ratios[32] >= 0.95 else "FAIL"
    print(f"  => steady-state ratio at N=32: {ratios[32]:.3f} (goal >= 0.95: {verdict})")


if __name__ == "__main__":
    main()
