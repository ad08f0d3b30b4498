"""`harecap experiment PLAN.yaml` and `harecap demo`: several runs as one resumable command."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape

from harecap.cli.common import Only, err_console, print_report
from harecap.cli.overrides import reconcile
from harecap.cli.run import (
    DEFAULT_ROOT,
    OUTPUT,
    BaseUrl,
    Executor,
    Limit,
    ModelName,
    Quiet,
    RetryErrors,
    RichProgress,
    Shorthands,
    TaskGlobs,
    Workers,
)
from harecap.config import RunConfig
from harecap.envs.robotouille.fetch import FetchError, fetch_robotouille
from harecap.errors import ConfigError, DataNotFoundError
from harecap.experiments.demo import demo_parts, run_demo
from harecap.experiments.experiment import Players, ProgressFactory
from harecap.experiments.plan import BASELINE_PREFIX, ExperimentPlan, load_plan
from harecap.experiments.protocol import (
    default_folder,
    dry_run_lines,
    errored_stages,
    load_baselines,
    report_plan,
    run_plan,
)
from harecap.report.build import plot_writer
from harecap.report.summary import summary_lines
from harecap.runs.progress import Progress

DEMO_OUT = Path("harecap-out/demo")

PlanFile = Annotated[
    Path,
    typer.Argument(
        help="The experiment plan (YAML): configs/experiments/default.yaml, paper.yaml, "
        "away.yaml or your own (docs/running.md)."
    ),
]
PlanOverrides = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Override a plan field: a.b=value (value parsed as JSON); baseline.<key>=value "
        "overrides a key of every baseline run config.",
    ),
]
Out = Annotated[
    Path | None,
    typer.Option(
        "-o", "--out", help="Experiment folder (default: runs/<plan>-...).", rich_help_panel=OUTPUT
    ),
]
DryRun = Annotated[
    bool,
    typer.Option(
        "--dry-run",
        help="Print the stages, folders and episode counts; play nothing.",
        rich_help_panel=OUTPUT,
    ),
]


def register(app: typer.Typer) -> None:
    """Add this module's commands to the main app."""
    app.command("experiment")(experiment)
    app.command("demo")(demo)


def experiment(
    plan: PlanFile,
    overrides: PlanOverrides = None,
    out: Out = None,
    model: ModelName = None,
    base_url: BaseUrl = None,
    tasks: TaskGlobs = None,
    limit: Limit = None,
    workers: Workers = None,
    executor: Executor = None,
    retry_errors: RetryErrors = False,
    dry_run: DryRun = False,
    quiet: Quiet = False,
) -> None:
    """Play an experiment plan: ReCAP baselines, rule libraries, HaReCAP stages, the report.

    The report covers every stage in the folder, also earlier plans'. Rerunning resumes every
    stage. Exit codes as for `harecap run` (1: an episode of some stage errored).

    Example:
        harecap experiment configs/experiments/default.yaml --model sim --limit 6

        harecap experiment configs/experiments/paper.yaml --base-url http://localhost:8000/v1
            --model Qwen/Qwen3.5-27B -w 8 --set 'libraries=[{"source": "train"}]' --dry-run
    """
    updates = Shorthands(
        workers=workers, executor=executor, limit=limit, tasks=tasks, base_url=base_url, model=model
    ).updates()
    loaded, run_overrides = load_plan(plan, overrides or [])
    baselines = _baselines(loaded, run_overrides, updates)
    folder = out or DEFAULT_ROOT / default_folder(plan, loaded, baselines)
    if dry_run:
        for line in dry_run_lines(loaded, baselines, folder):
            typer.echo(line)
        return
    plot_writer()  # the report at the end draws plots: fail now if it cannot
    players = Players(retry_errors=retry_errors, progress=_stage_progress(quiet))
    done = run_plan(loaded, baselines, folder, players)
    written = report_plan(loaded, baselines, done)
    print_report(
        written.report,
        written.folder,
        written.files,
        markdown=loaded.report.markdown,
        extra=[(str(written.libraries), written.audits)],
    )
    _say(f"report: {written.folder / 'report.md'} ({len(written.files)} files)")
    errored = errored_stages(done)
    if errored:
        _say(
            f"episodes errored in {', '.join(errored)}; rerun the same command with "
            "--retry-errors to play them again"
        )
        raise typer.Exit(1)


def _baselines(
    plan: ExperimentPlan, overrides: list[str], updates: dict[str, Any]
) -> dict[str, RunConfig]:
    """The plan's baseline configs; an error names each ``--set`` as typed (``baseline.*``)."""
    try:
        overrides, updates = reconcile(overrides, updates)
        return load_baselines(plan, overrides, updates)
    except ConfigError as e:
        raise ConfigError(str(e).replace("--set '", f"--set '{BASELINE_PREFIX}")) from None


def _stage_progress(quiet: bool) -> ProgressFactory:
    def progress(label: str, run_dir: Path) -> Progress | None:
        err_console.print(
            f"[bold]{escape(label)}[/] -> {escape(str(run_dir))}", highlight=False, soft_wrap=True
        )
        return None if quiet else RichProgress(label=label)

    return progress


def _say(line: str) -> None:
    err_console.print(line, markup=False, highlight=False, soft_wrap=True)


def demo(
    out: Annotated[
        Path, typer.Option("-o", "--out", help="Folder of the demo's runs and report.")
    ] = DEMO_OUT,
    robotouille_data: Annotated[
        Path | None,
        typer.Option("--robotouille-data", help="Robotouille data folder (default: found)."),
    ] = None,
    only: Only = None,
    fetch: Annotated[
        bool,
        typer.Option(
            "--fetch",
            help="First try to download the upstream Robotouille files; a failed download "
            "only says in one line what was skipped.",
        ),
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bars.")] = False,
) -> None:
    """The offline demo: the whole experiment with the SIMULATED LLM on both benchmarks.

    ReCAP, rules learned from its successes, HaReCAP at m = 1, 2, 4 and the
    held-out variant, on a few short Robotouille tasks and on tiny ALFWorld
    games; then a short summary (the full report goes to files). Without the
    upstream Robotouille files it plays harecap's own tiny Robotouille tasks
    (suite robotouille/tiny). No network, no GPU; a few minutes on 2 cores.
    The simulated model's numbers are not a language model's results.

    Example:
        harecap demo --fetch -o harecap-out/demo
    """
    plot_writer()  # the report at the end draws plots: fail now if it cannot
    if fetch and robotouille_data is None:
        _try_fetch()
    parts = demo_parts(robotouille_data, only or ())
    done = run_demo(out, parts, progress=lambda name: _demo_progress(name, quiet), say=_say)
    for line in summary_lines(done.report, folder=out / "report", files=done.files):
        typer.echo(line)
    typer.echo(f"look at the episodes: harecap view {out} -o {out / 'view'}")


def _demo_progress(name: str, quiet: bool) -> ProgressFactory:
    def progress(label: str, run_dir: Path) -> Progress | None:
        if quiet:
            err_console.print(f"{name}: {label}", markup=False, highlight=False)
            return None
        return RichProgress(label=f"{name} {label}")

    return progress


def _try_fetch() -> None:
    """Download the upstream Robotouille files; on failure say in one line what was skipped."""
    try:
        got = fetch_robotouille()
    except (FetchError, DataNotFoundError) as e:
        _say(f"skipped the Robotouille download ({e})")
        return
    if got.downloaded:
        _say(f"robotouille: {len(got.downloaded)} upstream files downloaded to {got.target}")
