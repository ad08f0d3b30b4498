"""From trajectories to rows: one :class:`EpisodeRow` per finished episode, grouped by run.

A *group* is one method on one suite with one model: every episode whose ``episode_start`` has
the same suite, model, label and simulated flag, however many run directories (shards) hold
them. The label is the run's ``settings["label"]``, else the method (with ``s=<min_support>``
for HaReCAP). A comparison pairs a group with its baseline group (same suite and model) by
``(task_id, sample_index)``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harecap.errors import TrajectoryError
from harecap.trajectory import (
    Episode,
    EpisodeCounts,
    EpisodeStart,
    FailedCall,
    local_usage,
    totals,
)

METHOD_ORDER: Mapping[str, int] = {"cot": 0, "react": 1, "recap": 2, "harecap": 3}
"""The paper's row order."""


class EpisodeRow(EpisodeCounts):
    """The numbers of one finished episode, computed from its events.

    Its counters (``n_calls`` ... ``n_plan_reflexes``) are those of
    :class:`~harecap.trajectory.EpisodeCounts`.
    """

    task_id: str
    sample_index: int
    suite: str
    model: str
    method: str
    label: str
    simulated: bool
    support: int | None
    """HaReCAP's support threshold (``settings.grounder.min_support``), if recorded."""
    success: bool
    termination: str
    steps: int
    prompt_tokens: int
    completion_tokens: int
    cached_tokens: int | None
    """Sum over the calls that report cached tokens; ``None`` when none does."""
    calls_reporting_cache: int
    path: Path
    n_local_usage_calls: int = 0
    """Calls whose server sent no usage: their tokens are the local tokenizer's count."""
    local_usage_tokens: int = 0
    n_unmetered_calls: int = 0
    """Calls with no usage at all: they add 0 tokens."""

    @property
    def key(self) -> tuple[str, int]:
        """``(task_id, sample_index)``: how episodes of two runs are paired."""
        return (self.task_id, self.sample_index)

    @property
    def total_tokens(self) -> int:
        """Prompt plus completion tokens."""
        return self.prompt_tokens + self.completion_tokens


Metric = Callable[[EpisodeRow], float]
"""A number per episode that the paired tables and plots compare between two runs."""


def tokens(row: EpisodeRow) -> float:
    """The episode's prompt plus completion tokens."""
    return row.total_tokens


def calls(row: EpisodeRow) -> float:
    """The episode's LLM calls."""
    return row.n_calls


def billable_tokens(row: EpisodeRow) -> float:
    """Uncached prompt tokens plus completion tokens of one episode (see :mod:`.billing`)."""
    return row.prompt_tokens - (row.cached_tokens or 0) + row.completion_tokens


@dataclass(frozen=True, slots=True, order=True)
class GroupKey:
    """What identifies a group; sorts in the paper's order within a suite and model."""

    suite: str
    model: str
    rank: int
    label: str
    simulated: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class Group:
    """The finished episodes of one method on one suite with one model."""

    key: GroupKey
    method: str
    support: int | None
    rows: tuple[EpisodeRow, ...]
    unfinished: int = 0
    """Episodes whose file has no ``episode_end`` (killed runs); left out of every number."""
    errored: int = 0
    """Episodes that ended with ``termination: error`` (the model server or the harness failed,
    not the agent); they are not scored: left out of success, cost and pairing."""
    failed_calls: int = 0
    """Model calls that got no reply (``llm_error`` events) in the group's finished and errored
    episodes."""
    baseline: bool = False
    by_key: Mapping[tuple[str, int], EpisodeRow] = field(default_factory=dict)

    @property
    def label(self) -> str:
        return self.key.label

    @property
    def model_label(self) -> str:
        """The model name, marked when it is harecap's simulated LLM."""
        return f"{self.key.model} [SIMULATED]" if self.key.simulated else self.key.model


@dataclass(frozen=True, slots=True, kw_only=True)
class Comparison:
    """A group and its baseline, with the episodes they share (by task and sample index)."""

    baseline: Group
    method: Group
    pairs: tuple[tuple[EpisodeRow, EpisodeRow], ...]

    @property
    def both_success(self) -> tuple[tuple[EpisodeRow, EpisodeRow], ...]:
        """Pairs both runs solved (the paper's "both-success tasks")."""
        return tuple((b, m) for b, m in self.pairs if b.success and m.success)


def episode_row(episode: Episode) -> EpisodeRow:
    """The numbers of a finished episode, from its events (not from its ``episode_end``)."""
    if episode.end is None:
        raise TrajectoryError(f"{episode.path}: the episode did not finish")
    start = episode.start
    sums = totals(episode.events)
    support = _support(start.settings) if start.method == "harecap" else None
    return EpisodeRow(
        task_id=start.task_id,
        sample_index=start.sample_index,
        suite=start.suite,
        model=start.model,
        method=start.method,
        label=_label(start.method, start.settings, support),
        simulated=start.simulated_model,
        support=support,
        success=episode.end.success,
        termination=episode.end.termination,
        steps=episode.end.steps,
        **sums.counts(),
        prompt_tokens=sums.usage.prompt_tokens,
        completion_tokens=sums.usage.completion_tokens,
        cached_tokens=sums.usage.cached_tokens,
        calls_reporting_cache=sums.calls_reporting_cache,
        **local_usage(sums),
        path=episode.path,
    )


def _support(settings: Mapping[str, Any]) -> int | None:
    grounder = settings.get("grounder")
    if isinstance(grounder, Mapping):
        value = grounder.get("min_support")
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    return None


def _label(method: str, settings: Mapping[str, Any], support: int | None) -> str:
    label = settings.get("label")
    if isinstance(label, str) and label:
        return label
    return f"{method} s={support}" if support is not None else method


def label_of(start: EpisodeStart) -> str:
    """The label of an episode's group: the config's label, else the method.

    HaReCAP's label names its support threshold m: ``harecap s=<m>``.
    """
    support = _support(start.settings) if start.method == "harecap" else None
    return _label(start.method, start.settings, support)


def group_episodes(
    episodes: Iterable[Episode], *, baseline_paths: Iterable[Path] = ()
) -> list[Group]:
    """Group episodes by suite, model, label and simulated flag, sorted in the paper's order.

    Episodes under ``baseline_paths`` make baseline groups; without any, ``recap`` groups are
    the baselines.

    Raises:
        TrajectoryError: One episode (task and sample index) appears twice in a group, or a
            group mixes methods.
    """
    marks = [p.resolve() for p in baseline_paths]
    rows: dict[GroupKey, dict[tuple[str, int], EpisodeRow]] = {}
    left_out: dict[GroupKey, _LeftOut] = {}
    from_baseline: set[GroupKey] = set()
    for episode in episodes:
        start = episode.start
        key = GroupKey(
            suite=start.suite,
            model=start.model,
            rank=METHOD_ORDER.get(start.method, len(METHOD_ORDER)),
            label=label_of(start),
            simulated=start.simulated_model,
        )
        rows.setdefault(key, {})
        tally = left_out.setdefault(key, _LeftOut())
        tally.methods.add(start.method)
        if any(episode.path.resolve().is_relative_to(m) for m in marks):
            from_baseline.add(key)
        if episode.end is None:
            tally.unfinished += 1
            continue
        tally.failed_calls += len(episode.of_kind(FailedCall))
        if episode.end.termination == "error":
            tally.errored += 1
            continue
        row = episode_row(episode)
        other = rows[key].setdefault(row.key, row)
        if other is not row:
            raise TrajectoryError(
                f"{row.task_id} (sample {row.sample_index}) of '{key.label}' on {key.suite} "
                f"appears twice: {other.path} and {row.path}; give the runs different labels "
                "or pass each run directory once"
            )
    return [
        _group(key, rows[key], left_out[key], from_baseline, bool(marks)) for key in sorted(rows)
    ]


@dataclass(slots=True)
class _LeftOut:
    """A group's episodes that give no row, and the methods of all its episodes."""

    unfinished: int = 0
    errored: int = 0
    failed_calls: int = 0
    methods: set[str] = field(default_factory=set)


def _group(
    key: GroupKey,
    rows: Mapping[tuple[str, int], EpisodeRow],
    left_out: _LeftOut,
    from_baseline: set[GroupKey],
    explicit: bool,
) -> Group:
    methods = left_out.methods
    if len(methods) > 1:
        raise TrajectoryError(
            f"runs labelled '{key.label}' on {key.suite} mix methods {sorted(methods)}; "
            "give them different labels"
        )
    ordered = tuple(sorted(rows.values(), key=lambda r: r.key))
    method = next(iter(methods), "")
    supports = {r.support for r in ordered}
    return Group(
        key=key,
        method=method,
        support=supports.pop() if len(supports) == 1 else None,
        rows=ordered,
        unfinished=left_out.unfinished,
        errored=left_out.errored,
        failed_calls=left_out.failed_calls,
        baseline=key in from_baseline if explicit else method == "recap",
        by_key=dict(rows),
    )


def compare(groups: Sequence[Group]) -> list[Comparison]:
    """Pair every non-baseline group with the baseline group of its suite and model.

    Raises:
        TrajectoryError: Two baseline groups share a suite and model (say which one with
            ``--baseline``).
    """
    baselines: dict[tuple[str, str], Group] = {}
    for group in groups:
        if not group.baseline:
            continue
        slot = (group.key.suite, group.key.model)
        if slot in baselines:
            raise TrajectoryError(
                f"two baseline runs for {slot[0]} with model {slot[1]}: "
                f"'{baselines[slot].label}' and '{group.label}'; name the baseline run "
                "directory with --baseline"
            )
        baselines[slot] = group
    comparisons = []
    for group in groups:
        base = baselines.get((group.key.suite, group.key.model))
        if group.baseline or base is None:
            continue
        pairs = tuple(
            (base.by_key[k], row) for k, row in sorted(group.by_key.items()) if k in base.by_key
        )
        comparisons.append(Comparison(baseline=base, method=group, pairs=pairs))
    return comparisons
