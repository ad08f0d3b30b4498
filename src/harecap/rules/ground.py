"""The rule grounder: the paper's Algorithm 1 (conservative leaf-reflex triggering).

Given a leaf task and the current valid actions, :class:`RuleGrounder` returns one of the valid
actions, chosen by a learned rule, or abstains, naming the check that failed:

1. ``empty_key``: the task's canonical key is empty; ``no_ids``: the task mentions no object id
   (with the library setting ``type_words``: nor a type name of the valid actions' ids).
2. ``no_rule``: no rule has this task key; ``below_support``: none has support >= ``min_support``.
3. ``no_unique_match``: no rule's action key matches exactly one valid action that covers the
   task's ids (a rule matching two or more is state ambiguity and yields nothing).
4. ``ambiguous_margin``: the two best candidates name different actions and their scores
   ``rho(n)`` differ by less than ``margin``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from harecap.core import GroundDecision, IdSyntax
from harecap.errors import ConfigError
from harecap.rules.canonical import Canonical, IdMatcher
from harecap.rules.certify import error_bounds
from harecap.rules.library import Rule, RuleLibrary
from harecap.rules.settings import DEFAULT_SETTINGS, GroundingSettings

_MAX_TRACE = 20
"""At most this many rules are listed in a decision's details."""
_CACHE_SIZE = 8192
"""Valid-action strings whose canonical form a grounder remembers (then it starts afresh)."""


def rho(n: int) -> float:
    """Support-derived score of a rule with support ``n``: ``1.6 (n+1)/(n+2) + 0.1 min(n, 10)``.

    Strictly increasing in ``n``; two candidates are separated (margin 1) when, e.g., their
    supports are 1 and 10, but not 4 and 5.

    >>> round(rho(1), 4), round(rho(10), 4), round(rho(10) - rho(1), 4)
    (1.1667, 2.4667, 1.3)
    >>> round(rho(5) - rho(4), 4)
    0.1381
    """
    return 1.6 * (n + 1) / (n + 2) + 0.1 * min(n, 10)


@dataclass(frozen=True, slots=True)
class _Candidate:
    score: float
    action: str
    rule: Rule

    def record(self) -> dict[str, Any]:
        return {
            "action": self.action,
            "score": self.score,
            "rule_id": self.rule.id,
            "support": self.rule.support,
        }


class RuleGrounder:
    r"""Grounds a leaf task with a frozen rule library, or abstains (Algorithm 1).

    >>> from harecap.rules.library import Rule, RuleLibrary
    >>> lib = RuleLibrary([Rule(task_key="pick up bread#",
    ...                         action_key="pick up bread# from table# using robot#", support=3)])
    >>> grounder = RuleGrounder(lib, IdSyntax(pattern=r"\b([a-z]+)(\d+)\b"))
    >>> valid = ["Pick up bread2 from table1 using robot1",
    ...          "Pick up bread1 from table2 using robot1"]
    >>> grounder.ground("Pick up bread1", valid).action
    'Pick up bread1 from table2 using robot1'
    >>> grounder.ground("Pick up bread3", valid).reason
    'no_unique_match'

    Args:
        library: The rules.
        ids: The env's id syntax; must equal the one the library was learned with, if recorded.
        settings: How to decide (:class:`~harecap.rules.settings.GroundingSettings`): the
            support gate ``m``, the margin ``lambda``, order-aware binding, certification
            (fire the chosen rule only when the one-sided Clopper-Pearson upper bound on its
            calibrated disagreement rate, the library's ``checks`` and ``agree`` pooled as
            :mod:`harecap.rules.certify` says, is at most ``max_error``; else abstain
            ``uncertified``) and the shadow sample (firings marked ``shadow``, also in
            ``details``, so the agent also asks the model and records whether it agrees).

    Raises:
        ConfigError: the id syntax differs from the library's.
    """

    name = "rules"

    def __init__(
        self,
        library: RuleLibrary,
        ids: IdSyntax,
        settings: GroundingSettings = DEFAULT_SETTINGS,
    ) -> None:
        recorded = library.settings.id_syntax
        if recorded is not None and recorded != ids:
            raise ConfigError(
                f"the rule library was learned with id pattern {recorded.pattern!r} (group "
                f"{recorded.type_group}) but the grounder was given {ids.pattern!r} (group "
                f"{ids.type_group}); use the library of this env"
            )
        self.library = library
        self.ids = ids
        self.settings = settings
        certify = settings.certify
        self._bounds = (
            {}
            if certify is None
            else error_bounds(library, confidence=certify.confidence, pool=certify.pool)
        )
        self._matcher = IdMatcher(ids, typed=library.settings.typed_ids)
        self._scanned: dict[str, Canonical] = {}
        """Canonical forms of valid actions seen lately (they repeat across calls)."""

    def ground(self, subtask: str, valid_actions: Sequence[str]) -> GroundDecision:
        """One valid action for ``subtask``, or an abstention naming the failed check."""
        task, details, by_type = self._read(subtask, valid_actions)
        if not task.key:
            return self._abstain("empty_key", details)
        if not task.occurrences:
            return self._abstain("no_ids", details)
        rules = self.library.for_task(task.key)
        if not rules:
            return self._abstain("no_rule", details)
        eligible = [r for r in rules if r.support >= self.settings.min_support]
        trace: list[dict[str, Any]] = [
            {"rule_id": r.id, "action_key": r.action_key, "support": r.support, "outcome": ""}
            for r in rules[:_MAX_TRACE]
        ]
        details["rules"] = trace
        if len(rules) > _MAX_TRACE:
            details["n_rules"] = len(rules)
        for entry in trace:
            if entry["support"] < self.settings.min_support:
                entry["outcome"] = "below_support"
        if not eligible:
            return self._abstain("below_support", details)
        candidates = self._candidates(task, eligible, valid_actions, trace, by_type=by_type)
        if not candidates:
            return self._abstain("no_unique_match", details)
        details["candidates"] = [c.record() for c in candidates]
        top = candidates[0]
        if len(candidates) > 1 and candidates[1].action != top.action:
            details["gap"] = top.score - candidates[1].score
            if details["gap"] < self.settings.margin:
                return self._abstain("ambiguous_margin", details)
        if not self._certified(top.rule, details):
            return self._abstain("uncertified", details)
        shadow = self._is_shadow(subtask, valid_actions)
        details["shadow"] = shadow
        return GroundDecision(
            action=top.action,
            grounder=self.name,
            reason="fired",
            rule_id=top.rule.id,
            score=top.score,
            details=details,
            shadow=shadow,
        )

    def _certified(self, rule: Rule, details: dict[str, Any]) -> bool:
        """True without ``certify``; else whether the rule's error bound is within it."""
        certify = self.settings.certify
        if certify is None:
            return True
        bound = self._bounds.get(rule.id, 1.0)
        details["error_bound"] = bound
        return bound <= certify.max_error

    def _candidates(
        self,
        task: Canonical,
        eligible: Sequence[Rule],
        valid_actions: Sequence[str],
        trace: list[dict[str, Any]],
        *,
        by_type: bool = False,
    ) -> list[_Candidate]:
        """The set C of (score, action) pairs, best first; each rule's outcome goes in ``trace``.

        With ``by_type`` the task's occurrences stand for type words: an action matches a rule
        when it has the rule's action key and an id of each word's type at the position the
        rule's binding gives (a rule without a binding matches nothing).

        A valid action has one canonical key, so two rules of one task key never yield the same
        action: C needs no de-duplication, and the "same action" case of Algorithm 1's margin
        test cannot arise within a library. Equal scores sort by action text.
        """
        by_key: dict[str, list[tuple[str, Canonical]]] = {}
        for action in dict.fromkeys(valid_actions):
            scanned = self._scan_action(action)
            by_key.setdefault(scanned.key, []).append((action, scanned))
        needed = set(task.occurrences)
        outcome = {entry["rule_id"]: entry for entry in trace}
        found: list[_Candidate] = []
        for rule in eligible:
            if by_type:
                matches = [
                    (action, scanned)
                    for action, scanned in by_key.get(rule.action_key, ())
                    if rule.binding is not None and self._bound_types(rule.binding, task, scanned)
                ]
            else:
                matches = [
                    (action, scanned)
                    for action, scanned in by_key.get(rule.action_key, ())
                    if needed <= set(scanned.occurrences)
                ]
            n_covering = len(matches)
            if self.settings.order_aware and rule.binding is not None and not by_type:
                binding = rule.binding
                matches = [m for m in matches if _bound(binding, task, m[1])]
            entry = outcome.get(rule.id)
            if entry is not None:
                entry["matches"] = n_covering
                if self.settings.order_aware and rule.binding is not None and not by_type:
                    entry["matches_bound"] = len(matches)
            if len(matches) != 1:
                if entry is not None:
                    entry["outcome"] = "no_match" if not matches else "ambiguous"
                continue
            if entry is not None:
                entry["outcome"] = "candidate"
            found.append(_Candidate(rho(rule.support), matches[0][0], rule))
        return sorted(found, key=lambda c: (-c.score, c.action))

    def _read(
        self, subtask: str, valid_actions: Sequence[str]
    ) -> tuple[Canonical, dict[str, Any], bool]:
        """The task's canonical form, the decision's first details, and whether by type word.

        Type words stand in for the ids of an id-free task when the library sets
        ``type_words``: they are the type names of the valid actions' ids.
        """
        task = self._matcher.scan(subtask)
        details: dict[str, Any] = {"task_key": task.key, "task_ids": list(task.ids)}
        if not task.key or task.occurrences or not self.library.settings.type_words:
            return task, details, False
        scanned = [self._scan_action(action) for action in dict.fromkeys(valid_actions)]
        task = self._matcher.scan_type_words(subtask, self._matcher.referents(*scanned))
        if task.occurrences:
            words = [self._matcher.type_of(o) for o in task.occurrences]
            details.update(task_key=task.key, type_words=words)
        return task, details, bool(task.occurrences)

    def _bound_types(self, binding: Sequence[int], task: Canonical, action: Canonical) -> bool:
        """True when the action holds an id of each task word's type at its bound position."""
        if len(binding) != len(task.occurrences):
            return False
        type_of = self._matcher.type_of
        return all(
            j < len(action.occurrences) and type_of(action.occurrences[j]) == type_of(t)
            for t, j in zip(task.occurrences, binding, strict=True)
        )

    def _scan_action(self, action: str) -> Canonical:
        scanned = self._scanned.get(action)
        if scanned is None:
            if len(self._scanned) >= _CACHE_SIZE:
                self._scanned.clear()
            scanned = self._scanned[action] = self._matcher.scan(action)
        return scanned

    def _abstain(self, reason: str, details: dict[str, Any]) -> GroundDecision:
        return GroundDecision(action=None, grounder=self.name, reason=reason, details=details)

    def _is_shadow(self, subtask: str, valid_actions: Sequence[str]) -> bool:
        """Deterministic sample of firings for shadow checks, from the seed and the call inputs."""
        if self.settings.shadow_rate <= 0.0:
            return False
        if self.settings.shadow_rate >= 1.0:
            return True
        text = "\0".join((str(self.settings.shadow_seed), subtask, *valid_actions))
        draw = int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") / 2.0**64
        return draw < self.settings.shadow_rate


def _bound(binding: Sequence[int], task: Canonical, action: Canonical) -> bool:
    """True when each task id sits at the action position the rule's binding says."""
    if len(binding) != len(task.occurrences):
        return False
    return all(
        j < len(action.occurrences) and action.occurrences[j] == t
        for t, j in zip(task.occurrences, binding, strict=True)
    )
