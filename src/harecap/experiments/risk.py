"""Risk-coverage curves of the HaReCAP runs of a report (certified reflexes, beyond the paper).

A HaReCAP run is swept when its library (``settings.grounder.library`` of its episodes) carries
calibration counts or the run was played with ``grounder.certify``: the library is replayed with
``certify`` at each ``max_error`` of the sweep (:func:`harecap.rules.calibrate.risk_coverage`,
with the run's confidence and pool, default 0.95 and ``rule``) on the ReCAP baseline's episodes
of the same suite, model and tasks. The run's own shadow checks are counted beside it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from harecap.errors import HarecapError
from harecap.report.risk_curve import RiskCurve
from harecap.rules import load_library
from harecap.rules.calibrate import DEFAULT_SWEEP, risk_coverage, shadow_tally
from harecap.rules.certify import CERTIFY_POOLS, CertifyPool
from harecap.rules.settings import Certification, GroundingSettings
from harecap.trajectory import Episode

REPORT_SWEEP: tuple[float, ...] = DEFAULT_SWEEP
"""The ``max_error`` values of the report's sweep."""


def risk_curves(
    episodes: Sequence[Episode], *, max_errors: Sequence[float] = REPORT_SWEEP
) -> tuple[list[RiskCurve], list[str]]:
    """The curve of every calibrated or certified HaReCAP run, and notes on runs left out.

    Runs are told apart by suite, model and label; the baseline is the ``recap`` method's
    finished episodes of the same suite and model.
    """
    runs: dict[tuple[str, str, str], list[Episode]] = {}
    for e in episodes:
        recorded = e.start.settings.get("grounder") or {}
        if e.start.method == "harecap" and recorded.get("library"):
            label = str(e.start.settings.get("label") or e.start.method)
            runs.setdefault((e.start.suite, e.start.model, label), []).append(e)
    curves: list[RiskCurve] = []
    notes: list[str] = []
    for (suite, model, label), played in runs.items():
        curve = _curve(label, suite, model, played, episodes, max_errors)
        if isinstance(curve, str):
            notes.append(curve)
        elif curve is not None:
            curves.append(curve)
    return curves, notes


def _curve(
    label: str,
    suite: str,
    model: str,
    played: Sequence[Episode],
    episodes: Sequence[Episode],
    max_errors: Sequence[float],
) -> RiskCurve | str | None:
    """One run's curve, a note on why it has none, or ``None``: neither calibrated nor certified."""
    grounder: dict[str, Any] = played[0].start.settings["grounder"]
    path = Path(str(grounder["library"]))
    try:
        library = load_library(path)
    except HarecapError as e:
        return f"'{label}' on {suite}: no risk-coverage curve ({e})"
    certify = grounder.get("certify") or {}
    if not certify and not any(r.checks for r in library):
        return None
    tasks = {e.start.task_id for e in played}
    baseline = [
        e
        for e in episodes
        if e.start.method == "recap"
        and e.start.suite == suite
        and e.start.model == model
        and e.finished
        and e.start.task_id in tasks
    ]
    if not baseline:
        return f"'{label}' on {suite}: no risk-coverage curve, no ReCAP baseline runs"
    confidence = float(certify.get("confidence", 0.95))
    pool: CertifyPool = next((p for p in CERTIFY_POOLS if p == certify.get("pool", "rule")), "rule")
    points = risk_coverage(
        library,
        baseline,
        max_errors=max_errors,
        settings=GroundingSettings(
            min_support=int(grounder.get("min_support", 2)),
            margin=float(grounder.get("margin", 1.0)),
            order_aware=bool(grounder.get("order_aware", False)),
            certify=Certification(max_error=1.0, confidence=confidence, pool=pool),
        ),
    )
    tally = shadow_tally(played)
    return RiskCurve(
        label=label,
        suite=suite,
        library=str(path),
        confidence=confidence,
        pool=pool,
        episodes=len(baseline),
        points=tuple(points),
        live=tally if tally.checks else None,
        max_error=float(certify["max_error"]) if "max_error" in certify else None,
    )
