"""`harecap view`: a static site over run directories, or one plan tree in the terminal."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from harecap.cli.common import console, err_console
from harecap.errors import ConfigError

DEFAULT_OUT = Path("harecap-out/view")


def register(app: typer.Typer) -> None:
    """Add this module's commands to the main app."""
    app.command("view")(view)


ViewRuns = Annotated[
    list[Path] | None,
    typer.Argument(help="Run directories (or folders of runs, or episode files)."),
]
SiteOut = Annotated[
    Path, typer.Option("-o", "--out", help="Folder of the site (replaced if it is one).")
]
TreeOf = Annotated[
    Path | None,
    typer.Option("--tree", help="Print the plan tree of this episode file and stop."),
]
ReportPage = Annotated[
    Path | None,
    typer.Option(
        help="Report folder to show as a page of the site (default: RUN_DIR/report or "
        "the report folder beside the run directories, when present)."
    ),
]
Serve = Annotated[
    bool, typer.Option("--serve", help="Then serve the site on 127.0.0.1 until Ctrl-C.")
]
ServePort = Annotated[int, typer.Option(help="Port for --serve (0: any free port).")]


def view(
    runs: ViewRuns = None,
    out: SiteOut = DEFAULT_OUT,
    tree: TreeOf = None,
    report: ReportPage = None,
    serve: Serve = False,
    port: ServePort = 8000,
) -> None:
    """Write a static site to look at runs: episodes, plan trees, pairs, rules.

    The site needs no network or server: open index.html from the
    folder, or add --serve to look at it from another machine through
    an SSH tunnel. The report of the runs becomes a page of the site.
    Texts of runs are shown as text (no HTML, no terminal escape
    codes). --tree prints one episode's plan tree instead.

    Example:
        harecap view runs/recap-sync runs/harecap-sync -o harecap-out/view
        harecap view --tree runs/harecap-sync/episodes/synchronous__0_cheese_sandwich__42.jsonl
    """
    from harecap.escape import terminal_line
    from harecap.view.load import read_trace
    from harecap.view.site import build_site
    from harecap.view.terminal import episode_tree, shown

    if tree is not None:
        if not tree.is_file():
            raise ConfigError(f"--tree {terminal_line(tree)}: no such episode file")
        console.print(episode_tree(read_trace(tree)))
        return
    if not runs:
        raise ConfigError("give run directories to view (or --tree EPISODE.jsonl)")
    site = build_site(runs, out, report=report)
    for problem in site.problems:
        err_console.print(f"[yellow]warning:[/] {shown(problem)}", highlight=False, soft_wrap=True)
    counts = f"{site.runs} runs, {site.episodes} episodes, {site.pairs} pairs"
    typer.echo(f"{counts}: {terminal_line(site.index)}")
    if serve:
        _serve(out, port)


def _serve(out: Path, port: int) -> None:
    """Serve the site folder ``out`` on 127.0.0.1 until Ctrl-C."""
    from harecap.view.serve import site_server

    try:
        server = site_server(out, port)
    except OSError as e:
        raise ConfigError(f"--port {port}: cannot serve on 127.0.0.1 ({e.strerror}); "
                          "choose another port (0: any free one)") from None  # fmt: skip
    typer.echo(f"serving on http://127.0.0.1:{server.server_address[1]}/ (Ctrl-C stops)")
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
