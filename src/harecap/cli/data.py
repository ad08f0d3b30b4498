"""`harecap data`: get benchmark data (`harecap data fetch robotouille`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from harecap.envs.robotouille.datafiles import BASE_URL_ENV, COMMIT, REPOSITORY
from harecap.envs.robotouille.fetch import default_target, fetch_robotouille
from harecap.errors import ConfigError

app = typer.Typer(
    no_args_is_help=True,
    help="Get benchmark data.",
    epilog="Example: harecap data fetch robotouille",
)

DATASETS = ("robotouille", "alfworld")

ALFWORLD_HOWTO = """\
ALFWorld's game files cannot be fetched by harecap. Get them with the alfworld package:
    pip install 'harecap[alfworld]' && alfworld-download
which writes json_2.1.1/ under ~/.cache/alfworld (or $ALFWORLD_DATA). Offline, copy such a
folder from a machine that has it. Then point harecap at it with --data-dir or ALFWORLD_DATA."""


@app.command("fetch")
def fetch(
    dataset: Annotated[str, typer.Argument(help=f"Which data: {', '.join(DATASETS)}.")],
    data_dir: Annotated[
        Path | None,
        typer.Option(
            "--data-dir", help="Folder to fill (default: the user cache, ~/.cache/harecap/<name>)."
        ),
    ] = None,
    base_url: Annotated[
        str | None,
        typer.Option(
            "--base-url",
            help=f"Where '<base>/<path>' serves the files (default: ${BASE_URL_ENV}, else raw "
            "GitHub files of the pinned commit).",
        ),
    ] = None,
) -> None:
    """Download a dataset's pinned files, verify their sha256 and write them atomically.

    Example: harecap data fetch robotouille --data-dir ~/data/robotouille
    """
    if dataset == "alfworld":
        typer.echo(ALFWORLD_HOWTO)
        return
    if dataset != "robotouille":
        raise ConfigError(f"unknown dataset {dataset!r}; known: {', '.join(DATASETS)}")
    report = fetch_robotouille(data_dir, url=base_url)
    typer.echo(
        f"robotouille ({REPOSITORY}@{COMMIT[:8]}): {len(report.downloaded)} downloaded, "
        f"{len(report.kept)} already present and verified, in {report.target}"
    )
    if data_dir is None:
        typer.echo(f"(the default location, {default_target()}, is found without --data-dir)")
