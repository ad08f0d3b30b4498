"""`harecap serve`: run the local OpenAI-compatible test server (scripted replies).

To add another source of replies (e.g. ``--sim``), build a
:data:`~harecap.llm.testserver.Responder` and hand
``OpenAICompatServer(responder=..., host=host, port=port)`` to :func:`run_server`; the
printing and shutdown behaviour stays the same.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from harecap.cli.common import err_console
from harecap.llm.testserver import OpenAICompatServer, load_script


def register(app: typer.Typer) -> None:
    """Add this module's commands to the main app."""
    app.command("serve")(serve)


def serve(
    script: Annotated[
        Path,
        typer.Option(
            "--script", help="JSON or YAML file: a list of steps, or {steps, model, repeat_last}."
        ),
    ],
    port: Annotated[int, typer.Option(help="TCP port; 0 picks a free one.")] = 0,
    host: Annotated[str, typer.Option(help="Interface to bind.")] = "127.0.0.1",
) -> None:
    """Serve scripted chat replies over the OpenAI API until interrupted.

    The first line on stdout is the base URL to give clients (model.base_url).

    Example:
        harecap serve --script replies.yaml --port 8765
    """
    spec = load_script(script)
    server = OpenAICompatServer(
        spec.steps, host=host, port=port, model=spec.model, repeat_last=spec.repeat_last
    )
    run_server(server, what=f"{len(spec.steps)} scripted replies from {script}")


def run_server(server: OpenAICompatServer, *, what: str) -> None:
    """Print ``server``'s base URL as the first stdout line, then serve until Ctrl-C."""
    sys.stdout.write(server.base_url + "\n")
    sys.stdout.flush()
    err_console.print(f"serving {what} on {server.base_url} (model {server.model!r}); Ctrl-C stops")
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        err_console.print(f"stopped after {len(server.chat_requests)} chat request(s)")
    finally:
        server.close()
