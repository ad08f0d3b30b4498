"""What the report reads of a risk-coverage curve (:func:`harecap.experiments.risk.risk_curves`).

Structural types only: the report reads trajectories, never a library, so the curves are
computed outside it and handed in (:func:`harecap.report.risk_table.with_risk`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol


class RiskPointView(Protocol):
    """One point: the library replayed with ``certify`` at ``max_error``."""

    @property
    def max_error(self) -> float: ...
    @property
    def certified_rules(self) -> int: ...
    @property
    def leaf_calls(self) -> int: ...
    @property
    def fired(self) -> int: ...
    @property
    def agree(self) -> int: ...
    @property
    def coverage(self) -> float | None: ...
    @property
    def disagreement(self) -> float | None: ...
    @property
    def disagreement_ci(self) -> tuple[float, float] | None: ...


class ShadowView(Protocol):
    """A run's own shadow checks: all, those with a verdict (a valid model reply), agreements."""

    @property
    def checks(self) -> int: ...
    @property
    def verdicts(self) -> int: ...
    @property
    def agree(self) -> int: ...


class RiskCurveView(Protocol):
    """The sweep of one HaReCAP run (label and suite) replayed on its baseline's calls."""

    @property
    def label(self) -> str: ...
    @property
    def suite(self) -> str: ...
    @property
    def pool(self) -> str: ...
    @property
    def confidence(self) -> float: ...
    @property
    def points(self) -> Sequence[RiskPointView]: ...
    @property
    def live(self) -> ShadowView | None: ...
    @property
    def max_error(self) -> float | None:
        """The run's own ``certify.max_error`` (``None``: played without certify)."""
