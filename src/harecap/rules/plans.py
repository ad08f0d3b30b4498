r"""Plan reflexes: reuse a learned decomposition of a non-leaf subtask instead of a DOWN call.

Learning (:func:`learn_plans`) reads the model's own DOWN calls at non-root nodes of successful
episodes whose reply has two or more subtasks. The parent task's ids become slots ``P0``.. (order
of first mention); every other id in the subtasks is a free slot ``F0``.. (order of first mention
in the list). Each subtask becomes a template (``Move {F0} from {F1} to {P1}``). A free slot keeps
the *binders* that found its id uniquely in the example's observation, intersected over all
examples of the rule:

- ``only:<type>``: the observation and valid actions mention exactly one id of that type;
- ``fact:<template>``: an observation line (a sentence, for prose) whose ids are all slots bound
  before it plus the free one, e.g. ``fact:{F0} is at {F1}``, matching exactly one id.

A decomposition with a subtask that names no id (``go to the sink``) is not learned: nothing
would tie that subtask to the new observation. Support is the number of distinct successful
episodes with the (task key, decomposition) pair.

A plan also keeps its *conditions*: the observation facts over slot ids only that held in every
example (``{P1} is a sink``, ``{F0} is holding nothing``), the state the decomposition relied on.

Matching (:class:`PlanGrounder`): rules of the task's key with support >= m bind ``P*`` from the
task and each ``F*`` by its binders: every binder must pick out exactly one id and all must agree
(a binder that held in every example is a precondition too). Every bound id must occur in the
observation text or the valid actions (else ``unseen_id``), and every condition must hold again
(else ``state_differs``). Exactly one distinct subtask list fires; two or more abstain as
``ambiguous``. All functions are pure; the grounder only reads its library.

>>> from harecap.core import IdSyntax, Observation
>>> RT = IdSyntax(pattern=r"\b([a-z][a-z_]*?)(\d+)\b")
>>> seen = "robot1 is at fryer1\nrobot1 is holding tomato1\nfryer2 is a fryer"
>>> ex = DownExample(episode_id="e1", success=True, task="bring tomato1 to sink1",
...     subtasks=("Move robot1 from fryer1 to sink1", "place tomato1 on sink1"),
...     observation=Observation(text=seen))
>>> lib = learn_plans([ex, ex._replace(episode_id="e2")], RT)
>>> [(p.subtasks, p.binders) for p in lib.plans]  # doctest: +NORMALIZE_WHITESPACE
[(('Move {F0} from {F1} to {P1}', 'place {P0} on {P1}'),
  (('fact:{F0} is holding {P0}', 'only:robot'), ('fact:{F0} is at {F1}',)))]
>>> now = "robot1 is at stove2\nrobot1 is holding tomato3\nsink2 is a sink"
>>> planner = PlanGrounder(lib, RT, min_support=2)
>>> planner.plan("Bring tomato3 to sink2", Observation(text=now)).subtasks
('Move robot1 from stove2 to sink2', 'place tomato3 on sink2')
>>> planner.plan("Bring tomato3 to sink3", Observation(text=now)).reason  # sink3 not in sight
'unseen_id'
>>> planner.plan("Bring tomato3 to sink2", Observation(text="robot1 is at stove2")).reason
'unbound'
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from harecap.core import IdSyntax, Observation, PlanDecision
from harecap.errors import ConfigError
from harecap.rules.canonical import IdMatcher
from harecap.rules.library import LibrarySettings, RuleLibrary
from harecap.rules.plan_rule import PlanExample, PlanRule
from harecap.rules.plan_scene import SLOT, Scene, fill_slots
from harecap.rules.settings import DEFAULT_LEARNING, LearningSettings
from harecap.trajectory import Action, Episode, LLMCall, NodePush

NAME = "plans"
"""The planner name recorded in ``plan_reflex`` / ``plan_abstain`` events."""


class DownExample(NamedTuple):
    """One recorded DOWN call at a non-root node: the parent task, its reply, what it saw."""

    episode_id: str
    success: bool
    task: str
    subtasks: tuple[str, ...]
    observation: Observation
    call_id: int = -1
    depth: int = 1


def down_examples(
    episode: Episode, episode_id: str | None = None, *, min_subtasks: int = 2
) -> Iterator[DownExample]:
    """The DOWN calls of one episode at non-root nodes whose reply has >= ``min_subtasks``.

    A reply that is not a subtask list counts as none. (A plan is learned from two or more
    subtasks; an audit replays every DOWN call with ``min_subtasks=0``.)

    The observation is the latest one before the call: the text of the last ``action`` before it
    (the episode's first prompt before any step), with the valid actions the next step was
    chosen from (nothing changes the state between the call and that step).
    """
    events = episode.events
    valid_after: list[tuple[str, ...] | None] = [None] * len(events)
    following: tuple[str, ...] | None = None
    for i in range(len(events) - 1, -1, -1):
        event = events[i]
        if isinstance(event, Action):
            following = tuple(event.valid_actions)
        valid_after[i] = following
    tasks: dict[str, str] = {}
    text: str | None = None
    before: tuple[str, ...] = ()
    for i, event in enumerate(events):
        if isinstance(event, NodePush):
            tasks[event.node_id] = event.task
        elif isinstance(event, Action):
            text, before = event.observation, tuple(event.valid_actions)
        elif isinstance(event, LLMCall):
            if text is None and event.prompt_kind == "init":
                request = episode.request(event)
                text = first_observation(
                    next((m.content for m in reversed(request) if m.role == "user"), "")
                )
            subtasks = _reply_subtasks(event)
            if event.prompt_kind != "down" or not event.depth or len(subtasks) < min_subtasks:
                continue
            if event.parsed is None:
                continue
            task = tasks.get(event.node_id or "")
            if not task or text is None:
                continue
            valid = valid_after[i] if valid_after[i] is not None else before
            yield DownExample(
                episode_id=episode_id or episode.start.episode_id,
                success=episode.success,
                task=task,
                subtasks=subtasks,
                observation=Observation(text=text, valid_actions=valid or ()),
                call_id=event.call_id,
                depth=event.depth,
            )


_OBSERVATION_HEADER = re.compile(r"(?im)^.*observation:[ \t]*$")
_PROMPT_TAIL = re.compile(r"(?m)^(now you need|goal:|your current task:)", re.IGNORECASE)


def first_observation(prompt: str) -> str:
    r"""The observation part of an episode's first prompt (the env's text, as later steps give it).

    The text after the prompt's last line ending in ``observation:``, up to its goal or task
    line; a prompt without that header is returned up to its task line.

    >>> first_observation("Rules: you are robot1.\nHere is the observation:\nrobot1 is at sink1"
    ...                   "\n\nGoal: lunch\nYour current task: lunch")
    'robot1 is at sink1'
    """
    headers = list(_OBSERVATION_HEADER.finditer(prompt))
    body = prompt[headers[-1].end() :] if headers else prompt
    tail = _PROMPT_TAIL.search(body)
    return (body[: tail.start()] if tail else body).strip()


def _reply_subtasks(call: LLMCall) -> tuple[str, ...]:
    value = (call.parsed or {}).get("subtasks")
    if not isinstance(value, list) or not all(isinstance(s, str) for s in value):
        return ()
    return tuple(value)


def episode_down_examples(episodes: Iterable[Episode]) -> Iterator[DownExample]:
    """:func:`down_examples` of many episodes; a repeated episode id gets ``@2``, ``@3``..."""
    seen: Counter[str] = Counter()
    for episode in episodes:
        start = episode.start.episode_id
        seen[start] += 1
        yield from down_examples(episode, start if seen[start] == 1 else f"{start}@{seen[start]}")


def _template(untyped: IdMatcher, text: str, slots: Mapping[str, str]) -> tuple[str, str] | None:
    """``(surface template, canonical key)`` of ``text`` with ids replaced by slot names.

    ``None`` when the text has braces or the surface and the key do not name the same slots in
    the same order (so a reused subtask never carries an id that was not bound).
    """
    scanned = untyped.scan(text)
    if "{" in text or "}" in text or scanned.key.count("#") != len(scanned.occurrences):
        return None
    names = [slots[i] for i in scanned.occurrences]
    lower = text.lower()
    if len(lower) != len(text):
        text = lower
    parts: list[str] = []
    seen: list[str] = []
    position = 0
    for match in untyped.regex.finditer(lower):
        if match.end() > match.start():
            seen.append(slots.get(match.group(0), ""))
            parts += [text[position : match.start()], "{" + seen[-1] + "}"]
            position = match.end()
    parts.append(text[position:])
    if seen != names:
        return None
    return "".join(parts), fill_slots(scanned.key, names)


def _binders(
    scene: Scene, untyped: IdMatcher, slot: str, target: str, bound: Mapping[str, str]
) -> set[str]:
    """Every binder that picks out exactly ``target`` for ``slot`` in this scene."""
    found: set[str] = set()
    match = next((m for m in untyped.regex.finditer(target) if m.group(0) == target), None)
    if match is not None and scene.by_type.get(match.group(untyped.syntax.type_group)) == {target}:
        found.add(f"only:{match.group(untyped.syntax.type_group)}")
    names = {i: s for s, i in bound.items()} | {target: slot}
    for key, occurrences in scene.facts.items():
        for ids in occurrences:
            if target not in ids or not set(ids) <= names.keys():
                continue
            binder = "fact:" + fill_slots(key, [names[i] for i in ids])
            if scene.resolve(binder, slot, bound) == {target}:
                found.add(binder)
    return found


@dataclass(slots=True)
class _PlanGroup:
    episodes: set[str] = field(default_factory=set)
    surfaces: Counter[tuple[str, ...]] = field(default_factory=Counter)
    binders: list[set[str]] | None = None
    conditions: set[str] | None = None
    examples: list[PlanExample] = field(default_factory=list)

    def add(self, example: DownExample, learned: _Learned) -> None:
        self.episodes.add(example.episode_id)
        self.surfaces[learned.surface] += 1
        self.binders = (
            learned.binders
            if self.binders is None
            else [old & new for old, new in zip(self.binders, learned.binders, strict=True)]
        )
        self.conditions = (
            learned.conditions if self.conditions is None else self.conditions & learned.conditions
        )
        self.examples.append(PlanExample(example.episode_id, example.task, example.subtasks))


def learn_plans(
    examples: Iterable[DownExample],
    ids: IdSyntax,
    settings: LearningSettings = DEFAULT_LEARNING,
    *,
    stats: Counter[str] | None = None,
) -> RuleLibrary:
    """Learn plan rules from DOWN examples; a library holding only ``plans`` (see the module).

    Args:
        examples: E.g. ``episode_down_examples(read_episodes([run_dir]))``.
        ids: The env's id syntax.
        settings: ``typed_ids`` (parent task keys keep the ids' types), ``min_episodes``
            (leave out plans supported by fewer successful episodes) and ``max_examples``
            (examples kept per plan); the other fields are the leaf learner's.
        stats: Counts are added here (``plan_*`` keys) when given.
    """
    counts = stats if stats is not None else Counter()
    matcher, untyped = IdMatcher(ids, typed=settings.typed_ids), IdMatcher(ids, typed=False)
    groups: dict[tuple[str, int, tuple[str, ...]], _PlanGroup] = {}
    for example in examples:
        counts["plan_down_calls"] += 1
        if not example.success:
            counts["plan_skipped_failed_episode"] += 1
            continue
        learned = _generalise(example, matcher, untyped)
        if isinstance(learned, str):
            counts[f"plan_rejected_{learned}"] += 1
            continue
        counts["plan_kept_calls"] += 1
        groups.setdefault(learned.key, _PlanGroup()).add(example, learned)
    plans: list[PlanRule] = []
    for (task_key, parents, keys), group in groups.items():
        if len(group.episodes) < settings.min_episodes:
            counts["plans_below_min_episodes"] += 1
            continue
        if group.binders and not all(group.binders):
            counts["plans_unbindable"] += 1
            continue
        surface = min(group.surfaces, key=lambda s: (-group.surfaces[s], s))
        plans.append(
            PlanRule(
                task_key=task_key,
                parents=parents,
                subtasks=surface,
                keys=keys,
                binders=tuple(tuple(sorted(b)) for b in group.binders or ()),
                conditions=tuple(sorted(group.conditions or ())),
                support=len(group.episodes),
                episodes=tuple(sorted(group.episodes)),
                examples=tuple(sorted(group.examples)[: settings.max_examples]),
            )
        )
    counts["plans"] = len(plans)
    recorded = LibrarySettings(
        id_pattern=ids.pattern, id_type_group=ids.type_group, typed_ids=settings.typed_ids
    )
    return RuleLibrary((), settings=recorded, stats=dict(counts), plans=plans)


class _Learned(NamedTuple):
    """What one example teaches."""

    key: tuple[str, int, tuple[str, ...]]
    """(task key, parent ids, subtask keys): the plan's identity."""
    surface: tuple[str, ...]
    binders: list[set[str]]
    conditions: set[str]


def _generalise(example: DownExample, matcher: IdMatcher, untyped: IdMatcher) -> _Learned | str:
    """What one example teaches, or why it cannot be learned from (the rejection reason)."""
    task = matcher.scan(example.task)
    if not task.key or not task.occurrences:
        return "no_ids"
    slots = {i: f"P{n}" for n, i in enumerate(task.ids)}
    free: list[str] = []
    for subtask in example.subtasks:
        for i in untyped.scan(subtask).ids:
            if i not in slots:
                slots[i] = f"F{len(free)}"
                free.append(i)
    made = [_template(untyped, s, slots) for s in example.subtasks]
    templates = [t for t in made if t is not None]
    if len(templates) != len(made) or not all(key for _, key in templates):
        return "text"
    if not all("{" in key for _, key in templates):
        return "idfree_subtask"  # nothing would tie that subtask to a new observation
    scene = Scene(example.observation, untyped)
    bound = {f"P{n}": i for n, i in enumerate(task.ids)}
    binders: list[set[str]] = []
    for n, target in enumerate(free):
        binders.append(_binders(scene, untyped, f"F{n}", target, bound))
        bound[f"F{n}"] = target
    key = (task.key, len(task.ids), tuple(k for _, k in templates))
    return _Learned(key, tuple(s for s, _ in templates), binders, scene.conditions(bound))


@dataclass(frozen=True, slots=True)
class _Bound:
    subtasks: tuple[str, ...]
    bindings: dict[str, str]
    binders: dict[str, str]


class PlanGrounder:
    """Reuses a library's plan rules for new non-leaf subtasks; satisfies :class:`core.Planner`.

    Args:
        library: A library with ``plans`` (plain rules are ignored).
        ids: The env's id syntax.
        min_support: The support gate ``m``: plans seen in fewer episodes never fire.
    """

    def __init__(self, library: RuleLibrary, ids: IdSyntax, *, min_support: int = 2) -> None:
        if min_support < 1:
            raise ConfigError(f"min_support must be >= 1, got {min_support}")
        self.library = library
        self.min_support = min_support
        self._matcher = IdMatcher(ids, typed=library.settings.typed_ids)
        self._untyped = IdMatcher(ids, typed=False)

    @property
    def name(self) -> str:
        return NAME

    def plan(self, subtask: str, observation: Observation) -> PlanDecision:
        """A decomposition of ``subtask`` to reuse in this observation, or an abstention."""
        task = self._matcher.scan(subtask)
        details: dict[str, Any] = {"task_key": task.key}
        if not task.occurrences:
            return self._abstain("no_ids", details)
        rules = self.library.plans_for(task.key)
        if not rules:
            return self._abstain("no_plan", details)
        parents = len(task.ids)
        eligible = [r for r in rules if r.support >= self.min_support and r.parents == parents]
        if not eligible:
            details["best_support"] = max(r.support for r in rules)
            return self._abstain("below_support", details)
        scene = Scene(observation, self._untyped)
        outcomes: dict[str, list[PlanRule]] = {"unbound": [], "state_differs": [], "unseen_id": []}
        found: dict[tuple[str, ...], tuple[PlanRule, _Bound]] = {}
        for rule in eligible:
            bound = _bind(rule, task.ids, scene)
            if bound is None:
                outcomes["unbound"].append(rule)
            elif not set(bound.bindings.values()) <= scene.seen:
                outcomes["unseen_id"].append(rule)
            elif not all(scene.holds(c, bound.bindings) for c in rule.conditions):
                outcomes["state_differs"].append(rule)
            else:
                found.setdefault(bound.subtasks, (rule, bound))
        if len(found) > 1:
            details["candidates"] = sorted(r.id for r, _ in found.values())
            return self._abstain("ambiguous", details)
        if not found:
            reason = next(r for r in ("unseen_id", "state_differs", "unbound") if outcomes[r])
            details["rules"] = sorted(r.id for r in outcomes[reason])
            return self._abstain(reason, details)
        rule, bound = next(iter(found.values()))
        details |= {"bindings": bound.bindings, "binders": bound.binders}
        return PlanDecision(
            subtasks=bound.subtasks,
            planner=NAME,
            reason="fired",
            rule_id=rule.id,
            support=rule.support,
            details=details,
        )

    def _abstain(self, reason: str, details: dict[str, Any]) -> PlanDecision:
        return PlanDecision(subtasks=(), planner=NAME, reason=reason, details=details)


def _bind(rule: PlanRule, parents: Sequence[str], scene: Scene) -> _Bound | None:
    """Bind every slot of ``rule``: each free slot's binders must all find the same one id."""
    bindings = {f"P{n}": i for n, i in enumerate(parents)}
    used: dict[str, str] = {}
    for n, binders in enumerate(rule.binders):
        slot = f"F{n}"
        picks: set[str] = set()
        for binder in binders:
            found = scene.resolve(binder, slot, bindings)
            if len(found) != 1:
                return None
            picks |= found
        if len(picks) != 1:
            return None
        bindings[slot] = picks.pop()
        used[slot] = binders[0]
    subtasks = tuple(
        SLOT.sub(lambda m: bindings[f"{m.group(1)}{m.group(2)}"], template)
        for template in rule.subtasks
    )
    return _Bound(subtasks=subtasks, bindings=bindings, binders=used)
