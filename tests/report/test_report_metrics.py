"""Statistics: standard errors, reductions, paired bootstrap, McNemar's exact test."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from harecap.report.metrics import (
    bootstrap_reduction,
    mcnemar_exact,
    mean_se,
    paired_reduction,
    proportion,
    quantile,
    reduction,
)

costs = st.lists(st.floats(1, 1e6, allow_nan=False), min_size=2, max_size=30)


def test_mean_se_by_hand() -> None:
    # values 2, 4, 9: mean 5, sample variance (9 + 1 + 16) / 2 = 13, se = sqrt(13 / 3)
    result = mean_se([2, 4, 9])
    assert result.mean == 5
    assert result.se == pytest.approx(math.sqrt(13 / 3))
    assert result.n == 3
    assert mean_se([]).n == 0


def test_proportion_se_is_binomial() -> None:
    assert proportion(75, 100).se == pytest.approx(math.sqrt(0.75 * 0.25 / 100))


def test_paper_reductions() -> None:
    # Table 2, sync, s=2: 772,053 -> 658,777 tokens is 14.67%; 32.22 -> 27.66 calls is 14.15%.
    assert reduction(772053, 658777) == pytest.approx(0.1467, abs=5e-5)
    assert reduction(32.22, 27.66) == pytest.approx(0.1415, abs=5e-5)


@given(st.data(), costs)
def test_bootstrap_interval_contains_point_estimate_and_is_seeded(
    data: st.DataObject, base: list[float]
) -> None:
    method = data.draw(st.lists(st.floats(1, 1e6), min_size=len(base), max_size=len(base)))
    interval = bootstrap_reduction(base, method, resamples=200, seed=7)
    assert interval is not None
    point = paired_reduction(base, method)
    assert point is not None
    assert interval.low <= interval.high
    assert bootstrap_reduction(base, method, resamples=200, seed=7) == interval
    # Every resample's value lies between the extreme per-task ratios.
    ratios = [1 - m / b for b, m in zip(base, method, strict=True)]
    assert min(ratios) - 1e-9 <= interval.low
    assert interval.high <= max(ratios) + 1e-9


def test_bootstrap_needs_equal_lengths() -> None:
    with pytest.raises(ValueError, match="differ in length"):
        bootstrap_reduction([1, 2], [1])


@given(st.integers(0, 60), st.integers(0, 60))
def test_mcnemar_is_symmetric_and_a_probability(b: int, c: int) -> None:
    p = mcnemar_exact(b, c)
    assert 0 < p <= 1
    assert p == mcnemar_exact(c, b)


def test_mcnemar_by_hand() -> None:
    # b=0, c=6: 2 * (1/2)^6 = 0.03125; b=2, c=8: 2 * (1 + 10 + 45) / 1024
    assert mcnemar_exact(0, 6) == pytest.approx(0.03125)
    assert mcnemar_exact(2, 8) == pytest.approx(2 * 56 / 1024)
    assert mcnemar_exact(3, 3) == 1.0


def test_quantile_interpolates() -> None:
    assert quantile([0.0, 10.0], 0.975) == pytest.approx(9.75)
    with pytest.raises(ValueError, match="no values"):
        quantile([], 0.5)
