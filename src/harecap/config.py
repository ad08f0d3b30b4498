"""Run configuration: puts together the config sections that live next to each component.

A run is described by one YAML file (see ``configs/``) plus ``--set a.b=value`` overrides::

    method: harecap
    env: {kind: robotouille}
    suite: {name: robotouille/synchronous}
    model: {kind: openai, base_url: "http://localhost:8000/v1", model: Qwen/Qwen3.5-27B}
    agent: {kind: recap, prompt_pack: robotouille_sync}
    grounder: {kind: exact+rules, library: rules/robotouille-sync.json, min_support: 2}

:func:`load_config` validates it into a frozen :class:`RunConfig`; a misspelt key is an error that
names the path to the key. :func:`config_hash` identifies the experiment a config describes
(resuming a run directory requires the same hash).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from harecap.agents.config import AgentConfig
from harecap.agents.registry import AGENTS
from harecap.envs import ENVS, AlfworldEnvConfig, Budget, EnvConfig, RobotouilleEnvConfig
from harecap.errors import ConfigError
from harecap.llm.config import ModelConfig
from harecap.merge import apply_overrides, recursive_merge
from harecap.rules.factory import GrounderConfig, kind_uses_library
from harecap.schema import covers, dotted, error_path
from harecap.sim.config import SimConfig

__all__ = [
    "AlfworldEnvConfig",
    "EnvConfig",
    "GrounderConfig",
    "LimitsConfig",
    "ModelConfig",
    "RobotouilleEnvConfig",
    "RunConfig",
    "RunModelConfig",
    "SimConfig",
    "SuiteConfig",
    "config_from_data",
    "config_hash",
    "load_config",
]


def _model_tag(value: Any) -> str:
    kind = value.get("kind") if isinstance(value, Mapping) else getattr(value, "kind", None)
    return "sim" if kind == "sim" else "server"


RunModelConfig = Annotated[
    Annotated[ModelConfig, Tag("server")] | Annotated[SimConfig, Tag("sim")],
    Discriminator(_model_tag),
]
"""The model of a run: ``kind: sim`` is harecap's simulated LLM (:class:`SimConfig`), any other
kind a real or scripted model (:class:`~harecap.llm.ModelConfig`)."""

Method = str
"""The method a run evaluates; reports group and pair runs by it: ``recap``, ``harecap`` (ReCAP
with a rule library), ``react``, ``cot``, or a plugin agent's kind."""
ExecutorKind = Literal["thread", "process", "ray"]
"""Where episodes are played: threads of one process, worker processes, or a Ray cluster."""


class _Config(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


# -- suite, limits, run ------------------------------------------------------------------------

_SHARD = re.compile(r"^\s*(\d+)\s*/\s*(\d+)\s*$")


class SuiteConfig(_Config):
    """Which tasks a run plays. Applied in this order: filters, seeds, limit, shard."""

    name: str
    """The suite, e.g. ``robotouille/synchronous``, ``robotouille/asynchronous``,
    ``alfworld/eval_out_of_distribution``."""
    tasks: tuple[str, ...] = ()
    """Shell-style globs on task ids; a task must match one (empty: all). ``--tasks``."""
    exclude: tuple[str, ...] = ()
    """Globs on task ids to leave out."""
    seeds: tuple[int, ...] = ()
    """Keep only tasks with these seeds (empty: all). Robotouille instances its tasks at any
    seed given here (other kitchen layouts of the same recipes; the evaluation seeds are 42, 84,
    ..., 420), e.g. a calibration set for ``grounder.certify`` that is not the evaluation."""
    limit: int | None = Field(default=None, ge=0)
    """Keep the first N tasks left after the filters. ``--limit``."""
    shard: str | None = None
    """``i/n``: play part i (from 1) of n round-robin parts, to split a run across machines.
    ``--shard``."""
    max_steps: int | None = Field(default=None, ge=1)
    """Override every task's step budget (``None``: the suite's budgets)."""
    budget: Budget | None = None
    """Robotouille's step-budget convention: ``recap`` (``optimal_steps`` x 4, x 3 for
    synchronous tasks 2, 4, 6; the default) or ``robotouille`` (x 1.5, the Robotouille paper)."""

    @field_validator("shard")
    @classmethod
    def _shard_syntax(cls, value: str | None) -> str | None:
        if value is None:
            return None
        match = _SHARD.match(value)
        if match is None or not 1 <= int(match.group(1)) <= int(match.group(2)):
            raise ValueError(f"write the shard as i/n with 1 <= i <= n, e.g. 1/4; got {value!r}")
        return f"{int(match.group(1))}/{int(match.group(2))}"


class LimitsConfig(_Config):
    """Caps enforced by the runner; the per-episode call cap is the agent's ``max_calls``."""

    max_calls: None = None
    """Not a setting: the one per-episode call cap is ``agent.max_calls``, and a value here is
    refused with that advice. The key stays so that run directories written before keep loading
    and keep their config hash."""
    max_tokens: int | None = Field(default=None, ge=1)
    """Prompt plus completion tokens allowed in one episode (checked before each call)."""
    run_max_calls: int | None = Field(default=None, ge=1)
    """Stop scheduling new episodes once the run (all sessions) made this many calls; the rest
    are recorded as ``not_run`` and a resume with a higher cap plays them."""
    run_max_tokens: int | None = Field(default=None, ge=1)
    """Same, for prompt plus completion tokens."""

    @field_validator("max_calls", mode="before")
    @classmethod
    def _one_call_cap(cls, value: object) -> object:
        if value is not None:
            raise ValueError(
                "not a setting: the per-episode call cap is agent.max_calls; set that instead"
            )
        return value


class RunConfig(_Config):
    """Everything that defines a run: method, env, tasks, model, agent, grounder and limits."""

    method: Method
    """What the run evaluates: ``recap``, ``harecap`` (ReCAP with a rule library), ``react`` or
    ``cot``. Reports pair each method with the ``recap`` run of the same suite and model. When
    omitted it follows from the agent and grounder (a ReCAP agent with rules is ``harecap``), so
    the ReCAP and HaReCAP presets differ in their grounder line only."""
    label: str = ""
    """Name of the run in reports; empty: the method, plus ``s=<min_support>`` for HaReCAP."""
    env: EnvConfig
    suite: SuiteConfig
    model: RunModelConfig
    agent: AgentConfig
    grounder: GrounderConfig = GrounderConfig()
    limits: LimitsConfig = LimitsConfig()
    workers: int = Field(default=1, ge=1)
    """Episodes played at once; ``model.max_concurrency`` bounds their requests in flight."""
    executor: ExecutorKind | None = None
    """``thread``, ``process`` or ``ray`` (docs/running.md); None: ``process`` for ALFWorld with
    several workers, else ``thread``."""
    ray_address: str | None = None
    """The Ray cluster of ``executor: ray`` (``host:port``); None: ``$RAY_ADDRESS``, else a local
    cluster started for the run."""
    sample_index: int = Field(default=0, ge=0)
    """Index of the first repetition (part of the response-cache key, so a new index samples
    anew)."""
    repeats: int = Field(default=1, ge=1)
    """Play every task this many times, with sample indices ``sample_index ..``."""

    @model_validator(mode="before")
    @classmethod
    def _derive_method(cls, data: Any) -> Any:
        if not isinstance(data, Mapping) or "method" in data:
            return data
        agent_kind = _kind_of(data.get("agent"))
        if agent_kind == "recap":
            rules = kind_uses_library(_kind_of(data.get("grounder")) or "none")
            return {**data, "method": "harecap" if rules else "recap"}
        if isinstance(agent_kind, str) and agent_kind in AGENTS:
            return {**data, "method": agent_kind}
        return data  # the agent's own validation names the problem

    @field_validator("method")
    @classmethod
    def _known_method(cls, method: str) -> str:
        known = ("recap", "harecap", *(k for k in AGENTS.names() if k != "recap"))
        if method not in known:
            raise ValueError(f"unknown method {method!r}; known: {', '.join(known)}")
        return method

    @model_validator(mode="before")
    @classmethod
    def _one_reply_length(cls, data: Any) -> Any:
        if not isinstance(data, Mapping):
            return data
        return reply_length_agreed(data)

    @model_validator(mode="after")
    def _consistent(self) -> RunConfig:
        needed = "recap" if self.method == "harecap" else self.method
        if self.agent.kind != needed:
            raise ValueError(
                f"method {self.method!r} needs agent.kind {needed!r}, got {self.agent.kind!r}"
            )
        uses_rules = self.grounder.uses_library
        if self.method == "harecap" and not uses_rules:
            raise ValueError(
                "method 'harecap' needs a rule library: grounder.kind 'rules' or 'exact+rules'"
            )
        if self.method != "harecap" and uses_rules:
            raise ValueError(
                f"grounder.kind {self.grounder.kind!r} uses rules: set method: harecap"
            )
        if not self.suite.name.startswith(f"{self.env.kind}/"):
            raise ValueError(
                f"suite.name {self.suite.name!r} is not a suite of env.kind {self.env.kind!r} "
                f"(write {self.env.kind}/<suite>)"
            )
        env = ENVS.get(self.env.kind)
        if self.suite.budget is not None and not env.budgets:
            raise ValueError("suite.budget is a Robotouille setting; use suite.max_steps")
        pack = self.agent.prompt_pack
        if pack not in env.packs:
            raise ValueError(
                f"agent.prompt_pack {pack!r} does not fit env.kind {self.env.kind!r} "
                f"(its packs: {', '.join(env.packs)})"
            )
        if self.model.json_mode is None:  # the official ReCAP request asks for JSON mode
            json_mode = AGENTS.get(self.agent.kind).json_mode
            resolved = self.model.model_copy(update={"json_mode": json_mode})
            object.__setattr__(self, "model", resolved)
        return self

    @property
    def display_label(self) -> str:
        """The label reports use (:attr:`label`, or one derived from the method)."""
        if self.label:
            return self.label
        if self.method == "harecap":
            plans = " +plans" if self.grounder.plan_reflexes else ""
            return f"harecap s={self.grounder.min_support}{plans}"
        return self.method


def reply_length_agreed(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """Make ``agent.max_generation_tokens`` and ``model.max_tokens`` one value (pure).

    The longest reply the server may send (``model.max_tokens``) is the room the agent's token
    budget keeps for it (``agent.max_generation_tokens``). The one given sets the other; both
    given and different is an error that says which one to set.

    >>> data = {"model": {"kind": "openai", "max_tokens": 512}, "agent": {"kind": "react"}}
    >>> reply_length_agreed(data)["agent"]
    {'kind': 'react', 'max_generation_tokens': 512}
    >>> data = {"model": {"kind": "openai"}, "agent": {"max_generation_tokens": 256}}
    >>> reply_length_agreed(data)["model"]
    {'kind': 'openai', 'max_tokens': 256}
    """
    model, agent = data.get("model"), data.get("agent")
    if _kind_of(model) == "sim":
        return data
    served, served_set = _explicit(model, "max_tokens")
    reserved, reserved_set = _explicit(agent, "max_generation_tokens")
    if served_set and reserved_set:
        if served is not None and served != reserved:
            raise ValueError(
                f"model.max_tokens={served} and agent.max_generation_tokens={reserved} disagree: "
                "the longest reply the server may send must be the room the token budget keeps "
                "for it. Set model.max_tokens only (agent.max_generation_tokens follows it)"
            )
        return data
    if served_set and served is not None and agent is not None:
        return {**data, "agent": _with(agent, "max_generation_tokens", served)}
    if reserved_set:
        return {**data, "model": _with(model or {}, "max_tokens", reserved)}
    return data


def _with(section: Any, key: str, value: Any) -> Any:
    """``section`` (a mapping or a config object) with ``key`` set to ``value``."""
    if isinstance(section, BaseModel):
        return section.model_copy(update={key: value})
    return {**section, key: value} if isinstance(section, Mapping) else section


def _explicit(section: Any, key: str) -> tuple[Any, bool]:
    """``(value, True)`` when ``section`` (a mapping or a config object) sets ``key`` itself."""
    if isinstance(section, Mapping):
        return section.get(key), key in section
    if isinstance(section, BaseModel):
        return getattr(section, key, None), key in section.model_fields_set
    return None, False


def _kind_of(section: Any) -> Any:
    if isinstance(section, Mapping):
        return section.get("kind")
    return getattr(section, "kind", None)


# -- loading -----------------------------------------------------------------------------------


def load_config(
    path: Path, overrides: Sequence[str] = (), *, updates: Mapping[str, Any] | None = None
) -> RunConfig:
    """Read a YAML run config and apply ``a.b=value`` overrides (values parsed as JSON).

    ``updates`` (nested plain values, e.g. from command-line flags) are merged in last.

    Raises:
        ConfigError: The file is missing or not YAML, an override is malformed, or the result
            is not a valid config (the message names the path to each bad key).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"{path}: cannot read the config: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte {e.start}); save the config as UTF-8"
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML: {e}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a run config must be a mapping of sections, got {data!r}")
    merged = recursive_merge(apply_overrides(_beside(data, path), overrides), updates or {})
    return config_from_data(merged, where=str(path), overrides=overrides)


def _beside(data: dict[str, Any], path: Path) -> dict[str, Any]:
    """``data`` with a relative ``grounder.library`` made relative to the config's folder.

    A path written in a config file means the file next to the config wherever the command
    runs; paths given with ``--set`` or ``--library`` stay relative to the current folder.
    """
    grounder = data.get("grounder")
    library = grounder.get("library") if isinstance(grounder, dict) else None
    if not isinstance(grounder, dict) or not isinstance(library, str) or not library:
        return data
    if Path(library).is_absolute():
        return data
    beside = os.path.normpath(path.parent / library)
    return {**data, "grounder": {**grounder, "library": beside}}


def config_from_data(
    data: Mapping[str, Any], *, where: str = "<config>", overrides: Sequence[str] = ()
) -> RunConfig:
    """Validate a config given as plain data.

    Raises:
        ConfigError: Each problem with the dotted path to its key, and the ``--set`` that gave
            the value when one of ``overrides`` did.
    """
    try:
        return RunConfig.model_validate(data)
    except ValidationError as e:
        validated = _as_validated(data)
        found = [
            (dotted(error_path(validated, err["loc"])) or "<top>", err["msg"]) for err in e.errors()
        ]
        named = {path for path, _ in found}
        problems = []
        for path, message in found:
            copied_from = _FOLLOWS.get(path)
            if copied_from and not _gives(data, path):
                if copied_from in named:
                    continue  # the bad value was copied there from the key already named
                path, message = copied_from, f"{message} (as {path}, which follows it)"
            given = [o for o in overrides if covers(o.partition("=")[0].strip(), path)]
            source = f" (from --set {given[-1]!r})" if given else ""
            problems.append(f"{path}: {message}{source}")
        raise ConfigError(f"{where}: invalid config:\n  " + "\n  ".join(problems)) from None


_FOLLOWS: Mapping[str, str] = {
    "agent.max_generation_tokens": "model.max_tokens",
    "model.max_tokens": "agent.max_generation_tokens",
}
"""Keys :func:`reply_length_agreed` fills from another when only that one is given."""


def _as_validated(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """``data`` with the copies :func:`reply_length_agreed` makes, as the errors' paths see it."""
    try:
        return reply_length_agreed(data)
    except (ValueError, TypeError):
        return data


def _gives(data: Mapping[str, Any], path: str) -> bool:
    """Whether ``data`` itself holds the dotted ``path`` (not a value copied there)."""
    section, _, key = path.partition(".")
    holder = data.get(section)
    return isinstance(holder, Mapping) and key in holder


# -- identity ----------------------------------------------------------------------------------

_NOT_IDENTITY: Mapping[str, tuple[str, ...]] = {
    "": ("workers", "executor", "ray_address"),
    "suite": ("tasks", "exclude", "seeds", "limit", "shard"),
    "limits": ("run_max_calls", "run_max_tokens"),
    "model": (
        "base_url",
        "api_key_env",
        "cache",
        "cache_dir",
        "max_concurrency",
        "timeout_s",
        "connect_timeout_s",
        "max_retries",
        "latency_s",
    ),
    # The library is identified by its content: the manifest's library_hash (sha256) is checked
    # on resume, so a library moved or copied elsewhere with the same content resumes.
    "grounder": ("library",),
}
"""Settings that choose which episodes run, or how, but not what an episode does: changing them
keeps a run directory resumable."""


_ADDED_LATER: Mapping[str, Mapping[str, Any]] = {
    "grounder": {"plan_reflexes": False},
    "model": {"rates.inline_steps": None, "rates.finish_left": None},
}
"""Settings added after run directories existed, with the value that does what the older code
did: at that value they are left out of the identity, so older run directories keep their hash
(they resume); any other value changes it. A dotted key names a setting nested in its section."""


def identity(cfg: RunConfig) -> dict[str, Any]:
    """The parts of a config that change what an episode does (what :func:`config_hash` hashes)."""
    data = cfg.model_dump(mode="json")
    for section, keys in _NOT_IDENTITY.items():
        target = data if not section else data.get(section, {})
        for key in keys:
            target.pop(key, None)
    if isinstance(cfg.model, SimConfig) and cfg.model.fitted_rates:
        data["model"]["fitted_rates"] = cfg.model.fitted_rates
    for section, defaults in _ADDED_LATER.items():
        for name, value in defaults.items():
            *path, key = name.split(".")
            target = data.get(section)
            for part in path:
                target = target.get(part) if isinstance(target, dict) else None
            if isinstance(target, dict) and key in target and target[key] == value:
                del target[key]
    return data


def config_hash(cfg: RunConfig) -> str:
    """A short hash of :func:`identity`: equal for configs that describe the same experiment.

    Task selection (filters, limit, shard), workers, executor, run-level caps and transport
    settings (server URL, cache, timeouts, concurrency) are left out, so a resume may change them.
    A fitted simulator profile's rates are in (``SimConfig.fitted_rates``): a refit makes its
    runs another config.
    """
    text = json.dumps(identity(cfg), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]
