"""The report's risk-coverage table: certified reflexes over a sweep of ``max_error``.

For a HaReCAP run whose library carries calibration counts (``harecap rules calibrate``) or that
was played with ``grounder.certify``, its library is replayed with ``certify`` at each
``max_error`` of a sweep on the baseline's leaf grounding calls of the same tasks
(:func:`harecap.experiments.risk.risk_curves` computes the points; the report only reads
trajectories).
*Coverage* is fired / leaf grounding calls; *measured disagreement* is the share of firings that
did not choose the model's action, with a 95% Wilson interval. The live figures of the run itself
(its shadow checks, when played with ``shadow_rate > 0``) go in the table's notes.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from harecap.report.document import SIMULATED_BANNER, Report
from harecap.report.metrics import Interval
from harecap.report.risk_curve import RiskCurve
from harecap.report.tables import Cell, Column, Table, ints, texts


def risk_table(curves: Sequence[RiskCurve]) -> Table:
    """One row per (curve, ``max_error``)."""
    rows: list[tuple[Cell, ...]] = []
    notes = [
        "Each HaReCAP run's library replayed with certify at each max_error on the baseline's "
        "strict leaf grounding calls of the same tasks. Coverage: fired / leaf calls. Measured "
        "disagreement: firings that did not choose the model's action (95% Wilson CI). "
        "Pool: whose calibration counts bound a rule (rule: its own; action_key or library: "
        "summed, a bound for the pool's firings as a whole).",
    ]
    for c in curves:
        for p in c.points:
            ci = p.disagreement_ci
            rows.append(
                (c.label, c.suite, c.pool, p.max_error, p.certified_rules, p.leaf_calls, p.fired,
                 p.coverage, p.disagreement, None if ci is None else Interval(*ci))
            )  # fmt: skip
        if c.live is not None:
            live = c.live
            rate = "n/a" if live.disagreement is None else f"{live.disagreement:.2%}"
            notes.append(
                f"'{c.label}' on {c.suite}, live shadow checks: {live.checks}, with a verdict "
                f"(the model's reply a valid action) {live.verdicts}, agreed {live.agree}: "
                f"measured disagreement {rate}."
            )
    return Table(
        key="risk_coverage",
        title="Certified reflexes: risk-coverage over max_error",
        columns=(
            *texts("Run", "Suite", "Pool", "max_error"),
            *ints("Certified rules", "Leaf calls", "Fired"),
            Column("Coverage", "pct"),
            Column("Measured disagreement", "pct"),
            Column("Disagreement 95% CI", "pct"),
        ),
        rows=tuple(rows),
        notes=tuple(notes),
    )


def with_risk(report: Report, curves: Sequence[RiskCurve], notes: Sequence[str] = ()) -> Report:
    """``report`` with the risk-coverage table, its curves and ``notes`` (on runs left out)."""
    report = dataclasses.replace(report, notes=(*report.notes, *notes))
    if not curves:
        return report
    table = risk_table(curves)
    if report.simulated:
        table = table.with_note(SIMULATED_BANNER)
    return dataclasses.replace(report, tables=(*report.tables, table), risk=tuple(curves))
