"""Calibrate a library against the model and trace its risk-coverage curve.

:func:`calibrate` stores per rule how often it would have fired on the given runs' strict leaf
grounding calls (``checks``) and how often it then chose the model's action (``agree``): the
counterfactual replay of :func:`~harecap.rules.audit.audit_library`, which is shadow mode at rate
1 for free on a ReCAP run, plus the ``shadow_check`` events of HaReCAP runs played with
``shadow_rate > 0``. Counts are replaced, not added, so calibrating twice on the same runs gives
the same library.

Both sources judge a rule the same way: against a model reply that was a valid action of that
step. The replay only sees calls whose reply was executed; a shadow check whose model reply was
not one of the step's valid actions (an inexact action string, a plan instead of one action)
gives no verdict (:func:`shadow_verdicts`), since that reply would have failed, whatever the
rule chose.

:func:`risk_coverage` replays a calibrated library on *other* runs with ``certify`` at each
``max_error`` of a sweep: coverage (fired / leaf grounding calls) against the measured
disagreement of the rules that fired.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import replace

from harecap.rules.audit import audit_library
from harecap.rules.certify import error_bounds
from harecap.rules.library import RuleLibrary
from harecap.rules.settings import DEFAULT_SETTINGS, Certification, GroundingSettings
from harecap.stats import RiskPoint, ShadowTally
from harecap.trajectory import Action, Episode, ShadowCheck

DEFAULT_SWEEP: tuple[float, ...] = (0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
"""The ``max_error`` values of ``harecap rules risk`` (1.0: every rule, as without certify)."""


def calibrate(
    library: RuleLibrary,
    episodes: Iterable[Episode],
    *,
    settings: GroundingSettings = DEFAULT_SETTINGS,
) -> RuleLibrary:
    """The library with each rule's ``checks`` and ``agree`` measured on ``episodes``.

    The replay runs with ``settings`` uncertified: every rule's firings are counted.
    """
    episodes = list(episodes)
    report = audit_library(library, episodes, settings=settings.uncertified())
    checks: Counter[str] = Counter({r.rule_id: r.fired for r in report.per_rule})
    agree: Counter[str] = Counter({r.rule_id: r.agreed for r in report.per_rule})
    for episode in episodes:
        for check, valid in shadow_verdicts(episode):
            if check.rule_id is not None and valid:
                checks[check.rule_id] += 1
                agree[check.rule_id] += check.agree
    rules = [replace(r, checks=checks[r.id], agree=agree[r.id]) for r in library]
    stats = {**library.stats, "calibration_checks": sum(checks.values())}
    return RuleLibrary(rules, settings=library.settings, stats=stats)


def shadow_verdicts(episode: Episode) -> list[tuple[ShadowCheck, bool]]:
    """Each shadow check with whether it gives a verdict on the rule.

    It does when the model's reply was one of the valid actions of the step (those of the
    ``action`` event that executed the rule's choice at the check's node, the next one after
    it). A reply that was no valid action, or several subtasks, gives none.
    """
    found: list[tuple[ShadowCheck, bool]] = []
    pending: dict[str | None, list[ShadowCheck]] = {}
    for event in episode.events:
        if isinstance(event, ShadowCheck):
            pending.setdefault(event.node_id, []).append(event)
        elif isinstance(event, Action) and event.node_id in pending:
            valid = set(event.valid_actions)
            for check in pending.pop(event.node_id):
                found.append((check, check.model_action in valid))
    found += [(check, False) for checks in pending.values() for check in checks]
    return found


def shadow_tally(episodes: Iterable[Episode]) -> ShadowTally:
    """Count the shadow checks of ``episodes`` (:func:`shadow_verdicts`)."""
    checks = verdicts = agree = 0
    for episode in episodes:
        for check, valid in shadow_verdicts(episode):
            checks += 1
            verdicts += valid
            agree += valid and check.agree
    return ShadowTally(checks=checks, verdicts=verdicts, agree=agree)


def risk_coverage(
    library: RuleLibrary,
    episodes: Iterable[Episode],
    *,
    max_errors: Sequence[float] = DEFAULT_SWEEP,
    settings: GroundingSettings = DEFAULT_SETTINGS,
) -> list[RiskPoint]:
    """Coverage and measured disagreement of ``library`` certified at each ``max_error``.

    The confidence and pool are those of ``settings.certify`` (default: 0.95, per rule).
    """
    episodes = list(episodes)
    certify = settings.certify or Certification(max_error=1.0)
    bounds = error_bounds(library, confidence=certify.confidence, pool=certify.pool).values()
    points = []
    for max_error in max_errors:
        report = audit_library(library, episodes, settings=settings.certified(max_error))
        points.append(
            RiskPoint(
                max_error=max_error,
                leaf_calls=report.n_leaf_calls,
                fired=report.n_fired,
                agree=report.n_agree,
                certified_rules=sum(b <= max_error for b in bounds),
            )
        )
    return points
