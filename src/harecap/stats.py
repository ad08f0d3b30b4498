"""Ratios and binomial intervals, shared by the rules and the report (pure math).

Also the counts of a library's replay (:class:`Firings`, :class:`RiskPoint`, :class:`ShadowTally`):
the rules and experiments compute them (:mod:`harecap.rules.calibrate`), the report shows them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Z95 = 1.959963984540054
"""The two-sided 95 % quantile of the standard normal."""


def ratio(part: float, whole: float) -> float | None:
    """``part / whole``, or ``None`` when ``whole`` is 0.

    >>> ratio(1, 4), ratio(1, 0)
    (0.25, None)
    """
    return part / whole if whole else None


def wilson_interval(successes: int, trials: int, *, z: float = Z95) -> tuple[float, float] | None:
    """The Wilson score interval of a binomial proportion (95% by default); ``None`` if no trials.

    >>> [round(x, 4) for x in wilson_interval(9, 10)]
    [0.5958, 0.9821]
    >>> wilson_interval(0, 0) is None
    True
    """
    if trials <= 0:
        return None
    p = successes / trials
    denominator = 1 + z * z / trials
    center = (p + z * z / (2 * trials)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials))
    low = 0.0 if successes <= 0 else max(0.0, center - half)
    high = 1.0 if successes >= trials else min(1.0, center + half)
    return low, high


@dataclass(frozen=True, slots=True, kw_only=True)
class Firings:
    """A library replayed on strict leaf grounding calls: how often its rules fired, and agreed."""

    leaf_calls: int
    fired: int
    """Leaf calls a rule fired on."""
    agree: int
    """Firings that chose the model's action."""

    @property
    def coverage(self) -> float | None:
        return ratio(self.fired, self.leaf_calls)

    @property
    def precision(self) -> float | None:
        return ratio(self.agree, self.fired)

    @property
    def disagreement(self) -> float | None:
        return ratio(self.fired - self.agree, self.fired)


@dataclass(frozen=True, slots=True, kw_only=True)
class RiskPoint(Firings):
    """One point of the risk-coverage curve."""

    max_error: float
    certified_rules: int
    """Rules whose bound is within ``max_error`` (whether or not they fired here)."""

    @property
    def disagreement_ci(self) -> tuple[float, float] | None:
        """95% Wilson interval of the measured disagreement (``None`` when nothing fired)."""
        return wilson_interval(self.fired - self.agree, self.fired)


@dataclass(frozen=True, slots=True, kw_only=True)
class ShadowTally:
    """The live shadow checks of runs: verdicts and agreements of the rules that fired."""

    checks: int
    verdicts: int
    """Checks whose model reply was a valid action of the step."""
    agree: int
    """Verdicts where the rule chose the model's action."""

    @property
    def disagreement(self) -> float | None:
        return ratio(self.verdicts - self.agree, self.verdicts)
