"""`harecap experiment --protocol paper`: the paper's whole design from the three ReCAP presets."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rich.markup import escape

from harecap.cli.common import err_console, print_report
from harecap.cli.run import DEFAULT_ROOT, RichProgress
from harecap.config import RunConfig, config_hash, load_config
from harecap.errors import ConfigError
from harecap.experiments.protocol import PAPER_PRESETS, PAPER_SUPPORTS, library_rows, run_paper
from harecap.report.billing import Prices
from harecap.report.build import build_report, write_report
from harecap.report.library_table import with_libraries
from harecap.runs.progress import Progress

PRESETS_DIR = Path("configs")
"""Where ``--protocol paper`` looks for the ReCAP presets by default (the repository's)."""


def paper_baselines(
    presets: Path, overrides: Sequence[str], updates: Mapping[str, Any]
) -> dict[str, RunConfig]:
    """The ReCAP config of each of the paper's suites, read from the presets in ``presets``.

    Raises:
        ConfigError: ``presets`` is not a folder holding the three presets, or one is invalid.
    """
    if not presets.is_dir():
        raise ConfigError(
            f"--protocol paper takes the folder of the ReCAP presets "
            f"({', '.join(PAPER_PRESETS.values())}), not {presets}; e.g. configs/"
        )
    baselines = {}
    for name, file in PAPER_PRESETS.items():
        path = presets / file
        if not path.is_file():
            raise ConfigError(
                f"--protocol paper reads the ReCAP presets from {presets}/; {path} is missing"
            )
        baselines[name] = load_config(path, overrides, updates=updates)
    return baselines


def paper_protocol(
    presets: Path | None,
    *,
    overrides: Sequence[str],
    updates: Mapping[str, Any],
    out: Path | None,
    supports: Sequence[int] | None,
    pooled: bool,
    seed: int,
    prices: Prices | None,
    quiet: bool,
    markdown: bool = False,
) -> None:
    """Play the paper's design and print its report (the CLI's ``--protocol paper``)."""
    baselines = paper_baselines(presets or PRESETS_DIR, overrides, updates)
    digest = hashlib.sha256("".join(config_hash(c) for c in baselines.values()).encode())
    folder = out or DEFAULT_ROOT / f"paper-{digest.hexdigest()[:8]}"
    thresholds = tuple(supports or PAPER_SUPPORTS)

    def progress(label: str, run_dir: Path) -> Progress | None:
        err_console.print(
            f"[bold]{escape(label)}[/] -> {escape(str(run_dir))}", highlight=False, soft_wrap=True
        )
        return None if quiet else RichProgress(label=label)

    done = run_paper(baselines, folder, supports=thresholds, pooled=pooled, progress=progress)
    report = build_report(done.run_dirs, seed=seed, prices=prices)
    report = with_libraries(report, library_rows(done.libraries, thresholds), thresholds)
    files = write_report(report, folder / "report")
    print_report(report, folder / "report", files, markdown=markdown)
    err_console.print(
        f"report: {folder / 'report' / 'report.md'} ({len(files)} files)",
        highlight=False,
        soft_wrap=True,
    )
