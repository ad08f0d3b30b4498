"""A risk-coverage curve as the report reads it (:func:`harecap.experiments.risk.risk_curves`).

The report reads trajectories, never a library, so the curves are computed outside it and handed
in (:func:`harecap.report.risk_table.with_risk`).
"""

from __future__ import annotations

from dataclasses import dataclass

from harecap.stats import RiskPoint, ShadowTally


@dataclass(frozen=True, slots=True, kw_only=True)
class RiskCurve:
    """The sweep of one HaReCAP run (label and suite) replayed on its baseline's calls."""

    label: str
    suite: str
    library: str
    confidence: float
    pool: str
    """Whose counts bound a rule: ``rule``, ``action_key`` or ``library``."""
    episodes: int
    """Baseline episodes replayed."""
    points: tuple[RiskPoint, ...]
    live: ShadowTally | None = None
    """The run's own shadow checks (``None`` when it made none)."""
    max_error: float | None = None
    """The run's own ``certify.max_error`` (``None``: played without certify)."""
