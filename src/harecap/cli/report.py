"""`harecap report`: the paper's tables and better statistics, from trajectories only."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from harecap.cli.common import Markdown, err_console, print_report
from harecap.experiments.risk import risk_curves
from harecap.report.billing import parse_prices
from harecap.report.build import build_report, write_report
from harecap.runs.outputs import check_output_folder

DEFAULT_OUT = Path("harecap-out/report")

Prices = Annotated[
    str | None,
    typer.Option(
        "--prices",
        help="Price table per million tokens, e.g. input=0.5,cached=0.05,output=1.5 "
        "(cached defaults to input): adds cost to the billable-tokens table.",
    ),
]


def register(app: typer.Typer) -> None:
    """Add this module's commands to the main app."""
    app.command("report")(report)


RunPaths = Annotated[
    list[Path], typer.Argument(help="Run directories (or episode files); shards merge.")
]
BaselineRuns = Annotated[
    list[Path] | None,
    typer.Option(help="Run directory of the baseline (default: the recap runs)."),
]
ReportOut = Annotated[
    Path, typer.Option("-o", "--out", help="Folder for report.md, CSV, LaTeX and PNG files.")
]
BootstrapSeed = Annotated[int, typer.Option(help="Seed of the bootstrap resampling.")]
Resamples = Annotated[int, typer.Option(help="Bootstrap resamples per interval.")]
Plots = Annotated[bool, typer.Option(help="Draw PNG plots.")]
ViewSite = Annotated[
    Path | None,
    typer.Option(help="A `harecap view` site folder: add a table linking episodes into it."),
]
PaperModel = Annotated[
    str | None,
    typer.Option(
        "--paper-model",
        help="Hold every group against this model's rows of the paper (qwen3.5-27b, "
        "qwen3.5-9b, gemma4-26b; default: the paper's model each run's model name "
        "matches, if any).",
    ),
]


def report(
    runs: RunPaths,
    baseline: BaselineRuns = None,
    out: ReportOut = DEFAULT_OUT,
    seed: BootstrapSeed = 0,
    resamples: Resamples = 2000,
    plots: Plots = True,
    prices: Prices = None,
    view: ViewSite = None,
    paper_model: PaperModel = None,
    markdown: Markdown = False,
) -> None:
    """Write the report's tables and plots to a folder and print its summary.

    Episodes are grouped by method, suite and model, as their trajectories
    say. Each group is compared with the ReCAP run of its suite and model
    (or with --baseline). A HaReCAP run whose library carries calibration
    counts (harecap rules calibrate) or that was played with grounder.certify
    adds the risk-coverage table and plot: its library replayed on the
    baseline's leaf grounding calls over a sweep of max_error.

    Example:
        harecap report runs/recap-robotouille-sync-* runs/harecap-* -o out

        harecap report runs/exp-sync --prices input=0.5,cached=0.05,output=1.5 --markdown
        harecap report runs/recap-sync runs/harecap-sync -o out --view harecap-out/view
    """
    table = parse_prices(prices) if prices is not None else None
    created = not out.exists()
    check_output_folder(out, what="report")
    with _no_empty_folder_on_failure(out, created=created):
        link = os.path.relpath(view.resolve() / "index.html", out.resolve()) if view else None
        built = build_report(runs, baselines=baseline or [], seed=seed, resamples=resamples,
                             prices=table, view=link, risk=risk_curves,
                             paper_model=paper_model)  # fmt: skip
        files = write_report(built, out, plots=plots)
    print_report(built, out, files, markdown=markdown)
    err_console.print(
        f"wrote {len(files)} files to {out}", markup=False, highlight=False, soft_wrap=True
    )


@contextmanager
def _no_empty_folder_on_failure(out: Path, *, created: bool) -> Iterator[None]:
    """A report that fails leaves no empty folder behind (one it created)."""
    try:
        yield
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise
