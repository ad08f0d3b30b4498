"""Statistics for reports: pure functions over plain numbers.

Means carry a standard error; a reduction is ``1 - mean(method) / mean(baseline)`` (the paper's
"↓x%"); paired bootstrap intervals resample tasks, so each resample keeps a task's two runs
together; McNemar's exact test compares success on the same tasks.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class MeanSE:
    """A mean with its standard error and the number of values behind it."""

    mean: float
    se: float
    n: int


@dataclass(frozen=True, slots=True)
class Interval:
    """A confidence interval ``[low, high]``."""

    low: float
    high: float


def mean(values: Sequence[float]) -> float:
    """The arithmetic mean (0 for no values).

    >>> mean([1, 2, 6])
    3.0
    """
    return sum(values) / len(values) if values else 0.0


def standard_error(values: Sequence[float]) -> float:
    """Standard error of the mean: sample standard deviation (n - 1) over sqrt(n).

    0 for fewer than two values.

    >>> round(standard_error([1, 2, 3, 4]), 4)
    0.6455
    """
    n = len(values)
    if n < 2:
        return 0.0
    m = mean(values)
    variance = sum((v - m) ** 2 for v in values) / (n - 1)
    return math.sqrt(variance / n)


def mean_se(values: Sequence[float]) -> MeanSE:
    """Mean, standard error and count.

    >>> mean_se([2, 4])
    MeanSE(mean=3.0, se=1.0, n=2)
    """
    return MeanSE(mean(values), standard_error(values), len(values))


def proportion(successes: int, n: int) -> MeanSE:
    """A success rate with its binomial standard error ``sqrt(p (1 - p) / n)``.

    >>> proportion(3, 4)
    MeanSE(mean=0.75, se=0.21650635094610965, n=4)
    >>> proportion(0, 0)
    MeanSE(mean=0.0, se=0.0, n=0)
    """
    if n == 0:
        return MeanSE(0.0, 0.0, 0)
    p = successes / n
    return MeanSE(p, math.sqrt(p * (1 - p) / n), n)


def reduction(baseline: float, method: float) -> float | None:
    """Relative reduction ``1 - method / baseline``; ``None`` when the baseline is 0.

    Positive means the method costs less (the paper's 753,455 -> 703,732 tokens is 6.60%).

    >>> round(reduction(753455, 703732), 4)
    0.066
    >>> reduction(0, 5) is None
    True
    """
    if baseline == 0:
        return None
    return 1 - method / baseline


def paired_reduction(baseline: Sequence[float], method: Sequence[float]) -> float | None:
    """Reduction of the mean over pairs ``(baseline[i], method[i])`` of the same task.

    >>> paired_reduction([10, 30], [5, 15])
    0.5
    """
    _check_paired(baseline, method)
    return reduction(sum(baseline), sum(method))


def bootstrap_reduction(
    baseline: Sequence[float],
    method: Sequence[float],
    *,
    resamples: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> Interval | None:
    """Percentile bootstrap interval of :func:`paired_reduction`, resampling pairs.

    Deterministic for a given ``seed``; ``None`` for fewer than two pairs, and resamples whose
    baseline sums to 0 are skipped.

    >>> iv = bootstrap_reduction([10, 12, 11, 9], [5, 6, 5.5, 4.5], seed=1)
    >>> round(iv.low, 3), round(iv.high, 3)
    (0.5, 0.5)
    >>> bootstrap_reduction([1], [1]) is None
    True
    """
    _check_paired(baseline, method)
    n = len(baseline)
    if n < 2:
        return None
    rng = random.Random(seed)
    values: list[float] = []
    for _ in range(resamples):
        picks = [rng.randrange(n) for _ in range(n)]
        value = reduction(sum(baseline[i] for i in picks), sum(method[i] for i in picks))
        if value is not None:
            values.append(value)
    if not values:
        return None
    values.sort()
    tail = (1 - level) / 2
    return Interval(quantile(values, tail), quantile(values, 1 - tail))


def quantile(sorted_values: Sequence[float], q: float) -> float:
    """The ``q`` quantile of sorted values, with linear interpolation between order statistics.

    >>> quantile([1, 2, 3, 4, 5], 0.5), quantile([1, 2], 0.25)
    (3.0, 1.25)
    """
    if not sorted_values:
        raise ValueError("quantile of no values")
    position = q * (len(sorted_values) - 1)
    low = math.floor(position)
    high = min(low + 1, len(sorted_values) - 1)
    fraction = position - low
    if fraction == 0:
        return float(sorted_values[low])
    return float(sorted_values[low] + (sorted_values[high] - sorted_values[low]) * fraction)


def mcnemar_exact(only_baseline: int, only_method: int) -> float:
    """Two-sided exact McNemar p-value from the discordant pairs.

    ``only_baseline``: tasks the baseline solved and the method did not; ``only_method``: the
    reverse. Under the null each discordant pair goes either way with probability 1/2, so the
    p-value is ``min(1, 2 P(X <= min(b, c)))`` for ``X ~ Binomial(b + c, 1/2)``.

    >>> mcnemar_exact(0, 0)
    1.0
    >>> round(mcnemar_exact(1, 9), 4)
    0.0215
    """
    n = only_baseline + only_method
    if n == 0:
        return 1.0
    k = min(only_baseline, only_method)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / (1 << n)
    return min(1.0, 2 * tail)


def _check_paired(baseline: Sequence[float], method: Sequence[float]) -> None:
    if len(baseline) != len(method):
        raise ValueError(f"paired samples differ in length: {len(baseline)} vs {len(method)}")
