"""Offline construction of a rule library from executed leaf decisions (paper section 3.2).

The input is a stream of :class:`LeafEvent` (one executed leaf: episode, success, leaf task,
action). They come from harecap trajectories (:func:`leaf_events`) or from a leaf-events JSONL file
written by any agent framework (:func:`read_leaf_events`). An event is learned from only if its
episode succeeded, its source is one of ``sources``, both canonical keys are non-empty, the task
mentions at least one id, and every id of the task also occurs in the action. A rule's support is
the number of distinct successful episodes containing it: repeats inside one episode count once
(our reading of the paper's "task-level deduplication").
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from harecap import __version__
from harecap.core import IdSyntax
from harecap.errors import ConfigError, validation_summary
from harecap.files import JSONTextError, loads_json
from harecap.rules.canonical import Canonical, IdMatcher
from harecap.rules.library import LibrarySettings, Rule, RuleLibrary
from harecap.rules.plans import episode_down_examples, learn_plans
from harecap.rules.settings import DEFAULT_LEARNING, LearningSettings
from harecap.trajectory import Action, Episode

"""Learn from model groundings and ReCAP's exact shortcut; never from rule firings."""


class LeafEvent(BaseModel):
    """One executed leaf decision: a line of a leaf-events JSONL file.

    >>> LeafEvent(episode_id="ep1", success=True, task="pick up bread1",
    ...           action="Pick up bread1 from table2 using robot1", env="robotouille").source
    'llm'
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    v: Literal[1] = 1
    """Format version of the line."""
    episode_id: str = Field(min_length=1)
    """Any id unique per episode; support counts distinct ids."""
    success: bool
    """Whether the episode reached its goal (only successful episodes are learned from)."""
    task: str
    """The leaf task text the agent grounded."""
    action: str
    """The action string that was executed for it."""
    env: str = ""
    """The environment's name, e.g. ``"robotouille"``."""
    id_pattern: str = ""
    """The env's object-id regex; ``""`` means: use the id syntax given to the learner."""
    id_type_group: int = 1
    source: str = "llm"
    """Who chose the action: ``llm``, ``exact_shortcut``, ``rule`` or ``agent``."""


def leaf_events(episodes: Iterable[Episode]) -> Iterator[LeafEvent]:
    """The executed leaf decisions of harecap episodes (``action`` events the env accepted).

    An episode id that occurs in more than one file gets a suffix ``@2``, ``@3``... in file order,
    so two runs of the same suite do not merge their episodes.
    """
    seen: Counter[str] = Counter()
    for episode in episodes:
        start = episode.start
        seen[start.episode_id] += 1
        count = seen[start.episode_id]
        episode_id = start.episode_id if count == 1 else f"{start.episode_id}@{count}"
        for action in episode.of_kind(Action):
            if not action.valid:
                continue
            yield LeafEvent(
                episode_id=episode_id,
                success=episode.success,
                task=action.node_task or "",
                action=action.action,
                env=start.env,
                id_pattern=start.id_pattern,
                id_type_group=start.id_type_group,
                source=action.source,
            )


def read_leaf_events(path: Path) -> list[LeafEvent]:
    """Read a leaf-events JSONL file (one :class:`LeafEvent` object per line; blank lines skipped).

    Raises:
        ConfigError: the file is missing or a line is not a valid leaf event (names the line).
    """
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such leaf-events file") from None
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte {e.start}); a leaf-events file is UTF-8 JSON lines"
        ) from None
    events: list[LeafEvent] = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            events.append(LeafEvent.model_validate(loads_json(line)))
        except JSONTextError as e:
            raise ConfigError(f"{path}:{number}: not valid JSON ({e.msg})") from None
        except ValidationError as e:
            raise ConfigError(
                f"{path}:{number}: invalid leaf event: {validation_summary(e)}"
            ) from None
    return events


def learn_library(
    episodes: Iterable[Episode],
    settings: LearningSettings = DEFAULT_LEARNING,
    *,
    ids: IdSyntax | None = None,
    source_runs: Sequence[str] = (),
) -> RuleLibrary:
    """Learn a library from the successful episodes among harecap trajectories.

    With ``settings.plans`` (the default) it also learns plan rules from the episodes' DOWN
    calls (:func:`harecap.rules.plans.learn_plans`, the library's ``plans`` section).

    Args:
        episodes: Episodes, e.g. ``trajectory.read_episodes([run_dir])``.
        settings: What to learn from and what to keep (recorded in the library's settings).
        ids: Id syntax for episodes whose ``episode_start`` records none.
        source_runs: Where the episodes came from, recorded in the settings.

    Raises:
        ConfigError: an episode has no id syntax and ``ids`` is not given, or the episodes
            disagree on the env or the id syntax.
    """
    counted = _EpisodeCounter()
    kept: list[Episode] = []
    library = _learn(
        leaf_events(counted.count(_keep(episodes, kept if settings.plans else None))),
        settings,
        ids=ids,
        source_runs=source_runs,
        episode_counts=counted,
    )
    return with_plans(library, kept, ids=ids) if settings.plans else library


def with_plans(
    library: RuleLibrary, episodes: Sequence[Episode], *, ids: IdSyntax | None = None
) -> RuleLibrary:
    """``library`` with plan rules learned from ``episodes`` (its own settings and id syntax).

    The plan counts join the library's stats (``plan_*`` keys).
    """
    syntax = library.settings.id_syntax or ids or _recorded_syntax(episodes)
    if syntax is None:
        return library
    settings = library.settings
    stats: Counter[str] = Counter(library.stats)
    learned = learn_plans(
        episode_down_examples(episodes),
        syntax,
        LearningSettings(
            typed_ids=settings.typed_ids,
            min_episodes=settings.min_episodes,
            max_examples=settings.max_examples,
        ),
        stats=stats,
    )
    return RuleLibrary(library.rules, settings=settings, stats=dict(stats), plans=learned.plans)


def _keep(episodes: Iterable[Episode], into: list[Episode] | None) -> Iterator[Episode]:
    for episode in episodes:
        if into is not None:
            into.append(episode)
        yield episode


def _recorded_syntax(episodes: Sequence[Episode]) -> IdSyntax | None:
    for episode in episodes:
        start = episode.start
        if start.id_pattern:
            return IdSyntax(pattern=start.id_pattern, type_group=start.id_type_group)
    return None


def learn_from_leaf_events(
    path: Path,
    settings: LearningSettings = DEFAULT_LEARNING,
    *,
    ids: IdSyntax | None = None,
) -> RuleLibrary:
    """Learn a library from a leaf-events JSONL file (see :class:`LeafEvent`, ``docs/rules.md``).

    Arguments are those of :func:`learn_library`; the file is recorded as the source run.
    """
    return learn_from_leaves(read_leaf_events(path), settings, ids=ids, source_runs=(str(path),))


@dataclass
class _EpisodeCounter:
    """Counts episodes as they stream past (episodes without leaves count too)."""

    episodes: int = 0
    successful: int = 0

    def count(self, episodes: Iterable[Episode]) -> Iterator[Episode]:
        for episode in episodes:
            self.episodes += 1
            self.successful += episode.success
            yield episode


@dataclass
class _Group:
    """What is gathered for one (task key, action key) pair."""

    episodes: set[str] = field(default_factory=set)
    examples: set[tuple[str, str]] = field(default_factory=set)
    binding: list[frozenset[int]] | None = None
    consistent: bool = True

    def add(
        self, episode_id: str, task: Canonical, action: Canonical, raw: tuple[str, str]
    ) -> None:
        self.episodes.add(episode_id)
        self.examples.add(raw)
        positions = [
            frozenset(j for j, a in enumerate(action.occurrences) if a == t)
            for t in task.occurrences
        ]
        if self.binding is None:
            self.binding = positions
        else:
            self.binding = [old & new for old, new in zip(self.binding, positions, strict=True)]
        self.consistent = self.consistent and all(self.binding)

    def rule(self, task_key: str, action_key: str, max_examples: int) -> Rule:
        binding = None
        if self.consistent and self.binding is not None:
            binding = tuple(min(s) for s in self.binding)
        return Rule(
            task_key=task_key,
            action_key=action_key,
            support=len(self.episodes),
            episodes=tuple(sorted(self.episodes)),
            examples=tuple(sorted(self.examples)[:max_examples]),
            binding=binding,
        )


def learn_from_leaves(
    leaves: Iterable[LeafEvent],
    settings: LearningSettings = DEFAULT_LEARNING,
    *,
    ids: IdSyntax | None = None,
    source_runs: Sequence[str] = (),
) -> RuleLibrary:
    """Learn a library from leaf events (the core of :func:`learn_library`).

    Raises:
        ConfigError: see :func:`learn_library`.
    """
    return _learn(leaves, settings, ids=ids, source_runs=source_runs, episode_counts=None)


def _learn(
    leaves: Iterable[LeafEvent],
    settings: LearningSettings,
    *,
    ids: IdSyntax | None,
    source_runs: Sequence[str],
    episode_counts: _EpisodeCounter | None,
) -> RuleLibrary:
    wanted = frozenset(settings.sources)
    stats: Counter[str] = Counter()
    groups: dict[tuple[str, str], _Group] = {}
    episodes: set[str] = set()
    successful: set[str] = set()
    envs: set[str] = set()
    syntax = _SyntaxChoice(ids, typed=settings.typed_ids)
    for leaf in leaves:
        stats["leaf_events"] += 1
        episodes.add(leaf.episode_id)
        matcher = syntax.matcher(leaf)
        if not leaf.success:
            stats["skipped_failed_episode"] += 1
            continue
        successful.add(leaf.episode_id)
        if leaf.env:
            envs.add(leaf.env)
        if leaf.source not in wanted:
            stats["skipped_source"] += 1
            continue
        task, action = matcher.scan(leaf.task), matcher.scan(leaf.action)
        if settings.type_words and task.key and not task.occurrences:
            task = matcher.scan_type_words(leaf.task, matcher.referents(action, unique=True))
            stats["type_word_events"] += bool(task.occurrences)
        reason = _rejection(task, action)
        if reason:
            stats[f"rejected_{reason}"] += 1
            continue
        stats["kept_events"] += 1
        group = groups.setdefault((task.key, action.key), _Group())
        group.add(leaf.episode_id, task, action, (leaf.task, leaf.action))
    if len(envs) > 1:
        raise ConfigError(f"a library is learned from one env; the events come from {sorted(envs)}")
    rules = [
        group.rule(task_key, action_key, settings.max_examples)
        for (task_key, action_key), group in groups.items()
        if len(group.episodes) >= settings.min_episodes
    ]
    stats["rules_below_min_episodes"] = len(groups) - len(rules)
    stats["rules"] = len(rules)
    stats["episodes"] = episode_counts.episodes if episode_counts else len(episodes)
    stats["successful_episodes"] = episode_counts.successful if episode_counts else len(successful)
    recorded = _recorded(settings, next(iter(envs), ""), syntax.chosen, source_runs)
    return RuleLibrary(rules, settings=recorded, stats=dict(stats))


def _recorded(
    settings: LearningSettings, env: str, chosen: IdSyntax | None, source_runs: Sequence[str]
) -> LibrarySettings:
    """What the library file says about how it was learned."""
    return LibrarySettings(
        env=env,
        id_pattern=chosen.pattern if chosen else "",
        id_type_group=chosen.type_group if chosen else 1,
        typed_ids=settings.typed_ids,
        type_words=settings.type_words,
        sources=tuple(settings.sources),
        min_episodes=settings.min_episodes,
        max_examples=settings.max_examples,
        source_runs=tuple(source_runs),
        harecap_version=__version__,
    )


def _rejection(task: Canonical, action: Canonical) -> str | None:
    """Which construction filter an event fails (paper: keys non-empty, ids(t) <= ids(a))."""
    if not task.key or not action.key:
        return "empty_key"
    if not task.occurrences:
        return "no_ids"
    if not set(task.occurrences) <= set(action.occurrences):
        return "ids_not_covered"
    return None


class _SyntaxChoice:
    """The one id syntax of a library: the given one, else the first that the events record."""

    def __init__(self, given: IdSyntax | None, *, typed: bool = True) -> None:
        self.chosen = given
        self.typed = typed
        self._matcher = IdMatcher(given, typed=typed) if given else None

    def matcher(self, leaf: LeafEvent) -> IdMatcher:
        recorded = (
            IdSyntax(pattern=leaf.id_pattern, type_group=leaf.id_type_group)
            if leaf.id_pattern
            else None
        )
        chosen = self.chosen if self.chosen is not None else recorded
        if chosen is None:
            raise ConfigError(
                f"episode {leaf.episode_id!r} records no id_pattern; give the id syntax "
                "(ids=..., or --env on the command line)"
            )
        if recorded is not None and recorded != chosen:
            raise ConfigError(
                f"episode {leaf.episode_id!r} uses id pattern {recorded.pattern!r} (group "
                f"{recorded.type_group}) but the library uses {chosen.pattern!r} (group "
                f"{chosen.type_group}); learn one library per env"
            )
        if self._matcher is None:
            self.chosen = chosen
            self._matcher = IdMatcher(chosen, typed=self.typed)
        return self._matcher
