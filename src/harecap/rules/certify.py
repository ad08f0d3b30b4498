"""Certified reflexes: fire a rule only when its disagreement with the model is bounded.

A calibration (``harecap rules calibrate``) replays a library on runs the model played (a
counterfactual shadow mode: on every strict leaf grounding call, would the rule have fired, and
would it have chosen the model's action?) and stores per rule the number of such *checks* and of
*agreements* in the library. With ``certify: {max_error, confidence}``, the grounder keeps only
rules whose one-sided Clopper-Pearson upper confidence bound on the disagreement rate is at most
``max_error``; an uncalibrated rule (no checks) has bound 1 and never fires.

The bound is exact (no normal approximation) and computed here without scipy: the upper limit
``p`` solves ``P(X <= k | n, p) = 1 - confidence`` for ``X ~ Binomial(n, p)``, ``k``
disagreements in ``n`` checks, which is the ``confidence`` quantile of ``Beta(k + 1, n - k)``.

**Pooled bounds** (``pool``, its own setting; the per-rule bound is the default). A 1 % bound at
95 % needs 299 agreeing checks and no disagreement, more than most rules ever get. With
``pool="action_key"`` the counts of all rules that write the same action template (``move # from
# to #``: "go to #", "head to #", ...) are summed, and each of them is judged by the bound of the
sum; ``pool="library"`` sums every rule. A pooled bound bounds the disagreement rate of the
pool's firings *as a whole*, weighted as the calibration saw them, not each member's: a rare
member may be worse than the bound, and the guarantee holds for the pool's mix of firings
(exchangeable calibration and test calls). A rule with no checks of its own never fires, pooled
or not, since the calibration never saw it.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from typing import Literal

from harecap.rules.library import Rule

CertifyPool = Literal["rule", "action_key", "library"]
"""Whose calibration counts bound a rule: its own (default), its action template's, or all."""

CERTIFY_POOLS: tuple[CertifyPool, ...] = ("rule", "action_key", "library")


def binomial_cdf(k: int, n: int, p: float) -> float:
    """``P(X <= k)`` for ``X ~ Binomial(n, p)``, summed in log space.

    >>> round(binomial_cdf(1, 4, 0.5), 6)
    0.3125
    """
    if k < 0:
        return 0.0
    if k >= n or p <= 0.0:
        return 1.0
    if p >= 1.0:
        return 0.0
    return _cdf(_log_choose(k, n), n, p)


def _log_choose(k: int, n: int) -> list[float]:
    """``log C(n, i)`` for ``i = 0..k``."""
    top = math.lgamma(n + 1)
    return [top - math.lgamma(i + 1) - math.lgamma(n - i + 1) for i in range(k + 1)]


def _cdf(log_choose: list[float], n: int, p: float) -> float:
    log_p, log_q = math.log(p), math.log1p(-p)
    terms = [c + i * log_p + (n - i) * log_q for i, c in enumerate(log_choose)]
    top = max(terms)
    return min(1.0, math.exp(top) * math.fsum(math.exp(t - top) for t in terms))


def clopper_pearson_upper(disagree: int, checks: int, confidence: float = 0.95) -> float:
    """One-sided upper confidence bound on a rate from ``disagree`` events in ``checks`` trials.

    With no disagreement the bound has the closed form ``1 - (1 - confidence) ** (1 / checks)``
    (about ``3 / checks`` at 95 %, the "rule of three").

    >>> round(clopper_pearson_upper(0, 300), 5)
    0.00994
    >>> round(clopper_pearson_upper(1, 100), 5)
    0.04656
    >>> clopper_pearson_upper(0, 0), clopper_pearson_upper(5, 5)
    (1.0, 1.0)

    Raises:
        ValueError: counts out of range or ``confidence`` not in (0, 1).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if checks < 0 or not 0 <= disagree <= checks:
        raise ValueError(f"need 0 <= disagree <= checks, got {disagree} of {checks}")
    if checks == 0 or disagree == checks:
        return 1.0
    alpha = 1.0 - confidence
    if disagree == 0:
        return -math.expm1(math.log(alpha) / checks)
    log_choose = _log_choose(disagree, checks)
    lo, hi = disagree / checks, 1.0  # the CDF falls from >= alpha to 0 on this interval
    for _ in range(100):
        mid = (lo + hi) / 2
        if _cdf(log_choose, checks, mid) > alpha:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    return hi


def certified(agree: int, checks: int, *, max_error: float, confidence: float) -> bool:
    """True when the upper bound on a rule's disagreement rate is at most ``max_error``.

    >>> certified(300, 300, max_error=0.01, confidence=0.95)
    True
    >>> certified(299, 300, max_error=0.01, confidence=0.95)
    False
    """
    return clopper_pearson_upper(checks - agree, checks, confidence) <= max_error


def pool_key(rule: Rule, pool: CertifyPool) -> str:
    """The pool a rule's counts go to.

    Raises:
        ValueError: an unknown pool.
    """
    if pool == "rule":
        return f"rule\0{rule.id}"
    if pool == "action_key":
        return f"action\0{rule.action_key}"
    if pool == "library":
        return "library"
    raise ValueError(f"unknown certify pool {pool!r}; choose {', '.join(CERTIFY_POOLS)}")


def error_bounds(
    rules: Iterable[Rule], *, confidence: float, pool: CertifyPool = "rule"
) -> dict[str, float]:
    """Rule id -> the upper bound on its disagreement rate that ``certify`` compares.

    A rule without checks of its own gets 1 (never fires), whatever its pool.

    >>> def rule(task: str, n: int) -> Rule:
    ...     return Rule(task_key=task, action_key="move # to #", support=2, checks=n, agree=n)
    >>> rules = [rule("go to #", 200), rule("head to #", 200), rule("walk to #", 0)]
    >>> [round(b, 4) for b in error_bounds(rules, confidence=0.95).values()]
    [0.0149, 0.0149, 1.0]
    >>> [round(b, 4) for b in error_bounds(rules, confidence=0.95, pool="action_key").values()]
    [0.0075, 0.0075, 1.0]
    """
    rules = list(rules)
    checks: Counter[str] = Counter()
    agree: Counter[str] = Counter()
    for rule in rules:
        key = pool_key(rule, pool)
        checks[key] += rule.checks
        agree[key] += rule.agree
    bounds: dict[str, float] = {}
    for rule in rules:
        key = pool_key(rule, pool)
        bounds[rule.id] = (
            clopper_pearson_upper(checks[key] - agree[key], checks[key], confidence)
            if rule.checks
            else 1.0
        )
    return bounds
