"""Counterfactual audit of a library: would it have fired on held-out leaf calls, and agreed?

For every strict leaf grounding call in the trajectories (``llm_call`` with ``grounding`` true),
the leaf task is the node's task and the valid actions and the model's choice come from the
``action`` event that executed the call's reply. The rule grounder is asked on the same inputs.
Coverage (the firing rate) is fired / leaf calls; precision is agreeing firings / firings, with a
95% Wilson score interval.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from harecap.core import GroundDecision, IdSyntax
from harecap.errors import ConfigError
from harecap.rules.ground import RuleGrounder
from harecap.rules.library import RuleLibrary
from harecap.rules.settings import DEFAULT_SETTINGS, GroundingSettings
from harecap.stats import ratio, wilson_interval
from harecap.trajectory import Action, Episode, GroundFire, LLMCall, NodePush, ShadowCheck

_COPY_SUFFIX = re.compile(r"@\d+$")


@dataclass(frozen=True, slots=True, kw_only=True)
class AuditCase:
    """One leaf grounding call on which the library fired."""

    episode_id: str
    call_id: int
    task: str
    model_action: str
    rule_action: str
    rule_id: str | None
    score: float | None

    @property
    def agree(self) -> bool:
        """True when the rule chose the model's action."""
        return self.rule_action == self.model_action


@dataclass(frozen=True, slots=True, kw_only=True)
class RuleContribution:
    """How one rule did in the audit."""

    rule_id: str
    task_key: str
    action_key: str
    support: int
    fired: int
    agreed: int


@dataclass(frozen=True, kw_only=True)
class AuditReport:
    """The audit's figures; :meth:`to_dict` gives them as JSON-ready data."""

    library_size: int
    min_support: int
    margin: float
    order_aware: bool
    n_episodes: int
    n_overlap_episodes: int
    """Audited episodes that the library was learned from (not held out)."""
    n_leaf_calls: int
    """Strict leaf grounding calls whose executed action was found."""
    n_unmatched_calls: int
    """Grounding calls without an ``action`` event for their reply (not audited)."""
    n_fired: int
    n_agree: int
    abstentions: Mapping[str, int]
    """Abstention reason -> count."""
    per_rule: tuple[RuleContribution, ...]
    """Rules that fired, most firings first."""
    disagreements: tuple[AuditCase, ...]
    n_observed_rule_fires: int = 0
    """``ground_fire`` events of the rule grounder already in the trajectories (HaReCAP runs)."""
    n_shadow_checks: int = 0
    n_shadow_agree: int = 0

    @property
    def firing_rate(self) -> float | None:
        """Fired / leaf grounding calls (the coverage)."""
        return ratio(self.n_fired, self.n_leaf_calls)

    @property
    def precision(self) -> float | None:
        """Agreeing firings / firings."""
        return ratio(self.n_agree, self.n_fired)

    @property
    def precision_ci(self) -> tuple[float, float] | None:
        """95% Wilson interval of the precision."""
        return wilson_interval(self.n_agree, self.n_fired)

    def to_dict(self) -> dict[str, Any]:
        """All fields and derived figures, JSON-ready."""
        data = asdict(self)
        data["abstentions"] = dict(self.abstentions)
        data["firing_rate"] = self.firing_rate
        data["precision"] = self.precision
        ci = self.precision_ci
        data["precision_ci"] = list(ci) if ci else None
        return data


def audit_library(
    library: RuleLibrary,
    episodes: Iterable[Episode],
    *,
    ids: IdSyntax | None = None,
    settings: GroundingSettings = DEFAULT_SETTINGS,
    held_out_only: bool = False,
) -> AuditReport:
    """Replay every strict leaf grounding call of ``episodes`` through the rule grounder.

    Args:
        library: The library under audit.
        episodes: Trajectories, ideally not the ones the library was learned from.
        ids: Id syntax; defaults to the one the library records.
        settings: The replayed grounder's settings (its shadow sample plays no part).
        held_out_only: Skip episodes that the library was learned from.

    Raises:
        ConfigError: neither ``ids`` nor the library gives an id syntax.
    """
    syntax = ids or library.settings.id_syntax
    if syntax is None:
        raise ConfigError("the library records no id syntax; pass ids= (CLI: --env)")
    grounder = RuleGrounder(library, syntax, settings)
    learned_from = {_COPY_SUFFIX.sub("", e) for rule in library for e in rule.episodes}
    tally = _Tally()
    for episode in episodes:
        overlap = episode.start.episode_id in learned_from
        tally.counts["overlap"] += overlap
        if overlap and held_out_only:
            continue
        tally.add_recorded(episode, grounder.name)
        for call, task, action in _leaf_calls(episode, tally.counts):
            decision = grounder.ground(task, action.valid_actions)
            tally.add_decision(episode.start.episode_id, call, task, action, decision)
    return AuditReport(
        library_size=len(library),
        min_support=settings.min_support,
        margin=settings.margin,
        order_aware=settings.order_aware,
        n_episodes=tally.counts["episodes"],
        n_overlap_episodes=tally.counts["overlap"],
        n_leaf_calls=tally.counts["leaf_calls"],
        n_unmatched_calls=tally.counts["unmatched"],
        n_fired=tally.counts["fired"],
        n_agree=tally.counts["agree"],
        abstentions=dict(sorted(tally.abstentions.items())),
        per_rule=_contributions(library, tally.fired, tally.agreed),
        disagreements=tuple(tally.disagreements),
        n_observed_rule_fires=tally.counts["observed_rule_fires"],
        n_shadow_checks=tally.counts["shadow_checks"],
        n_shadow_agree=tally.counts["shadow_agree"],
    )


@dataclass(slots=True)
class _Tally:
    """The audit's running counts, episode by episode."""

    counts: Counter[str] = field(default_factory=Counter)
    abstentions: Counter[str] = field(default_factory=Counter)
    """Abstention reason -> count."""
    fired: Counter[str] = field(default_factory=Counter)
    """Rule id -> firings."""
    agreed: Counter[str] = field(default_factory=Counter)
    """Rule id -> firings that chose the model's action."""
    disagreements: list[AuditCase] = field(default_factory=list)

    def add_recorded(self, episode: Episode, grounder: str) -> None:
        """Count an audited episode with the rule fires and shadow checks it already records."""
        self.counts["episodes"] += 1
        self.counts["observed_rule_fires"] += sum(
            1 for e in episode.of_kind(GroundFire) if e.grounder == grounder
        )
        checks = episode.of_kind(ShadowCheck)
        self.counts["shadow_checks"] += len(checks)
        self.counts["shadow_agree"] += sum(1 for c in checks if c.agree)

    def add_decision(
        self, episode_id: str, call: LLMCall, task: str, action: Action, decision: GroundDecision
    ) -> None:
        """Count the replayed grounder's decision on one leaf call against the model's action."""
        self.counts["leaf_calls"] += 1
        if decision.action is None:
            self.abstentions[decision.reason] += 1
            return
        rule = decision.rule_id or ""
        self.fired[rule] += 1
        self.counts["fired"] += 1
        if decision.action == action.action:
            self.agreed[rule] += 1
            self.counts["agree"] += 1
            return
        self.disagreements.append(
            AuditCase(
                episode_id=episode_id,
                call_id=call.call_id,
                task=task,
                model_action=action.action,
                rule_action=decision.action,
                rule_id=decision.rule_id,
                score=decision.score,
            )
        )


def _leaf_calls(episode: Episode, counts: Counter[str]) -> list[tuple[LLMCall, str, Action]]:
    """(call, leaf task, executed action) of each strict grounding call; counts the unmatched."""
    executed: dict[int, Action] = {}
    for step in episode.of_kind(Action):
        if step.call_id is not None and step.source == "llm":
            executed.setdefault(step.call_id, step)
    tasks = {push.node_id: push.task for push in episode.of_kind(NodePush)}
    found: list[tuple[LLMCall, str, Action]] = []
    for call in episode.of_kind(LLMCall):
        if not call.grounding:
            continue
        action = executed.get(call.call_id)
        if action is None:
            counts["unmatched"] += 1
            continue
        node = call.node_id or action.node_id
        task = action.node_task or (tasks.get(node, "") if node else "")
        found.append((call, task, action))
    return found


def _contributions(
    library: RuleLibrary, fired: Counter[str], agreed: Counter[str]
) -> tuple[RuleContribution, ...]:
    rows: list[RuleContribution] = []
    for rule_id, n in fired.items():
        rule = library.get(rule_id)
        rows.append(
            RuleContribution(
                rule_id=rule_id,
                task_key=rule.task_key if rule else "",
                action_key=rule.action_key if rule else "",
                support=rule.support if rule else 0,
                fired=n,
                agreed=agreed[rule_id],
            )
        )
    return tuple(sorted(rows, key=lambda r: (-r.fired, r.rule_id)))
