"""The grounder setting of a run, and the factory that builds the grounder from it.

Grounder kinds are entries of :data:`GROUNDERS`; another distribution adds one through the
``harecap.grounders`` entry point group (a :class:`GrounderEntry`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from harecap.core import Grounder, IdSyntax, Planner
from harecap.errors import ConfigError
from harecap.registry import Registry
from harecap.rules.certify import CertifyPool
from harecap.rules.exact import ChainGrounder, ExactGrounder, NoGrounder
from harecap.rules.ground import RuleGrounder
from harecap.rules.library import RuleLibrary, load_library
from harecap.rules.plans import PlanGrounder
from harecap.rules.settings import Certification, GroundingSettings

GrounderKind = str
"""A name in :data:`GROUNDERS`. harecap's: ``none``: every leaf calls the model (ReCAP on
ALFWorld). ``exact``: ReCAP's exact-name shortcut (ReCAP on Robotouille). ``rules``: the rule
grounder alone (HaReCAP on ALFWorld). ``exact+rules``: the shortcut, then the rule grounder
(HaReCAP on Robotouille)."""


def kind_uses_library(kind: object) -> bool:
    """Whether a grounder kind, as written in a config, grounds with a rule library.

    >>> kind_uses_library("exact+rules"), kind_uses_library("exact"), kind_uses_library(None)
    (True, False, False)
    """
    return isinstance(kind, str) and kind in GROUNDERS and GROUNDERS.get(kind).uses_library


class CertifyConfig(BaseModel):
    """Fire only rules whose calibrated disagreement with the model is bounded (beyond the paper).

    >>> CertifyConfig().max_error, CertifyConfig().confidence
    (0.01, 0.95)
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    max_error: float = Field(default=0.01, ge=0.0, le=1.0)
    """The largest allowed upper bound on a rule's disagreement rate."""
    confidence: float = Field(default=0.95, gt=0.0, lt=1.0)
    """The one-sided confidence of the Clopper-Pearson bound."""
    pool: CertifyPool = "rule"
    """Whose calibration counts bound a rule: its own (``rule``), those of every rule writing
    the same action template (``action_key``), or the whole library's (``library``). A pooled
    bound holds for the pool's firings as a whole, not for each rule
    (:mod:`harecap.rules.certify`)."""


class GrounderConfig(BaseModel):
    """How leaves are grounded without a model call.

    >>> GrounderConfig(kind="exact+rules", library=Path("lib.json")).min_support
    2
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: GrounderKind = "none"
    """Which grounders run, in order (see :data:`GrounderKind`)."""
    library: Path | None = None
    """The rule library file; required by ``rules`` and ``exact+rules``, ignored otherwise.
    A relative path is resolved against ``base_dir`` of :func:`make_grounder`."""
    min_support: int = Field(default=2, ge=1)
    """Support gate ``m`` (paper: 1, 2 or 4)."""
    margin: float = Field(default=1.0, ge=0.0)
    """``lambda``: score gap needed between two candidates that name different actions."""
    order_aware: bool = False
    """Resolve same-type id orderings by the positions the rule's examples show (beyond the
    paper; off by default)."""
    shadow_rate: float = Field(default=0.0, ge=0.0, le=1.0)
    """Fraction of firings on which the agent also asks the model and records a ``shadow_check``
    (beyond the paper; 0 = off)."""
    shadow_seed: int = 0
    """Seed of the deterministic shadow sample."""
    certify: CertifyConfig | None = None
    """Fire a rule only when its calibration counts (``harecap rules calibrate``) bound its
    disagreement with the model by ``max_error`` at ``confidence`` (``None``: off)."""
    plan_reflexes: bool = False
    """Reuse the library's learned decompositions at new non-leaf nodes instead of their DOWN
    calls (plan reflexes, beyond the paper; off by default). Needs a rules kind."""

    @field_validator("kind")
    @classmethod
    def _known_kind(cls, kind: str) -> str:
        if kind not in GROUNDERS:
            raise ValueError(f"unknown grounder {kind!r}; known: {', '.join(GROUNDERS.names())}")
        return kind

    @property
    def settings(self) -> GroundingSettings:
        """The rule grounder's settings, as one value.

        >>> GrounderConfig(margin=0.5, certify=CertifyConfig()).settings.certify.max_error
        0.01
        """
        certify = self.certify
        return GroundingSettings(
            min_support=self.min_support,
            margin=self.margin,
            order_aware=self.order_aware,
            certify=None
            if certify is None
            else Certification(
                max_error=certify.max_error, confidence=certify.confidence, pool=certify.pool
            ),
            shadow_rate=self.shadow_rate,
            shadow_seed=self.shadow_seed,
        )

    @property
    def uses_exact(self) -> bool:
        """The exact-name shortcut answers first (``exact``, ``exact+rules``)."""
        return GROUNDERS.get(self.kind).uses_exact

    @property
    def uses_library(self) -> bool:
        """A rule library grounds the leaves the shortcut leaves (``rules``, ``exact+rules``)."""
        return GROUNDERS.get(self.kind).uses_library

    @model_validator(mode="after")
    def _library_when_needed(self) -> GrounderConfig:
        if self.uses_library and self.library is None:
            raise ValueError(f"grounder kind {self.kind!r} needs a library file (library: ...)")
        if self.plan_reflexes and not self.uses_library:
            raise ValueError(
                f"plan_reflexes needs a rule library: set grounder kind rules or exact+rules "
                f"with a library (kind is {self.kind!r})"
            )
        return self


def make_grounder(
    config: GrounderConfig, ids: IdSyntax, *, base_dir: Path | None = None, env: str = ""
) -> Grounder:
    """Build the grounder a config names; loads the library for the rule kinds.

    Args:
        config: The grounder setting.
        ids: The env's id syntax (e.g. ``harecap.envs.robotouille.ROBOTOUILLE_IDS``).
        base_dir: Folder that a relative ``config.library`` is relative to (default: as given).
        env: The env the grounder serves; a library learned on another env is refused.

    Raises:
        ConfigError: the library is missing or invalid, or was learned for another id syntax.
    """
    entry = GROUNDERS.get(config.kind)
    library = _library(config, base_dir, env) if entry.uses_library else None
    return entry.build(config, ids, library)


@dataclass(frozen=True, slots=True, kw_only=True)
class GrounderEntry:
    """One grounder kind of :data:`GROUNDERS`."""

    build: Callable[[GrounderConfig, IdSyntax, RuleLibrary | None], Grounder]
    """The grounder from the run's grounder config, the env's id syntax and (when
    ``uses_library``) the rule library, already loaded and checked against the env."""
    uses_library: bool = False
    """The kind needs ``grounder.library``; a run with it is HaReCAP (``method: harecap``)."""
    uses_exact: bool = False
    """The exact-name shortcut answers first (ReCAP's own grounding of leaves)."""


GROUNDERS: Registry[GrounderEntry] = Registry("grounder", "harecap.grounders", GrounderEntry)
"""Every grounder kind: harecap's own and those of the ``harecap.grounders`` entry points."""


def _rule_grounder(config: GrounderConfig, ids: IdSyntax, library: RuleLibrary | None) -> Grounder:
    if library is None:
        raise ConfigError(f"grounder kind {config.kind!r} needs a library file (library: ...)")
    return RuleGrounder(library, ids, config.settings)


def _exact_then_rules(
    config: GrounderConfig, ids: IdSyntax, library: RuleLibrary | None
) -> Grounder:
    return ChainGrounder([ExactGrounder(), _rule_grounder(config, ids, library)])


GROUNDERS.add("none", GrounderEntry(build=lambda config, ids, library: NoGrounder()))
GROUNDERS.add(
    "exact", GrounderEntry(build=lambda config, ids, library: ExactGrounder(), uses_exact=True)
)
GROUNDERS.add("rules", GrounderEntry(build=_rule_grounder, uses_library=True))
GROUNDERS.add(
    "exact+rules", GrounderEntry(build=_exact_then_rules, uses_library=True, uses_exact=True)
)


def make_planner(
    config: GrounderConfig, ids: IdSyntax, *, base_dir: Path | None = None, env: str = ""
) -> Planner | None:
    """The plan reflexes a config asks for: ``None`` when ``plan_reflexes`` is off.

    The planner reads the plan rules of the grounder's library and fires at the grounder's
    ``min_support``. A library without plan rules (older files, or runs whose non-leaf tasks name
    no ids, as in ALFWorld) gives a planner that abstains ``no_plan`` everywhere, which the run
    summary shows. Arguments as for :func:`make_grounder`.

    >>> make_planner(GrounderConfig(kind="exact"), IdSyntax(pattern="x")) is None
    True

    Raises:
        ConfigError: the library is missing or invalid, or was learned for another id syntax.
    """
    if not config.plan_reflexes:
        return None
    return PlanGrounder(_library(config, base_dir, env), ids, min_support=config.min_support)


def _library(config: GrounderConfig, base_dir: Path | None, env: str) -> RuleLibrary:
    """The library file a rules kind names, loaded and checked against the run's env."""
    path = config.library
    if path is None:
        raise ConfigError(f"grounder kind {config.kind!r} needs a library file (library: ...)")
    if base_dir is not None and not path.is_absolute():
        path = base_dir / path
    library = load_library(path)
    library.check_env(env, source=f"grounder.library {path}", where="the run's env.kind")
    return library
