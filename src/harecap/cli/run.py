"""`harecap run`: play a suite with one method and one model into a run directory."""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from harecap.cli.common import console, err_console
from harecap.cli.overrides import FLAG_KEYS, reconcile
from harecap.config import RunConfig, config_hash, load_config
from harecap.errors import ConfigError, HarecapError
from harecap.runs.facts import abstention_line, plan_line, run_facts
from harecap.runs.layout import RunDir
from harecap.runs.notes import fidelity_notes
from harecap.runs.progress import NoProgress, RunTotals, counts_line, resume_line
from harecap.runs.results import EpisodeResult
from harecap.runs.runner import run_suite
from harecap.sim import PROFILE_NAMES, SimConfig

DEFAULT_ROOT = Path("runs")

# The panels `--help` groups the options of `run` and `experiment` into.
CONFIG = "Config and data"
TASKS = "Task selection"
MODEL = "Model"
METHOD = "Method"
EXECUTION = "Execution"
OUTPUT = "Output"
"""Where run directories go when ``-o`` is not given (relative to the working directory)."""

# Options `run` shares with `experiment` (one declaration each).
Overrides = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Override a config key: a.b=value (value parsed as JSON).",
        rich_help_panel=CONFIG,
    ),
]
Workers = Annotated[
    int | None,
    typer.Option(
        "-w", "--workers", help="Episodes at once (one shared model).", rich_help_panel=EXECUTION
    ),
]
Executor = Annotated[
    str | None,
    typer.Option(
        "--executor",
        help="Where episodes play: thread, process or ray (default: process for ALFWorld "
        "with several workers, else thread).",
        rich_help_panel=EXECUTION,
    ),
]
RayAddress = Annotated[
    str | None,
    typer.Option(
        "--ray-address",
        help="Ray cluster for --executor ray (default: a local one).",
        rich_help_panel=EXECUTION,
    ),
]
Limit = Annotated[
    int | None, typer.Option(help="Play the first N selected tasks.", rich_help_panel=TASKS)
]
TaskGlobs = Annotated[
    list[str] | None,
    typer.Option("--tasks", help="Glob on task ids (repeatable).", rich_help_panel=TASKS),
]
NoCache = Annotated[
    bool, typer.Option("--no-cache", help="Do not use the response cache.", rich_help_panel=MODEL)
]
BaseUrl = Annotated[
    str | None,
    typer.Option("--base-url", help="OpenAI-compatible server URL.", rich_help_panel=MODEL),
]
ModelName = Annotated[
    str | None,
    typer.Option(
        "--model",
        help="Model name to request; 'sim' plays harecap's simulated LLM instead.",
        rich_help_panel=MODEL,
    ),
]
SimSeed = Annotated[
    int | None,
    typer.Option(
        "--sim-seed", help="Seed of the simulated LLM (with --model sim).", rich_help_panel=MODEL
    ),
]
SimProfile = Annotated[
    str | None,
    typer.Option(
        "--sim-profile",
        help=f"Error profile of the simulated LLM: {', '.join(PROFILE_NAMES)}.",
        rich_help_panel=MODEL,
    ),
]
DataDir = Annotated[
    Path | None,
    typer.Option(
        "--data-dir",
        help="Benchmark data folder (env.data_dir; default: $HARECAP_DATA_DIR, for ALFWorld "
        "$ALFWORLD_DATA, else the user cache that `harecap data fetch` fills).",
        rich_help_panel=CONFIG,
    ),
]
Quiet = Annotated[
    bool, typer.Option("--quiet", "-q", help="No progress bar.", rich_help_panel=OUTPUT)
]
RetryErrors = Annotated[
    bool,
    typer.Option("--retry-errors", help="Play errored episodes again.", rich_help_panel=EXECUTION),
]


def register(app: typer.Typer) -> None:
    """Add this module's commands to the main app."""
    app.command("run")(run)


RunOut = Annotated[
    Path | None,
    typer.Option(
        "-o", "--out", help="Run directory (default: runs/CONFIG-HASH).", rich_help_panel=OUTPUT
    ),
]
Shard = Annotated[
    str | None, typer.Option(help="Play part i of n: i/n (from 1).", rich_help_panel=TASKS)
]
Resume = Annotated[
    bool,
    typer.Option(
        help="Skip finished episodes; --no-resume plays all again.", rich_help_panel=EXECUTION
    ),
]
Force = Annotated[
    bool,
    typer.Option(
        "--force", help="Add to a run directory of another config.", rich_help_panel=OUTPUT
    ),
]
Library = Annotated[
    Path | None,
    typer.Option(
        "--library",
        help="Rule library of a HaReCAP config (grounder.library; relative to the current "
        "folder, while a path written in the config is relative to the config's folder).",
        rich_help_panel=METHOD,
    ),
]
PlanReflexes = Annotated[
    bool,
    typer.Option(
        "--plan-reflexes",
        help="Reuse the library's learned decompositions at non-leaf nodes instead of their "
        "DOWN calls (grounder.plan_reflexes; HaReCAP configs).",
        rich_help_panel=METHOD,
    ),
]


def run(
    config: Annotated[Path, typer.Argument(help="Run config (YAML), e.g. configs/*.yaml.")],
    overrides: Overrides = None,
    out: RunOut = None,
    workers: Workers = None,
    executor: Executor = None,
    ray_address: RayAddress = None,
    limit: Limit = None,
    tasks: TaskGlobs = None,
    shard: Shard = None,
    resume: Resume = True,
    retry_errors: RetryErrors = False,
    force: Force = False,
    no_cache: NoCache = False,
    base_url: BaseUrl = None,
    model: ModelName = None,
    sim_seed: SimSeed = None,
    sim_profile: SimProfile = None,
    data_dir: DataDir = None,
    library: Library = None,
    plan_reflexes: PlanReflexes = False,
    quiet: Quiet = False,
) -> None:
    """Run every selected task of a suite and write a resumable run directory.

    Rerunning the same command resumes: finished episodes are skipped,
    interrupted ones are played again, and a damaged results table is
    rebuilt from the trajectories. Ctrl-C stops at once; nothing
    finished is lost. A model server is checked before the first episode.

    Exit codes: 0 every selected episode finished without error; 1 some
    episodes errored (--retry-errors plays them again); 2 bad input or a
    failed server check (nothing played); 3 stopped because episodes kept
    failing with the same server error, or a write failed (disk full);
    130 interrupted.

    Example:
        harecap run configs/recap-robotouille-sync.yaml --workers 8 --limit 20
            --base-url http://localhost:8000/v1 --model Qwen/Qwen3.5-27B

        harecap run configs/recap-alfworld.yaml --model sim --sim-seed 1 --limit 5

        harecap run configs/harecap-robotouille-sync.yaml --library rules/sync.json

        harecap run configs/harecap-robotouille-sync.yaml --library rules/sync.json
            --plan-reflexes
    """
    flags = Shorthands(workers=workers, executor=executor, ray_address=ray_address, limit=limit,
                       tasks=tasks, shard=shard, no_cache=no_cache, base_url=base_url,
                       model=model, sim_seed=sim_seed, sim_profile=sim_profile,
                       data_dir=data_dir)  # fmt: skip
    cfg = _config(config, overrides or [], flags, library, plan_reflexes=plan_reflexes)
    run_dir = RunDir(out or default_run_dir(config, cfg))
    results = _play(cfg, run_dir, resume=resume, retry_errors=retry_errors, force=force,
                    quiet=quiet)  # fmt: skip
    console.print(summary(results, cfg, run_dir), highlight=False, soft_wrap=True)
    if any(r.status == "error" for r in results):
        raise typer.Exit(1)


def _config(
    config: Path,
    overrides: list[str],
    flags: Shorthands,
    library: Path | None,
    *,
    plan_reflexes: bool,
) -> RunConfig:
    """The run config: the file, its ``--set`` overrides and the shorthand flags."""
    if library is not None:
        overrides = [*overrides, f"grounder.library={json.dumps(str(library))}"]
    if plan_reflexes:
        overrides = [*overrides, "grounder.plan_reflexes=true"]
    left, updates = reconcile(overrides, flags.updates())
    cfg = load_config(config, left, updates=updates)
    if library is not None and cfg.method != "harecap":
        raise ConfigError(
            f"--library {library}: {config} is a {cfg.method} config; a rule library is used by "
            "HaReCAP configs (method: harecap, e.g. configs/harecap-*.yaml)"
        )
    return cfg


def _play(
    cfg: RunConfig, run_dir: RunDir, *, resume: bool, retry_errors: bool, force: bool, quiet: bool
) -> list[EpisodeResult]:
    """Play the run with its progress display; Ctrl-C exits 130 and keeps what finished."""
    err_console.print(
        f"run directory: {run_dir.root}", markup=False, highlight=False, soft_wrap=True
    )
    progress: RichProgress | ResumeNote = (
        ResumeNote() if quiet else RichProgress(label=cfg.display_label)
    )
    try:
        return run_suite(
            cfg, run_dir, resume=resume, retry_errors=retry_errors, force=force, progress=progress
        )
    except KeyboardInterrupt:
        progress.close()
        err_console.print(
            f"[yellow]interrupted[/]: finished episodes are kept in {escape(str(run_dir.root))}; "
            "rerun the "
            "same command to resume",
            highlight=False,
            soft_wrap=True,
        )
        sys.stderr.flush()
        os._exit(130)  # do not wait for the episodes still running: a resume redoes them
    except HarecapError:
        progress.close()
        raise


@dataclass(frozen=True)
class Shorthands:
    """The shorthand flags of ``run`` and ``experiment``, and the config updates they stand for.

    ``model="sim"`` replaces the config's model section by the simulated LLM (whatever server
    it named); ``sim_seed`` and ``sim_profile`` set its seed and profile, and without
    ``model="sim"`` they apply to a config whose model already is ``kind: sim``.

    >>> Shorthands(limit=3, base_url="http://localhost:8000/v1", no_cache=True).updates()
    {'suite': {'limit': 3}, 'model': {'cache': False, 'base_url': 'http://localhost:8000/v1'}}
    >>> sim = Shorthands(model="sim", sim_seed=3).updates()["model"]
    >>> sim.kind, sim.seed, sim.profile
    ('sim', 3, 'default')
    """

    workers: int | None = None
    executor: str | None = None
    ray_address: str | None = None
    limit: int | None = None
    tasks: list[str] | None = None
    shard: str | None = None
    no_cache: bool = False
    base_url: str | None = None
    model: str | None = None
    sim_seed: int | None = None
    sim_profile: str | None = None
    data_dir: Path | None = None

    def updates(self) -> dict[str, Any]:
        """The nested config updates (``{"suite": {"limit": 3}, ...}``).

        Raises:
            ConfigError: A simulated-LLM flag with a server model, or a server flag with
                ``--model sim``.
        """
        if self.model == "sim":
            if self.base_url is not None or self.no_cache:
                raise ConfigError(
                    "--base-url and --no-cache are for a model server, not --model sim"
                )
            plain = replace(self, model=None, sim_seed=None, sim_profile=None)
            return {**plain.updates(), "model": sim_model(self.sim_seed, self.sim_profile)}
        if self.model is not None and (self.sim_seed is not None or self.sim_profile is not None):
            raise ConfigError(
                f"--sim-seed and --sim-profile set the simulated LLM; --model {self.model} is a "
                "server model: add --model sim to play the simulated LLM"
            )
        updates: dict[str, Any] = {}
        for key, flag in FLAG_KEYS.items():
            value = self._value(flag.removeprefix("--").replace("-", "_"))
            if value is not None:
                section, _, leaf = key.rpartition(".")
                (updates.setdefault(section, {}) if section else updates)[leaf] = value
        return updates

    def _value(self, field: str) -> Any:
        """What the flag of ``field`` sets its key to; ``None``: the flag was not given."""
        value = getattr(self, field)
        if field == "no_cache":
            return False if value else None
        if field == "data_dir" and value is not None:
            return str(value.resolve())
        return value


def sim_model(seed: int | None, profile: str | None) -> SimConfig:
    """The simulated LLM that ``--model sim`` stands for.

    Raises:
        ConfigError: ``profile`` is not one of the simulated LLM's profiles.
    """
    if profile is not None and profile not in PROFILE_NAMES:
        raise ConfigError(
            f"--sim-profile {profile!r} is not a profile; choose one of {', '.join(PROFILE_NAMES)}"
        )
    return SimConfig.model_validate(
        {"seed": 0 if seed is None else seed, "profile": profile or "default"}
    )


def default_run_dir(config_path: Path, cfg: RunConfig) -> Path:
    """``runs/<config name>-<config hash>[-shard<i>of<n>]``: the same command, the same folder.

    The hash leaves out task selection, so ``--limit 10`` and a later full run share a folder;
    shards get their own folders so they can be merged by ``harecap report``.
    """
    name = f"{config_path.stem}-{config_hash(cfg)[:8]}"
    if cfg.suite.shard:
        index, count = cfg.suite.shard.split("/")
        name += f"-shard{index}of{count}"
    return DEFAULT_ROOT / name


def summary(results: list[EpisodeResult], cfg: RunConfig, run_dir: RunDir) -> str:
    """A few lines on what the run did."""
    finished = [r for r in results if r.finished]
    errors = sum(r.status == "error" for r in finished)
    not_run = len(results) - len(finished)
    totals = RunTotals(
        total=len(results),
        finished=len(finished),
        successes=sum(r.success for r in finished),
        errors=errors,
        not_run=not_run,
    )
    tokens = sum(r.total_tokens for r in finished)
    calls = sum(r.n_calls for r in finished)
    lines = [
        f"[bold]{escape(cfg.display_label)}[/] on {cfg.suite.name}: {counts_line(totals)}"
        + (f" ({not_run} not run: run cap reached)" if not_run else ""),
        f"{calls:,} model calls, {tokens:,} tokens",
        *fidelity_notes(results, run_dir),
    ]
    facts = run_facts(run_dir, finished)
    if cfg.model.kind == "sim" or facts.simulated:
        lines.append("[yellow]SIMULATED MODEL[/]: these are not a language model's results")
    if cfg.grounder.library is not None:
        fires = sum(r.n_rule_fires for r in finished)
        shortcuts = sum(r.n_shortcuts for r in finished)
        lines.append(escape(abstention_line(fires, shortcuts, facts.abstentions)))
    if cfg.grounder.plan_reflexes:
        reused = sum(r.n_plan_reflexes for r in finished)
        lines.append(escape(plan_line(reused, facts.plan_abstentions)))
    if errors:
        lines.append(
            f"[red]{errors} episodes raised[/]: see their 'error' in "
            f"{escape(str(run_dir.results_path))}; "
            "--retry-errors plays them again"
        )
    lines.append(f"report: harecap report {escape(str(run_dir.root))}")
    return "\n".join(lines)


class ResumeNote(NoProgress):
    """No progress bar (``--quiet``): only the line saying what a resumed run found."""

    def start(self, totals: RunTotals) -> None:
        if (line := resume_line(totals)) is not None:
            err_console.print(line, markup=False, highlight=False, soft_wrap=True)

    def close(self) -> None:
        """Nothing to stop."""


class RichProgress:
    """A rich progress bar: done, solved, errored and left episodes, calls and tokens so far."""

    def __init__(self, *, label: str) -> None:
        self._bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.fields[counts]}"),
            TextColumn("· {task.fields[calls]} calls"),
            TextColumn("· {task.fields[tokens]} tokens"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            # Written to a log or a pipe, the final line is not cut at 80 columns.
            console=err_console if err_console.is_terminal else Console(stderr=True, width=200),
        )
        self._task = self._bar.add_task(
            escape(label), total=None, start=False, counts="", calls="0", tokens="0"
        )

    def start(self, totals: RunTotals) -> None:
        ResumeNote().start(totals)
        self._bar.start()
        self._bar.start_task(self._task)
        self.update(totals)

    def update(self, totals: RunTotals) -> None:
        self._bar.update(
            self._task,
            total=totals.total,
            completed=totals.finished + totals.not_run,
            counts=escape(counts_line(totals)),
            calls=f"{totals.calls:,}",
            tokens=f"{totals.tokens:,}",
        )

    def stop(self, totals: RunTotals) -> None:
        self.update(totals)
        self.close()

    def close(self) -> None:
        """Stop redrawing (safe to call twice)."""
        self._bar.stop()
