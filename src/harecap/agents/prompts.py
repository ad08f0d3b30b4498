"""Prompt packs: the text ReCAP and the baselines send, rendered from Jinja templates.

A pack is one environment's wording (Robotouille synchronous, Robotouille asynchronous, ALFWorld).
Templates live in ``templates/`` (package data): ``<env>/`` holds what differs per environment,
``common/`` what every pack shares. Rendering is pure: a :class:`Prompt` value in, text out.
Undefined template variables are errors (``StrictUndefined``). Packs are entries of
:data:`PACKS`; another distribution adds one through the ``harecap.packs`` entry point group,
with its own templates (``PackInfo.templates``) and demo (``PackInfo.demo``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, Literal

import jinja2

from harecap.agents.config import PackName
from harecap.core import EnvName, Message, Observation
from harecap.errors import ConfigError
from harecap.registry import Registry

PromptKind = Literal[
    "init", "down", "leaf_up", "leaf_judge_done", "nonleaf_up", "nonleaf_judge_done", "fail"
]
"""The ReCAP prompts that ask the model for a plan (``retry`` re-sends one of them)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Prompt:
    """What to ask the model next, before rendering: the kind and the facts it shows."""

    kind: PromptKind
    task: str
    """The current task: the node the prompt addresses."""
    observation: Observation | None = None
    """Shown in ``init``, leaf returns and ``fail``; ``None`` elsewhere."""
    done: str | None = None
    """The child task that just completed (returns)."""
    think: str = ""
    """The addressed node's latest think (returns and ``fail``)."""
    subtasks: tuple[str, ...] = ()
    """Remaining subtasks (``leaf_up``/``nonleaf_up``) or the full list (``fail``)."""
    failed: str | None = None
    """The single subtask that was not a valid action (``fail``)."""
    max_depth: bool = False
    """``down`` at the depth limit: ask for one valid action."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PackInfo:
    """Facts about a pack that change the agent's behaviour, not only its words."""

    name: PackName
    env: EnvName
    directory: str
    """The template folder with this pack's own templates."""
    templates: str = "harecap.agents"
    """The package whose ``templates/`` folder holds ``directory`` (a plugin's own package);
    what the pack does not write itself comes from harecap's ``common/`` templates."""
    demo: str = ""
    """A plugin pack's one-shot demo: ``package:file.json`` in harecap's demo file format
    (``harecap.demos``); empty: harecap's own demos."""
    asynchronous: bool = False
    rule_reminder: bool = False
    """The pack has a rule reminder (the original Robotouille agent; ALFWorld's has none)."""
    original_root_fail: Literal["target_root", "crash"] = "target_root"
    """What the original code does on a failed grounding at the root."""
    substring_driver: bool = False
    """The original driver maps the chosen string to the first valid action inside it."""
    server_trim_drops_init: bool = False
    """The original's trim after a context refusal deletes the initial prompt too (Robotouille);
    harecap keeps it pinned, a logged deviation."""
    thought_feedback: bool = False
    """A baseline's reply with a thought and no action gets the ``thought_ok`` answer (ALFWorld)
    instead of the step error."""
    root_task_pattern: str | None = None
    """Where ReCAP reads its root task: group 1 of this regex in the first observation
    (ALFWorld's ``Your task is to: ...``); ``None``: the goal as given."""
    parent_name: str = "the parent task"

    def root_task(self, goal: str, observation: Observation) -> str:
        """The root task ReCAP states: the goal, or the task the pattern reads in the observation.

        The original ALFWorld code matches ``Your task is to: <letters and spaces>``, which stops
        at the period that ends the task; without a match the goal stands, its period dropped.

        >>> start = Observation(text="A room. Your task is to: put a mug in desk.")
        >>> alfworld, sync = PACKS.get("alfworld"), PACKS.get("robotouille_sync")
        >>> alfworld.root_task("g", start), sync.root_task("g", start)
        ('put a mug in desk', 'g')
        """
        if self.root_task_pattern is None:
            return goal
        found = re.search(self.root_task_pattern, observation.text)
        return found.group(1).strip() if found else goal.strip().removesuffix(".")


_BUILTIN_PACKS = (
    PackInfo(
        name="robotouille_sync",
        env="robotouille",
        directory="robotouille",
        rule_reminder=True,
        substring_driver=True,
        server_trim_drops_init=True,
    ),
    PackInfo(
        name="robotouille_async",
        env="robotouille",
        directory="robotouille",
        asynchronous=True,
        rule_reminder=True,
        substring_driver=True,
        server_trim_drops_init=True,
    ),
    PackInfo(
        name="alfworld",
        env="alfworld",
        directory="alfworld",
        original_root_fail="crash",
        thought_feedback=True,
        root_task_pattern=r"Your\stask\sis\sto:\s*([a-zA-Z\s]+)",
        parent_name="the previous stage",
    ),
)

PACKS: Registry[PackInfo] = Registry("prompt pack", "harecap.packs", PackInfo)
"""Every prompt pack, by name: harecap's own and those of the ``harecap.packs`` entry points."""
for _pack in _BUILTIN_PACKS:
    PACKS.add(_pack.name, _pack)

PACK_NAMES: tuple[PackName, ...] = tuple(p.name for p in _BUILTIN_PACKS)
"""harecap's own packs."""


def root_task(goal: str, observation: Observation, env: EnvName) -> str:
    """The root task ReCAP states in one of harecap's own envs (:meth:`PackInfo.root_task`).

    >>> root_task("g", Observation(text="Your task is to: heat an egg."), "alfworld")
    'heat an egg'
    """
    info = next(p for p in _BUILTIN_PACKS if p.env == env)
    return info.root_task(goal, observation)


def _environment(templates: str) -> jinja2.Environment:
    loader: jinja2.BaseLoader = jinja2.PackageLoader("harecap.agents", "templates")
    if templates != "harecap.agents":
        loader = jinja2.ChoiceLoader([jinja2.PackageLoader(templates, "templates"), loader])
    return jinja2.Environment(
        loader=loader,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


class PromptPack:
    """Renders one pack's prompts.

    ``extra_rules`` adds the Robotouille rules harecap states beyond the official prompts (off
    by default; ALFWorld has none).

    >>> pack = PromptPack("alfworld")
    >>> print(pack.render(Prompt(kind="down", task="go to desk 1")))
    OK.
    <BLANKLINE>
    Your current task: go to desk 1
    <BLANKLINE>
    Give the list of subtasks for the current task.
    """

    def __init__(self, name: PackName, *, extra_rules: bool = False) -> None:
        self.info = PACKS.get(name)
        self._env = _environment(self.info.templates)
        self._env.globals.update(
            asynchronous=self.info.asynchronous,
            parent_name=self.info.parent_name,
            pack_dir=self.info.directory,
            extra_rules=extra_rules,
        )
        self.extra_rules = extra_rules
        """Whether the Robotouille rules include harecap's additions (see ``docs/agents.md``)."""

    @property
    def name(self) -> PackName:
        return self.info.name

    def _render(self, template: str, **values: Any) -> str:
        own = f"{self.info.directory}/{template}.j2"
        chosen = self._env.select_template([own, f"common/{template}.j2"])
        return chosen.render(**values).removesuffix("\n")

    def has(self, template: str) -> bool:
        """True if the pack has ``template`` (its own or a common one)."""
        names = {f"{self.info.directory}/{template}.j2", f"common/{template}.j2"}
        return bool(names & set(self._env.list_templates()))

    def observation(self, observation: Observation) -> str:
        """The observation as the pack shows it.

        Robotouille: a header, then the env's text (which lists the valid actions). ALFWorld: the
        text, then ``Valid Actions:`` and one action per line.
        """
        return self._render(
            "observation", text=observation.text, valid_actions=observation.valid_actions
        )

    def render(self, prompt: Prompt) -> str:
        """The text of a plan prompt: its kind's template over its fields, the observation shown."""
        observation = None if prompt.observation is None else self.observation(prompt.observation)
        facts = {f.name: getattr(prompt, f.name) for f in fields(prompt)}  # shallow: no copies
        return self._render(prompt.kind, **{**facts, "observation": observation})

    def rules(self) -> str:
        """The environment's rules as the initial prompt states them."""
        return self._render("rules")

    def rule_reminder(self) -> str:
        """The block prefixed to a prompt every ``rule_reminder_every`` iterations."""
        if not self.info.rule_reminder:
            raise ConfigError(f"prompt pack {self.name!r} has no rule reminder")
        return self._render("rule_reminder")

    def json_error(self) -> str:
        """The message appended after a reply that is not JSON."""
        return self._render("json_error")

    def schema_error(self, error: str) -> str:
        """The message appended after JSON that is not a plan (a logged deviation)."""
        return self._render("schema_error", error=error)

    def demo(self, messages: Sequence[Message]) -> str:
        """A one-shot demo conversation flattened into the text of ONE user message."""
        return self._render("demo", messages=messages)

    def synthetic_think(self, task: str, action: str) -> str:
        """The think of the synthetic reply injected when a grounder fires."""
        return self._render("synthetic_think", task=task, action=action)

    def synthetic_plan_think(self, task: str, subtasks: Sequence[str]) -> str:
        """The think of the synthetic reply injected when a planner reuses a decomposition.

        >>> pack = PromptPack("alfworld")
        >>> pack.synthetic_plan_think("clean a mug", ["go to sink 1", "clean mug 1"])[:45]
        'I break the task clean a mug into the 2 steps'
        """
        return self._render("synthetic_plan_think", task=task, subtasks=list(subtasks))

    def template(self, name: str, **values: Any) -> str:
        """Render any template of the pack by name (the baselines' templates, for instance)."""
        return self._render(name, **values)
