"""`harecap serve`: run the local OpenAI-compatible test server (scripted or simulated replies).

``--script`` answers from a script of replies; ``--sim`` answers with harecap's simulated LLM
(through the server's responder hook), so runs can go through the real HTTP client code path.
Other sources of replies build a :data:`~harecap.llm.testserver.Responder` and hand
``OpenAICompatServer(responder=..., host=host, port=port)`` to :func:`run_server`; the printing
and shutdown behaviour stays the same.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType
from typing import Annotated, NamedTuple

import typer

from harecap.cli.common import err_console
from harecap.envs.robotouille.datafiles import (
    DATA_DIR_ENV,
    DOMAIN_FILE,
    resolve_robotouille_dir,
)
from harecap.errors import ConfigError, DataNotFoundError
from harecap.llm.testserver import OpenAICompatServer, load_script
from harecap.sim import PROFILE_NAMES, SimConfig, make_sim


def register(app: typer.Typer) -> None:
    """Add this module's commands to the main app."""
    app.command("serve")(serve)


ScriptFile = Annotated[
    Path | None,
    typer.Option(
        "--script", help="JSON or YAML file: a list of steps, or {steps, model, repeat_last}."
    ),
]
UseSim = Annotated[bool, typer.Option("--sim", help="Answer with harecap's simulated LLM instead.")]
ServeSimSeed = Annotated[int, typer.Option("--sim-seed", help="Seed of the simulated LLM.")]
ServeSimProfile = Annotated[
    str,
    typer.Option(
        "--sim-profile", help=f"Error profile of the simulated LLM: {', '.join(PROFILE_NAMES)}."
    ),
]
SimLatency = Annotated[
    float, typer.Option("--sim-latency", help="Seconds the simulated LLM waits per call.")
]
SimData = Annotated[
    Path | None,
    typer.Option(
        "--data-dir",
        "--robotouille-dir",
        help="Robotouille data folder the simulated LLM reads (--sim; default: "
        "$HARECAP_DATA_DIR, else the user cache that `harecap data fetch` fills).",
    ),
]
RejectField = Annotated[
    list[str] | None,
    typer.Option(
        "--reject-field",
        help="Answer requests carrying this body field with a 400 (repeatable), e.g. "
        "response_format: a server without JSON mode.",
    ),
]
ContextSize = Annotated[
    int | None,
    typer.Option(
        "--context-size",
        min=1,
        help="Refuse prompts longer than this many tokens (a context-length 400) and list "
        "it as max_model_len in /v1/models.",
    ),
]
Port = Annotated[int, typer.Option(help="TCP port; 0 picks a free one.")]
Host = Annotated[str, typer.Option(help="Interface to bind.")]


def serve(
    script: ScriptFile = None,
    sim: UseSim = False,
    sim_seed: ServeSimSeed = 0,
    sim_profile: ServeSimProfile = "default",
    sim_latency: SimLatency = 0.0,
    robotouille_dir: SimData = None,
    reject_field: RejectField = None,
    context_size: ContextSize = None,
    port: Port = 0,
    host: Host = "127.0.0.1",
) -> None:
    """Serve scripted or simulated chat replies over the OpenAI API until interrupted.

    The first line on stdout is the base URL to give clients (model.base_url). With --sim, the
    model name is the simulated LLM's (sim:<profile>); its replies are a stand-in, never a
    model's results: its model list and replies say so ("harecap_simulated": true), and
    `harecap run --base-url` records such runs as simulated and labels them [SIMULATED].
    Its usage reports cached_tokens as a shared prefix cache would: the longest common
    prefix, in tokens, with the last 64 requests it served (accounting only).

    Example:
        harecap serve --script replies.yaml --port 8765
        harecap serve --sim --sim-seed 1 --sim-profile default --port 8765
        harecap serve --sim --context-size 8192 --reject-field response_format
    """
    if sim == (script is not None):
        raise typer.BadParameter("give exactly one of --script FILE or --sim")
    listen = _Listen(host, port, tuple(reject_field or ()), context_size)
    if script is None:
        config = _sim_config(sim_seed, sim_profile, sim_latency, robotouille_dir)
        server, what = _sim_server(config, listen)
    else:
        server, what = _script_server(script, listen)
    run_server(server, what=what)


class _Listen(NamedTuple):
    """Where and how a served model listens, whatever answers."""

    host: str
    port: int
    rejected: tuple[str, ...]
    context_size: int | None


def _sim_config(seed: int, profile: str, latency: float, robotouille_dir: Path | None) -> SimConfig:
    try:
        config = SimConfig(
            seed=seed, profile=profile, latency_s=latency, robotouille_dir=robotouille_dir
        )
    except ValueError as e:
        raise ConfigError(f"--sim options: {e}") from None
    _check_sim_data(robotouille_dir)
    return config


def _sim_server(config: SimConfig, at: _Listen) -> tuple[OpenAICompatServer, str]:
    model = make_sim(config)
    server = _bind(
        lambda: OpenAICompatServer(
            responder=model.responder,
            host=at.host,
            port=at.port,
            model=model.name,
            reject_fields=at.rejected,
            context_size=at.context_size,
            simulated=True,
            keep_requests=REQUEST_LOG,
        ),
        host=at.host,
        port=at.port,
    )
    return server, f"the simulated LLM {model.name} (seed {config.seed})"


def _script_server(script: Path, at: _Listen) -> tuple[OpenAICompatServer, str]:
    spec = load_script(script)
    server = _bind(
        lambda: OpenAICompatServer(
            spec.steps,
            host=at.host,
            port=at.port,
            model=spec.model,
            repeat_last=spec.repeat_last,
            reject_fields=at.rejected or spec.reject_fields,
            context_size=at.context_size or spec.context_size,
            context_counter=spec.context_counter,
            publish_context=spec.publish_context,
            keep_requests=REQUEST_LOG,
        ),
        host=at.host,
        port=at.port,
    )
    return server, f"{len(spec.steps)} scripted replies from {script}"


REQUEST_LOG = 100
"""How many recent requests a served model keeps in memory (a server may run for days)."""


def _check_sim_data(robotouille_dir: Path | None) -> None:
    """The simulated LLM reads Robotouille's data files: refuse to start without them."""
    try:
        resolve_robotouille_dir(robotouille_dir)
    except DataNotFoundError:
        where = (
            f"--data-dir {robotouille_dir} holds no {DOMAIN_FILE}"
            if robotouille_dir is not None
            else "no Robotouille data found"
        )
        raise DataNotFoundError(
            f"harecap serve --sim: {where}; the simulated LLM reads it to answer Robotouille "
            "prompts. Run `harecap data fetch robotouille`, or pass --data-dir DIR "
            f"(or set {DATA_DIR_ENV}) to a folder holding {DOMAIN_FILE}"
        ) from None


def _bind(make: Callable[[], OpenAICompatServer], *, host: str, port: int) -> OpenAICompatServer:
    """``make()``, with a port or interface that cannot be bound as a one-line error."""
    try:
        return make()
    except OSError as e:
        raise ConfigError(
            f"cannot listen on {host}:{port} ({e.strerror or e}); another server may hold the "
            "port: choose another with --port, or --port 0 for a free one"
        ) from None


def run_server(server: OpenAICompatServer, *, what: str) -> None:
    """Print ``server``'s base URL as the first stdout line, then serve until Ctrl-C or kill."""
    try:
        with _stopped_by_signals():  # before the URL: a client may signal as soon as it reads it
            sys.stdout.write(server.base_url + "\n")
            sys.stdout.flush()
            err_console.print(
                f"serving {what} on {server.base_url} (model {server.model!r}); Ctrl-C stops",
                markup=False,
            )
            server.serve_forever()
    except KeyboardInterrupt:
        err_console.print(f"stopped after {server.chat_count} chat request(s)")
    finally:
        server.close()


@contextlib.contextmanager
def _stopped_by_signals() -> Iterator[None]:
    """Ctrl-C (SIGINT) and ``kill`` (SIGTERM) both stop the server cleanly.

    Also where SIGINT came in ignored: a server started in the background by a shell without job
    control.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers belong to the main thread: leave them to its owner
        return

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    before = {n: signal.signal(n, interrupt) for n in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in before.items():
            signal.signal(number, handler)
