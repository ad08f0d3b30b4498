"""Rules, the immutable rule library, and its versioned JSON file.

A library file is one JSON object: ``format``, ``version``, ``settings`` (how it was built),
``stats`` (what the builder saw) and ``rules``, one rule per line, sorted by task key then action
key, each rule's keys sorted. A changed rule is therefore one changed line in a diff. An optional
``plans`` list (plan reflexes, :mod:`harecap.rules.plans`) follows, written only when the library
has plan rules, so a file without plans reads and hashes as before. See ``docs/rules.md`` for the
field reference.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from harecap.core import IdSyntax
from harecap.errors import ConfigError, validation_summary
from harecap.files import JSONTextError, loads_json, write_atomic
from harecap.rules.plan_rule import PlanExample, PlanRule

FORMAT = "harecap-rule-library"
"""The ``format`` tag of every library file."""
LIBRARY_VERSION = 1
"""The library file version this module writes and reads."""


def rule_id(task_key: str, action_key: str) -> str:
    """Short content hash of a rule's keys: the same rule learned twice gets the same id.

    >>> rule_id("pick up bread#", "pick up bread# from table# using robot#")
    'b24ed1855477'
    """
    return hashlib.sha256(f"{task_key}\0{action_key}".encode()).hexdigest()[:12]


@dataclass(frozen=True, slots=True, kw_only=True)
class Rule:
    """One leaf-reflex rule: a canonical leaf task key grounds to a canonical action key."""

    task_key: str
    """Canonical leaf task, e.g. ``"pick up bread# from table#"``."""
    action_key: str
    """Canonical action, e.g. ``"pick up bread# from table# using robot#"``."""
    support: int
    """Distinct successful episodes in which this (task key, action key) pair was executed."""
    episodes: tuple[str, ...] = ()
    """The supporting episode ids, sorted (empty for hand-written rules)."""
    examples: tuple[tuple[str, str], ...] = ()
    """A few raw ``(task, action)`` pairs the rule was learned from."""
    binding: tuple[int, ...] | None = None
    """For order-aware grounding: the action placeholder position that held the id of each task
    placeholder, in every learned example; ``None`` when the examples disagree or are unknown."""
    checks: int = 0
    """Calibration: leaf calls on which the rule would have fired and the model's choice is known
    (``harecap rules calibrate``; 0: never calibrated)."""
    agree: int = 0
    """Calibration: of those, how many times the rule chose the model's action."""

    @property
    def id(self) -> str:
        """Content hash of the keys (:func:`rule_id`)."""
        return rule_id(self.task_key, self.action_key)


class LibrarySettings(BaseModel):
    """How a library was built; saved in the file so a library explains itself."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    env: str = ""
    """The environment the trajectories came from (``""`` when unknown or hand-written)."""
    id_pattern: str = ""
    """The id regex the keys were made with (:class:`harecap.core.IdSyntax`); ``""``: unknown."""
    id_type_group: int = 1
    typed_ids: bool = True
    """Keys keep each id's type (``bread#``, the paper); ``False``: every id is a bare ``#``, so
    a rule learned on one object type also fires on another (beyond the paper)."""
    type_words: bool = False
    """An id-free leaf task may name its objects by type word (``grab the cheese``): such a word
    stands for the one id of that type in the action (learning) or for an id of that type at
    the rule's bound position (grounding). ``False``: id-free leaves are never grounded (the
    paper)."""
    sources: tuple[str, ...] = ("llm", "exact_shortcut")
    """Which executed-action sources were learned from."""
    min_episodes: int = Field(default=1, ge=1)
    """Rules seen in fewer successful episodes were left out of the library."""
    max_examples: int = Field(default=3, ge=0)
    source_runs: tuple[str, ...] = ()
    """The run directories and leaf-event files, as given to the builder."""
    harecap_version: str = ""

    @property
    def id_syntax(self) -> IdSyntax | None:
        """The id syntax of the keys, or ``None`` if the library does not record one."""
        if not self.id_pattern:
            return None
        return IdSyntax(pattern=self.id_pattern, type_group=self.id_type_group)


class RuleLibrary:
    """An immutable set of rules, indexed by task key (a lookup, never a scan).

    >>> rule = Rule(task_key="cut onion#", action_key="cut onion# on board#", support=3)
    >>> lib = RuleLibrary([rule])
    >>> [r.action_key for r in lib.for_task("cut onion#")], lib.for_task("fry onion#")
    (['cut onion# on board#'], ())

    Raises:
        ConfigError: two rules have the same keys, or a support is negative.
    """

    __slots__ = ("_by_id", "_by_task", "_plans", "_plans_by_task", "_rules", "_settings", "_stats")

    def __init__(
        self,
        rules: Iterable[Rule],
        *,
        settings: LibrarySettings | None = None,
        stats: Mapping[str, int] | None = None,
        plans: Iterable[PlanRule] = (),
    ) -> None:
        ordered = tuple(sorted(rules, key=lambda r: (r.task_key, r.action_key)))
        by_task: dict[str, list[Rule]] = {}
        by_id: dict[str, Rule] = {}
        for rule in ordered:
            if rule.support < 0:
                raise ConfigError(f"rule {rule.id}: support must be >= 0, got {rule.support}")
            if not 0 <= rule.agree <= rule.checks:
                raise ConfigError(
                    f"rule {rule.id}: calibration needs 0 <= agree <= checks, got "
                    f"{rule.agree} of {rule.checks}"
                )
            if rule.id in by_id:
                raise ConfigError(
                    f"rule ({rule.task_key!r} -> {rule.action_key!r}) appears twice in the library"
                )
            by_id[rule.id] = rule
            by_task.setdefault(rule.task_key, []).append(rule)
        self._rules = ordered
        self._settings = settings or LibrarySettings()
        self._stats: Mapping[str, int] = MappingProxyType(dict(stats or {}))
        self._by_task: Mapping[str, tuple[Rule, ...]] = MappingProxyType(
            {
                key: tuple(sorted(group, key=lambda r: (-r.support, r.action_key)))
                for key, group in by_task.items()
            }
        )
        self._by_id: Mapping[str, Rule] = MappingProxyType(by_id)
        self._plans = tuple(sorted(plans, key=lambda p: (p.task_key, p.parents, p.keys)))
        plans_by_task: dict[str, list[PlanRule]] = {}
        plan_ids: set[str] = set()
        for plan in self._plans:
            if plan.support < 0:
                raise ConfigError(f"plan {plan.id}: support must be >= 0, got {plan.support}")
            if plan.id in plan_ids:
                raise ConfigError(f"plan ({plan.task_key!r} -> {plan.keys}) appears twice")
            if len(plan.subtasks) != len(plan.keys):
                raise ConfigError(
                    f"plan {plan.id}: {len(plan.subtasks)} subtasks but {len(plan.keys)} keys"
                )
            plan_ids.add(plan.id)
            plans_by_task.setdefault(plan.task_key, []).append(plan)
        self._plans_by_task: Mapping[str, tuple[PlanRule, ...]] = MappingProxyType(
            {
                key: tuple(sorted(group, key=lambda p: (-p.support, p.keys)))
                for key, group in plans_by_task.items()
            }
        )

    @property
    def rules(self) -> tuple[Rule, ...]:
        """Every rule, sorted by task key, then action key."""
        return self._rules

    @property
    def settings(self) -> LibrarySettings:
        """How the library was built."""
        return self._settings

    @property
    def stats(self) -> Mapping[str, int]:
        """Counts from construction (episodes read, events kept and rejected by reason)."""
        return self._stats

    @property
    def plans(self) -> tuple[PlanRule, ...]:
        """Every plan rule (plan reflexes), sorted by task key, then subtask keys."""
        return self._plans

    def plans_for(self, task_key: str) -> tuple[PlanRule, ...]:
        """The plan rules of one parent task key, highest support first (``()`` if none)."""
        return self._plans_by_task.get(task_key, ())

    def __repr__(self) -> str:
        return f"RuleLibrary({len(self._rules)} rules, {len(self._by_task)} task keys)"

    def __len__(self) -> int:
        return len(self.rules)

    def __iter__(self) -> Iterator[Rule]:
        return iter(self.rules)

    def for_task(self, task_key: str) -> tuple[Rule, ...]:
        """The rules for one task key, highest support first (``()`` if none)."""
        return self._by_task.get(task_key, ())

    def get(self, rule_id: str) -> Rule | None:
        """The rule with this id, or ``None``."""
        return self._by_id.get(rule_id)

    @property
    def task_keys(self) -> tuple[str, ...]:
        """The distinct task keys, sorted."""
        return tuple(sorted(self._by_task))

    def check_env(self, env: str, *, source: object, where: str) -> None:
        """Refuse to use the library on another env than the one it was learned on.

        Args:
            env: The env it is about to be used on (``""``: unknown, nothing to check).
            source: The library file, for the message.
            where: What holds ``env`` episodes, for the message (``"--env"``, a run folder).

        Raises:
            ConfigError: both envs are known and differ; the message names both.
        """
        mine = self.settings.env
        if env and mine and env != mine:
            raise ConfigError(
                f"{source} is a rule library of {mine}, but {where} is {env}: its ids and "
                f"actions cannot match; use a library learned from {env} runs (harecap rules "
                f"learn RUN_DIR -o LIB.json)"
            )

    def top(self, n: int) -> tuple[Rule, ...]:
        """The ``n`` rules of highest support (ties by task key, then action key)."""
        return tuple(sorted(self.rules, key=lambda r: (-r.support, r.task_key, r.action_key))[:n])

    def save(self, path: Path) -> None:
        """Write the library file atomically (:func:`harecap.files.write_atomic`)."""
        write_atomic(path, to_json(self))


MAX_COUNT = 10**12
"""The largest support, check or agreement count a library file may hold: far above any real
count, small enough that every score and bound stays a finite float."""

Count = Annotated[int, Field(ge=0, le=MAX_COUNT)]


class _RuleRecord(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    id: str
    task_key: str
    action_key: str
    support: int = Field(ge=0, le=MAX_COUNT)
    episodes: tuple[str, ...] = ()
    examples: tuple[tuple[str, str], ...] = ()
    binding: tuple[Count, ...] | None = None
    checks: int = Field(default=0, ge=0, le=MAX_COUNT)
    agree: int = Field(default=0, ge=0, le=MAX_COUNT)


class _PlanExampleRecord(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    episode: str
    task: str
    subtasks: tuple[str, ...]


def _binder(binder: str) -> str:
    """A plan's binder as the grounder reads it: ``only:<type>`` or ``fact:<template>``.

    A fact template names every id by its slot (a learned one has no ``#`` left).
    """
    kind, sep, body = binder.partition(":")
    if not sep or kind not in ("only", "fact"):
        raise ValueError(f"binder {binder!r} is neither only:<type> nor fact:<template>")
    if kind == "fact" and "#" in body:
        raise ValueError(
            f"binder {binder!r} has a '#': a fact binder names each id by its slot ({{F0}}, {{P1}})"
        )
    return binder


class _PlanRecord(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    id: str
    task_key: str
    parents: int = Field(ge=0, le=MAX_COUNT)
    subtasks: tuple[str, ...] = Field(min_length=1)
    keys: tuple[str, ...] = Field(min_length=1)
    binders: tuple[tuple[Annotated[str, AfterValidator(_binder)], ...], ...] = ()
    conditions: tuple[str, ...] = ()
    support: int = Field(ge=0, le=MAX_COUNT)
    episodes: tuple[str, ...] = ()
    examples: tuple[_PlanExampleRecord, ...] = ()


class _LibraryFile(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    format: Literal["harecap-rule-library"]
    version: Literal[1]
    settings: LibrarySettings
    stats: dict[str, Count] = Field(default_factory=dict)
    rules: list[_RuleRecord]
    plans: list[_PlanRecord] = Field(default_factory=list)


def _rule_record(rule: Rule) -> dict[str, Any]:
    record: dict[str, Any] = {
        "action_key": rule.action_key,
        "binding": None if rule.binding is None else list(rule.binding),
        "episodes": list(rule.episodes),
        "examples": [list(pair) for pair in rule.examples],
        "id": rule.id,
        "support": rule.support,
        "task_key": rule.task_key,
    }
    if rule.checks:  # calibration counts, written only for calibrated rules
        record["checks"] = rule.checks
        record["agree"] = rule.agree
    return record


def _plan_record(plan: PlanRule) -> dict[str, Any]:
    return {
        "binders": [list(b) for b in plan.binders],
        "conditions": list(plan.conditions),
        "episodes": list(plan.episodes),
        "examples": [
            {"episode": e.episode_id, "subtasks": list(e.subtasks), "task": e.task}
            for e in plan.examples
        ],
        "id": plan.id,
        "keys": list(plan.keys),
        "parents": plan.parents,
        "subtasks": list(plan.subtasks),
        "support": plan.support,
        "task_key": plan.task_key,
    }


def to_json(library: RuleLibrary) -> str:
    """The library as file text: fixed top-level order, sorted keys, one rule per line."""

    def dump(value: Any) -> str:
        return json.dumps(value, sort_keys=True, ensure_ascii=False)

    settings = json.dumps(
        library.settings.model_dump(mode="json"), sort_keys=True, indent=2, ensure_ascii=False
    ).replace("\n", "\n  ")
    stats = json.dumps(dict(library.stats), sort_keys=True, indent=2).replace("\n", "\n  ")
    rules = ",\n".join(f"    {dump(_rule_record(rule))}" for rule in library.rules)
    plans = ",\n".join(f"    {dump(_plan_record(plan))}" for plan in library.plans)
    plan_part = f',\n  "plans": [\n{plans}\n  ]' if plans else ""  # absent when no plans
    return (
        "{\n"
        f'  "format": {dump(FORMAT)},\n'
        f'  "version": {LIBRARY_VERSION},\n'
        f'  "settings": {settings},\n'
        f'  "stats": {stats},\n'
        f'  "rules": [{chr(10) + rules + chr(10) + "  " if rules else ""}]{plan_part}\n'
        "}\n"
    )


def load_library(path: Path) -> RuleLibrary:
    """Read and validate a library file.

    Raises:
        ConfigError: the file is missing, not JSON, not a rule library, of another version, or
            invalid; the message names the file and what is wrong.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(
            f"{path}: no such rule library; build one with `harecap rules learn`"
        ) from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot read the rule library: {e}") from None
    try:
        data = loads_json(text)
    except JSONTextError as e:
        at = "" if e.lineno is None else f" at line {e.lineno} column {e.colno}"
        raise ConfigError(
            f"{path}: not valid JSON{at} ({e.msg}); the rule "
            "library is corrupt: rebuild it with `harecap rules learn`"
        ) from None
    return from_data(data, where=str(path))


def from_data(data: Any, *, where: str = "<library>") -> RuleLibrary:
    """Validate a parsed library file (see :func:`load_library`)."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ConfigError(f'{where}: not a harecap rule library (expected "format": {FORMAT!r})')
    version = data.get("version")
    if version != LIBRARY_VERSION:
        raise ConfigError(
            f"{where}: rule library version {version!r} is not supported (this harecap reads "
            f"version {LIBRARY_VERSION}); rebuild it with `harecap rules learn`"
        )
    try:
        parsed = _LibraryFile.model_validate(data)
    except ValidationError as e:
        raise ConfigError(f"{where}: invalid rule library: {validation_summary(e)}") from None
    rules: list[Rule] = []
    for number, record in enumerate(parsed.rules):
        rule = Rule(
            task_key=record.task_key,
            action_key=record.action_key,
            support=record.support,
            episodes=record.episodes,
            examples=record.examples,
            binding=record.binding,
            checks=record.checks,
            agree=record.agree,
        )
        _check_record(f"{where}: rules[{number}]", record.id, rule.id, record)
        rules.append(rule)
    plans = [_plan(record, number, where) for number, record in enumerate(parsed.plans)]
    try:
        return RuleLibrary(rules, settings=parsed.settings, stats=parsed.stats, plans=plans)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None


def _plan(record: _PlanRecord, number: int, where: str) -> PlanRule:
    plan = PlanRule(
        task_key=record.task_key,
        parents=record.parents,
        subtasks=record.subtasks,
        keys=record.keys,
        binders=record.binders,
        conditions=record.conditions,
        support=record.support,
        episodes=record.episodes,
        examples=tuple(PlanExample(e.episode, e.task, e.subtasks) for e in record.examples),
    )
    _check_record(f"{where}: plans[{number}]", record.id, plan.id, record)
    return plan


def _check_record(what: str, stored: str, computed: str, record: _RuleRecord | _PlanRecord) -> None:
    """A record's id must be its keys' hash, and its episodes (if listed) its support."""
    if stored != computed:
        raise ConfigError(
            f"{what} has id {stored!r} but its keys hash to {computed!r} "
            "(the keys were edited by hand?)"
        )
    if record.episodes and len(record.episodes) != record.support:
        raise ConfigError(
            f"{what} ({computed}) has support {record.support} but lists "
            f"{len(record.episodes)} episodes"
        )
