"""Counterfactual audit of plan reflexes: would the plans have fired on recorded DOWN calls?

Every DOWN call at a non-root node of the trajectories (below the agent's depth limit, where a
node is a leaf by definition) is replayed through :class:`~harecap.rules.plans.PlanGrounder`
with the observation the model saw. Coverage is fired / DOWN calls; agreement is firings whose
subtask list is the model's own, exactly (text) and canonically (the same canonical key per
subtask, in order), with a 95% Wilson interval.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from harecap.core import IdSyntax, PlanDecision
from harecap.errors import ConfigError
from harecap.rules.canonical import IdMatcher
from harecap.rules.library import RuleLibrary
from harecap.rules.plans import DownExample, PlanGrounder, down_examples
from harecap.stats import ratio, wilson_interval
from harecap.trajectory import Episode, PlanReflex

_COPY_SUFFIX = re.compile(r"@\d+$")


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanCase:
    """One replayed DOWN call on which a plan fired with another list than the model's."""

    episode_id: str
    call_id: int
    task: str
    model_subtasks: tuple[str, ...]
    plan_subtasks: tuple[str, ...]
    rule_id: str | None
    canonical: bool
    """The lists differ in wording only (the same canonical keys)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanContribution:
    """How one plan rule did in the audit."""

    rule_id: str
    task_key: str
    support: int
    fired: int
    exact: int
    canonical: int


@dataclass(frozen=True, kw_only=True)
class PlanAuditReport:
    """The plan audit's figures; :meth:`to_dict` gives them as JSON-ready data."""

    n_plans: int
    min_support: int
    n_episodes: int
    n_overlap_episodes: int
    """Audited episodes that some plan was learned from (not held out)."""
    n_down_calls: int
    """Non-root DOWN calls replayed."""
    n_multi_calls: int
    """Of those, the calls whose reply had two or more subtasks (what plans are learned from)."""
    n_fired: int
    n_fired_multi: int
    n_exact: int
    """Firings whose subtask list is the model's, word for word."""
    n_canonical: int
    """Firings whose subtask list has the model's canonical keys, in order."""
    abstentions: Mapping[str, int]
    per_plan: tuple[PlanContribution, ...]
    disagreements: tuple[PlanCase, ...]
    n_observed_reflexes: int = 0
    """``plan_reflex`` events already in the trajectories."""

    @property
    def coverage(self) -> float | None:
        """Fired / DOWN calls."""
        return ratio(self.n_fired, self.n_down_calls)

    @property
    def coverage_multi(self) -> float | None:
        """Fired / DOWN calls with two or more subtasks."""
        return ratio(self.n_fired_multi, self.n_multi_calls)

    @property
    def agreement(self) -> float | None:
        """Exact agreements / firings."""
        return ratio(self.n_exact, self.n_fired)

    @property
    def canonical_agreement(self) -> float | None:
        """Canonical agreements / firings."""
        return ratio(self.n_canonical, self.n_fired)

    def to_dict(self) -> dict[str, Any]:
        """All fields and derived figures, JSON-ready."""
        data = asdict(self)
        data["abstentions"] = dict(self.abstentions)
        for name in ("coverage", "coverage_multi", "agreement", "canonical_agreement"):
            data[name] = getattr(self, name)
        for name, hits in (("agreement_ci", self.n_exact), ("canonical_ci", self.n_canonical)):
            ci = wilson_interval(hits, self.n_fired)
            data[name] = list(ci) if ci else None
        return data


def audit_plans(
    library: RuleLibrary,
    episodes: Iterable[Episode],
    *,
    ids: IdSyntax | None = None,
    min_support: int = 2,
    held_out_only: bool = False,
) -> PlanAuditReport:
    """Replay every non-root DOWN call of ``episodes`` through the library's plans.

    Args:
        library: The library under audit (its ``plans``).
        episodes: Trajectories, ideally not the ones the plans were learned from.
        ids: Id syntax; defaults to the one the library records.
        min_support: Support gate ``m`` of the replayed planner.
        held_out_only: Skip episodes that some plan was learned from.

    Raises:
        ConfigError: neither ``ids`` nor the library gives an id syntax.
    """
    syntax = ids or library.settings.id_syntax
    if syntax is None:
        raise ConfigError("the library records no id syntax; pass ids= (CLI: --env)")
    planner = PlanGrounder(library, syntax, min_support=min_support)
    tally = _Tally(IdMatcher(syntax, typed=library.settings.typed_ids))
    learned_from = {_COPY_SUFFIX.sub("", e) for plan in library.plans for e in plan.episodes}
    for episode in episodes:
        overlap = episode.start.episode_id in learned_from
        tally.counts["overlap"] += overlap
        if overlap and held_out_only:
            continue
        tally.counts["episodes"] += 1
        tally.counts["observed"] += len(episode.of_kind(PlanReflex))
        limit = _max_depth(episode)
        for example in down_examples(episode, min_subtasks=0):
            if limit is not None and example.depth >= limit:
                continue
            tally.add(example, planner.plan(example.task, example.observation))
    c = tally.counts
    return PlanAuditReport(
        n_plans=len(library.plans),
        min_support=min_support,
        n_episodes=c["episodes"],
        n_overlap_episodes=c["overlap"],
        n_down_calls=c["calls"],
        n_multi_calls=c["multi"],
        n_fired=c["fired"],
        n_fired_multi=c["fired_multi"],
        n_exact=c["exact"],
        n_canonical=c["canonical"],
        abstentions=dict(sorted(tally.abstentions.items())),
        per_plan=_contributions(library, tally),
        disagreements=tuple(tally.disagreements),
        n_observed_reflexes=c["observed"],
    )


def _max_depth(episode: Episode) -> int | None:
    agent = episode.start.settings.get("agent")
    value = agent.get("max_depth") if isinstance(agent, dict) else None
    return value if isinstance(value, int) and value > 0 else None


@dataclass(slots=True)
class _Tally:
    matcher: IdMatcher
    counts: Counter[str] = field(default_factory=Counter)
    abstentions: Counter[str] = field(default_factory=Counter)
    fired: Counter[str] = field(default_factory=Counter)
    exact: Counter[str] = field(default_factory=Counter)
    canonical: Counter[str] = field(default_factory=Counter)
    disagreements: list[PlanCase] = field(default_factory=list)

    def add(self, example: DownExample, decision: PlanDecision) -> None:
        multi = len(example.subtasks) >= 2
        self.counts["calls"] += 1
        self.counts["multi"] += multi
        if not decision.fired:
            self.abstentions[decision.reason] += 1
            return
        rule = decision.rule_id or ""
        self.counts["fired"] += 1
        self.counts["fired_multi"] += multi
        self.fired[rule] += 1
        exact = decision.subtasks == example.subtasks
        canonical = self._keys(decision.subtasks) == self._keys(example.subtasks)
        self.counts["exact"] += exact
        self.counts["canonical"] += canonical
        self.exact[rule] += exact
        self.canonical[rule] += canonical
        if not exact:
            self.disagreements.append(
                PlanCase(
                    episode_id=example.episode_id,
                    call_id=example.call_id,
                    task=example.task,
                    model_subtasks=example.subtasks,
                    plan_subtasks=decision.subtasks,
                    rule_id=decision.rule_id,
                    canonical=canonical,
                )
            )

    def _keys(self, subtasks: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(self.matcher.scan(s).key for s in subtasks)


def _contributions(library: RuleLibrary, tally: _Tally) -> tuple[PlanContribution, ...]:
    plans = {p.id: p for p in library.plans}
    rows = [
        PlanContribution(
            rule_id=rule_id,
            task_key=plans[rule_id].task_key if rule_id in plans else "",
            support=plans[rule_id].support if rule_id in plans else 0,
            fired=n,
            exact=tally.exact[rule_id],
            canonical=tally.canonical[rule_id],
        )
        for rule_id, n in tally.fired.items()
    ]
    return tuple(sorted(rows, key=lambda r: (-r.fired, r.rule_id)))
