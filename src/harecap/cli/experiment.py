"""`harecap experiment`: the paper's protocol in one resumable command, then the report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from harecap.cli.common import Markdown, err_console, print_report
from harecap.cli.overrides import reconcile
from harecap.cli.paper import paper_protocol
from harecap.cli.report import Prices
from harecap.cli.run import (
    DEFAULT_ROOT,
    METHOD,
    OUTPUT,
    BaseUrl,
    DataDir,
    Executor,
    Limit,
    ModelName,
    NoCache,
    Overrides,
    Quiet,
    RayAddress,
    RetryErrors,
    RichProgress,
    SimProfile,
    SimSeed,
    TaskGlobs,
    Workers,
    flag_updates,
)
from harecap.config import config_hash, load_config
from harecap.envs.robotouille.fetch import FetchError, fetch_robotouille
from harecap.errors import ConfigError, DataNotFoundError
from harecap.experiments.experiment import demo_parts, run_experiment
from harecap.experiments.library_audit import audit_experiment, audit_markdown
from harecap.experiments.protocol import library_rows
from harecap.experiments.risk import risk_curves
from harecap.experiments.training import LIBRARY_SOURCES, LibrarySource
from harecap.files import write_atomic
from harecap.report.billing import parse_prices
from harecap.report.build import build_report, plot_writer, write_report
from harecap.report.library_table import with_libraries
from harecap.report.summary import summary_lines
from harecap.rules.certify import CERTIFY_POOLS, CertifyPool
from harecap.runs.progress import Progress

DEMO_OUT = Path("harecap-out/demo")


DESIGN = "Experiment design"


def register(app: typer.Typer) -> None:
    """Add this module's commands to the main app."""
    app.command("experiment")(experiment)
    app.command("demo")(demo)


def experiment(
    config: Annotated[
        Path | None,
        typer.Argument(
            help="The ReCAP baseline config (YAML); with --protocol paper, the folder holding "
            "the ReCAP presets (default: configs/)."
        ),
    ] = None,
    overrides: Overrides = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--out",
            help="Experiment folder (default: runs/experiment-...).",
            rich_help_panel=OUTPUT,
        ),
    ] = None,
    support: Annotated[
        list[int] | None,
        typer.Option(
            "--support",
            help="Support threshold m of the HaReCAP stages, labelled s=m (repeatable; default "
            "1 2 4).",
            rich_help_panel=DESIGN,
        ),
    ] = None,
    heldout_support: Annotated[
        list[int] | None,
        typer.Option(
            "--heldout-support",
            help="m of the held-out variant (default 2).",
            rich_help_panel=DESIGN,
        ),
    ] = None,
    heldout: Annotated[
        bool,
        typer.Option(
            help="Also learn rules on disjoint episodes (two folds).", rich_help_panel=DESIGN
        ),
    ] = True,
    library_from: Annotated[
        str,
        typer.Option(
            help="Also learn a library away from the evaluation: train (the benchmark's "
            "training tasks) or seeds (Robotouille: the evaluated recipes at other seeds).",
            rich_help_panel=DESIGN,
        ),
    ] = "eval",
    library_size: Annotated[
        int,
        typer.Option(
            help="Seeds per task (Robotouille) or games (ALFWorld) of that source.",
            rich_help_panel=DESIGN,
        ),
    ] = 10,
    untyped_ids: Annotated[
        bool,
        typer.Option(
            "--untyped-ids",
            help="Every library's keys drop the ids' types (rules learn).",
            rich_help_panel=METHOD,
        ),
    ] = False,
    type_words: Annotated[
        bool,
        typer.Option(
            "--type-words",
            help="Every library also learns id-free leaves that name objects by type word.",
            rich_help_panel=METHOD,
        ),
    ] = False,
    plan_reflexes: Annotated[
        bool,
        typer.Option(
            "--plan-reflexes",
            help="Every HaReCAP stage also reuses the library's learned decompositions at "
            "non-leaf nodes instead of their DOWN calls (grounder.plan_reflexes; stages "
            "*-plans, labels '+plans').",
            rich_help_panel=METHOD,
        ),
    ] = False,
    certify: Annotated[
        float | None,
        typer.Option(
            "--certify",
            metavar="MAX_ERROR",
            help="Also calibrate the library (the --library-from one, else the in-sample one) "
            "on a ReCAP run of the evaluated recipes at other seeds (recap-calibration) and "
            "play HaReCAP with grounder.certify at this max_error (stages *-certified; "
            "Robotouille only).",
            rich_help_panel=DESIGN,
        ),
    ] = None,
    certify_pool: Annotated[
        str,
        typer.Option(
            help="Whose calibration counts bound a rule: rule, action_key or library.",
            rich_help_panel=DESIGN,
        ),
    ] = "rule",
    calibration_size: Annotated[
        int,
        typer.Option(
            help="Seeds per evaluated recipe of the --certify calibration run.",
            rich_help_panel=DESIGN,
        ),
    ] = 10,
    protocol: Annotated[
        str,
        typer.Option(
            help="single: one suite from CONFIG; paper: the paper's whole design (ReCAP on "
            "Robotouille sync and async and ALFWorld, the pooled Robotouille library, HaReCAP "
            "at m = 1, 2, 4, one report).",
            rich_help_panel=DESIGN,
        ),
    ] = "single",
    pool: Annotated[
        list[Path] | None,
        typer.Option(
            "--pool",
            help="Also learn the library from the successes of this ReCAP run directory of the "
            "same env (repeatable; the paper pools Robotouille's two splits).",
            rich_help_panel=DESIGN,
        ),
    ] = None,
    pooled: Annotated[
        bool,
        typer.Option(
            help="With --protocol paper: one Robotouille library over both splits.",
            rich_help_panel=DESIGN,
        ),
    ] = True,
    workers: Workers = None,
    executor: Executor = None,
    ray_address: RayAddress = None,
    limit: Limit = None,
    tasks: TaskGlobs = None,
    retry_errors: RetryErrors = False,
    no_cache: NoCache = False,
    base_url: BaseUrl = None,
    model: ModelName = None,
    sim_seed: SimSeed = None,
    sim_profile: SimProfile = None,
    data_dir: DataDir = None,
    seed: Annotated[
        int, typer.Option(help="Seed of the report's bootstrap.", rich_help_panel=OUTPUT)
    ] = 0,
    prices: Prices = None,
    markdown: Markdown = False,
    quiet: Quiet = False,
) -> None:
    """ReCAP baseline, rules from its successes, HaReCAP at each m, the report.

    The held-out variant learns each fold's rules from the other fold's
    episodes, so no task is evaluated with rules learned on it. With
    --library-from train, ReCAP also plays tasks disjoint from the
    evaluation, learns a library there and HaReCAP is played with it;
    report/libraries.md gives every library's coverage and precision on
    the baseline's leaf grounding calls. With --certify MAX_ERROR, ReCAP
    also plays the evaluated recipes at seeds neither evaluated nor used
    by the library source, the library is calibrated there and HaReCAP is
    played with grounder.certify; the report adds its risk-coverage
    table and plot. Rerunning the same command resumes
    every stage. Exit codes as for `harecap run` (1 when an episode of any
    stage errored).

    Example:
        harecap experiment configs/recap-robotouille-sync.yaml --limit 20
            --base-url http://localhost:8000/v1 --model Qwen/Qwen3.5-27B -w 8

        harecap experiment configs/recap-robotouille-sync.yaml --limit 6 --model sim

        harecap experiment configs/recap-robotouille-sync.yaml --model sim
            --library-from train --library-size 20

        harecap experiment configs/recap-robotouille-sync.yaml --model sim
            --support 2 --plan-reflexes

        harecap experiment configs/recap-robotouille-sync.yaml --model sim
            --library-from seeds --support 2 --certify 0.01 --certify-pool library

        harecap experiment --protocol paper configs/ --model sim --limit 2
    """
    updates = flag_updates(
        workers=workers,
        executor=executor,
        ray_address=ray_address,
        limit=limit,
        tasks=tasks,
        no_cache=no_cache,
        base_url=base_url,
        model=model,
        sim_seed=sim_seed,
        sim_profile=sim_profile,
        data_dir=data_dir,
    )
    overrides, updates = reconcile(overrides or [], updates)
    if protocol not in ("single", "paper"):
        raise ConfigError(f"--protocol {protocol}: choose single or paper")
    if protocol == "paper":
        if library_from != "eval" or pool or certify is not None:
            raise ConfigError(
                "--protocol paper learns the paper's libraries: drop --library-from and --certify"
            )
        if plan_reflexes:
            raise ConfigError(
                "--protocol paper plays the paper's HaReCAP: drop --plan-reflexes, or use "
                "--protocol single with one ReCAP config"
            )
        paper_protocol(
            config,
            overrides=overrides or [],
            updates=updates,
            out=out,
            supports=support,
            pooled=pooled,
            seed=seed,
            prices=parse_prices(prices) if prices is not None else None,
            quiet=quiet,
            markdown=markdown,
        )
        return
    if config is None:
        raise ConfigError(
            "give the ReCAP baseline config, e.g. configs/recap-robotouille-sync.yaml "
            "(or --protocol paper)"
        )
    cfg = load_config(config, overrides or [], updates=updates)
    if library_from not in LIBRARY_SOURCES:
        raise ConfigError(f"--library-from {library_from}: choose {', '.join(LIBRARY_SOURCES)}")
    source: LibrarySource = library_from
    if certify_pool not in CERTIFY_POOLS:
        raise ConfigError(f"--certify-pool {certify_pool}: choose {', '.join(CERTIFY_POOLS)}")
    if certify is not None and not 0.0 <= certify <= 1.0:
        raise ConfigError(f"--certify {certify:g}: a max_error between 0 and 1, e.g. 0.01")
    pool_name: CertifyPool = certify_pool
    price_table = parse_prices(prices) if prices is not None else None
    folder = out or DEFAULT_ROOT / f"experiment-{config.stem}-{config_hash(cfg)[:8]}"
    plot_writer()  # the report at the end draws plots: fail now if it cannot

    def progress(label: str, run_dir: Path) -> Progress | None:
        err_console.print(
            f"[bold]{escape(label)}[/] -> {escape(str(run_dir))}", highlight=False, soft_wrap=True
        )
        return None if quiet else RichProgress(label=label)

    done = run_experiment(
        cfg,
        folder,
        supports=support or [1, 2, 4],
        heldout_supports=(heldout_support or [2]) if heldout else [],
        retry_errors=retry_errors,
        progress=progress,
        library_from=source,
        library_size=library_size,
        typed_ids=not untyped_ids,
        pool=pool or (),
        type_words=type_words,
        plan_reflexes=plan_reflexes,
        certify=certify,
        certify_pool=pool_name,
        calibration_size=calibration_size,
    )
    report = build_report(done.run_dirs, seed=seed, prices=price_table, risk=risk_curves)
    used = {s.library: s.library.stem for s in done.stages if s.library is not None}
    thresholds = support or [1, 2, 4]
    rows = library_rows([(n, p) for p, n in used.items()], thresholds)
    report = with_libraries(report, rows, thresholds)
    files = write_report(report, folder / "report")
    audits = audit_markdown(audit_experiment(done))
    write_atomic(folder / "report" / "libraries.md", audits)
    print_report(
        report,
        folder / "report",
        files,
        markdown=markdown,
        extra=[(str(folder / "report" / "libraries.md"), audits)],
    )
    err_console.print(
        f"report: {folder / 'report' / 'report.md'} ({len(files)} files)",
        markup=False,
        highlight=False,
        soft_wrap=True,
    )
    errored = [s.label for s in done.stages if any(r.status == "error" for r in s.results)]
    if errored:
        err_console.print(
            f"episodes errored in {', '.join(errored)}; rerun the same command with "
            "--retry-errors to play them again",
            markup=False,
            highlight=False,
            soft_wrap=True,
        )
        raise typer.Exit(1)


def demo(
    out: Annotated[
        Path, typer.Option("-o", "--out", help="Folder of the demo's runs and report.")
    ] = DEMO_OUT,
    robotouille_data: Annotated[
        Path | None,
        typer.Option("--robotouille-data", help="Robotouille data folder (default: found)."),
    ] = None,
    only: Annotated[
        list[str] | None,
        typer.Option("--only", help="robotouille or alfworld (repeatable; default both)."),
    ] = None,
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
    folders: list[Path] = []
    for part in demo_parts(robotouille_data, only or ()):
        if part.note:
            err_console.print(part.note, markup=False, highlight=False, soft_wrap=True)

        def progress(label: str, run_dir: Path, name: str = part.name) -> Progress | None:
            if quiet:
                err_console.print(f"{name}: {label}", markup=False, highlight=False)
                return None
            return RichProgress(label=f"{name} {label}")

        try:
            done = run_experiment(part.config, out / part.name, progress=progress)
        except DataNotFoundError as e:
            err_console.print(
                f"skipped the {part.name} demo: {e}", markup=False, highlight=False, soft_wrap=True
            )
            continue
        folders.extend(done.run_dirs)
    if not folders:
        raise DataNotFoundError("no demo could run; see the messages above")
    report = build_report(folders, view="../view/index.html")
    files = write_report(report, out / "report")
    for line in summary_lines(report, folder=out / "report", files=files):
        typer.echo(line)
    typer.echo(f"look at the episodes: harecap view {out} -o {out / 'view'}")


def _try_fetch() -> None:
    """Download the upstream Robotouille files; on failure say in one line what was skipped."""
    try:
        got = fetch_robotouille()
    except (FetchError, DataNotFoundError) as e:
        err_console.print(
            f"skipped the Robotouille download ({e})", markup=False, highlight=False, soft_wrap=True
        )
        return
    if got.downloaded:
        err_console.print(
            f"robotouille: {len(got.downloaded)} upstream files downloaded to {got.target}",
            markup=False,
            highlight=False,
        )
