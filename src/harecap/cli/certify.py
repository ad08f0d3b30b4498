"""`harecap rules calibrate` and `harecap rules risk`: certified reflexes.

``calibrate`` stores each rule's agreement with the model in the library; ``risk`` traces the
risk-coverage curve of a calibrated library on other runs over a sweep of ``max_error``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from harecap.cli.common import echo_text
from harecap.cli.rules import Margin, MinSupport, OrderAware, app
from harecap.files import write_atomic
from harecap.rules import load_library
from harecap.rules.calibrate import DEFAULT_SWEEP, calibrate, risk_coverage
from harecap.rules.certify import CERTIFY_POOLS
from harecap.rules.settings import Certification, GroundingSettings
from harecap.stats import RiskPoint
from harecap.trajectory import read_episodes

Runs = Annotated[
    list[Path], typer.Argument(help="Run directories or episode files.", metavar="RUN_DIR")
]


@app.command("calibrate")
def calibrate_command(
    library_file: Annotated[Path, typer.Argument(help="Library file.", metavar="LIBRARY")],
    runs: Runs,
    out: Annotated[Path, typer.Option("-o", "--out", help="Calibrated library to write.")],
    min_support: MinSupport = 2,
    margin: Margin = 1.0,
    order_aware: OrderAware = False,
) -> None:
    """Count, per rule, how often it would have fired on RUNS and agreed with the model.

    Replays every strict leaf grounding call (a shadow check at rate 1, for
    free on a ReCAP run) and adds the shadow_check events of HaReCAP runs
    played with shadow_rate > 0. Use runs the library was not learned from.
    The counts replace earlier ones; grounder.certify reads them.

    Example: harecap rules calibrate rules/sync.json runs/recap-calib -o rules/sync-cal.json
    """
    library = load_library(library_file)
    calibrated = calibrate(
        library,
        read_episodes(runs),
        settings=GroundingSettings(min_support=min_support, margin=margin, order_aware=order_aware),
    )
    calibrated.save(out)
    rules = [r for r in calibrated if r.checks]
    checks = sum(r.checks for r in rules)
    agree = sum(r.agree for r in rules)
    echo_text(
        f"{len(rules)} of {len(calibrated)} rules calibrated: {checks} checks, {agree} agreed "
        f"-> {out}"
    )


MaxErrors = Annotated[
    list[float] | None,
    typer.Option("--max-error", help="Sweep value (repeatable; default 0.001 ... 1)."),
]
Confidence = Annotated[
    float, typer.Option(help="Confidence of the Clopper-Pearson bound.", min=0.5, max=0.9999)
]
Pool = Annotated[
    str,
    typer.Option(
        help="Whose counts bound a rule: rule (its own), action_key (every rule writing "
        "its action template) or library (all); a pooled bound holds for the pool's "
        "firings as a whole."
    ),
]
CurveJson = Annotated[Path | None, typer.Option("--json", help="Also write the curve as JSON.")]


@app.command("risk")
def risk_command(
    library_file: Annotated[
        Path, typer.Argument(help="Calibrated library file.", metavar="LIBRARY")
    ],
    runs: Runs,
    max_error: MaxErrors = None,
    confidence: Confidence = 0.95,
    min_support: MinSupport = 2,
    margin: Margin = 1.0,
    order_aware: OrderAware = False,
    pool: Pool = "rule",
    json_out: CurveJson = None,
) -> None:
    """The risk-coverage curve: coverage and measured disagreement per max_error.

    Replays RUNS (not the calibration runs) with grounder.certify at each
    max_error of the sweep. Coverage = fired / strict leaf grounding calls;
    disagreement = fired rules that did not choose the model's action.

    Example: harecap rules risk rules/sync-cal.json runs/recap-test --max-error 0.01
    """
    if pool not in CERTIFY_POOLS:
        raise typer.BadParameter(
            f"{pool!r}: choose one of {', '.join(CERTIFY_POOLS)}", param_hint="--pool"
        )
    certify = Certification(max_error=1.0, confidence=confidence, pool=pool)
    settings = GroundingSettings(
        min_support=min_support, margin=margin, order_aware=order_aware, certify=certify
    )
    points = risk_coverage(
        load_library(library_file),
        read_episodes(runs),
        max_errors=tuple(max_error or DEFAULT_SWEEP),
        settings=settings,
    )
    echo_text("\n".join(risk_lines(points, confidence, pool)))
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(json_out, json.dumps(_curve_data(points), indent=2) + "\n")


def _curve_data(points: list[RiskPoint]) -> list[dict[str, float | int | None]]:
    """The curve's points as JSON objects, in sweep order."""
    fields = ("max_error", "leaf_calls", "fired", "agree", "certified_rules", "coverage",
              "disagreement")  # fmt: skip
    return [{name: getattr(p, name) for name in fields} for p in points]


def risk_lines(points: list[RiskPoint], confidence: float, pool: str = "rule") -> list[str]:
    """The curve as a Markdown table."""
    pooled = "" if pool == "rule" else f", counts pooled by {pool}"
    lines = [
        f"Risk-coverage (Clopper-Pearson upper bound at {confidence:g} confidence{pooled})",
        "",
        "| max_error | certified rules | leaf calls | fired | coverage | measured disagreement |",
        "| ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for p in points:
        coverage = "n/a" if p.coverage is None else f"{p.coverage:.1%}"
        risk = "n/a" if p.disagreement is None else f"{p.disagreement:.2%}"
        lines.append(
            f"| {p.max_error:g} | {p.certified_rules} | {p.leaf_calls} | {p.fired} | {coverage} "
            f"| {risk} |"
        )
    return lines
