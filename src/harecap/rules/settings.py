"""Grounding settings as one value: what the rule grounder, the audit, calibration and risk take.

A run's ``grounder:`` section (:class:`harecap.rules.factory.GrounderConfig`) gives one through
its ``settings`` property; the replays (``harecap rules audit``, ``calibrate``, ``risk``) build
one from their options. Out-of-range values are refused when the value is made.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from harecap.errors import ConfigError
from harecap.rules.certify import CERTIFY_POOLS, CertifyPool


@dataclass(frozen=True, slots=True, kw_only=True)
class Certification:
    """Fire a rule only when its calibrated disagreement with the model is bounded.

    >>> Certification(max_error=0.05).confidence
    0.95
    """

    max_error: float
    """The largest allowed one-sided Clopper-Pearson upper bound on a rule's disagreement."""
    confidence: float = 0.95
    """The bound's confidence."""
    pool: CertifyPool = "rule"
    """Whose calibration counts bound a rule (:mod:`harecap.rules.certify`)."""

    def __post_init__(self) -> None:
        if not (0.0 <= self.max_error <= 1.0 and 0.0 < self.confidence < 1.0):
            raise ConfigError(
                "certify needs max_error in [0, 1] and confidence in (0, 1), got "
                f"{(self.max_error, self.confidence)}"
            )
        if self.pool not in CERTIFY_POOLS:
            raise ConfigError(
                f"certify pool must be one of {', '.join(CERTIFY_POOLS)}, got {self.pool!r}"
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class GroundingSettings:
    """How the rule grounder decides (the paper's Algorithm 1 and harecap's additions).

    >>> GroundingSettings().min_support, GroundingSettings(margin=0.5).certify is None
    (2, True)
    """

    min_support: int = 2
    """Support gate ``m``: rules with lower support are ignored."""
    margin: float = 1.0
    """``lambda``: the score gap that separates two candidates naming different actions."""
    order_aware: bool = False
    """Also require a candidate to put the task's ids where the rule's examples put them."""
    certify: Certification | None = None
    """Fire certified rules only (``None``: every rule that passes the other checks)."""
    shadow_rate: float = 0.0
    """Fraction of firings the agent also asks the model about (a deterministic sample)."""
    shadow_seed: int = 0
    """Seed of that sample."""

    def __post_init__(self) -> None:
        if self.min_support < 1:
            raise ConfigError(f"min_support must be >= 1, got {self.min_support}")
        if self.margin < 0:
            raise ConfigError(f"margin must be >= 0, got {self.margin}")
        if not 0.0 <= self.shadow_rate <= 1.0:
            raise ConfigError(f"shadow_rate must be in [0, 1], got {self.shadow_rate}")

    def certified(self, max_error: float) -> GroundingSettings:
        """These settings with certification at ``max_error`` (confidence and pool kept).

        >>> GroundingSettings().certified(0.1).certify
        Certification(max_error=0.1, confidence=0.95, pool='rule')
        """
        kept = self.certify or Certification(max_error=max_error)
        return replace(self, certify=replace(kept, max_error=max_error))

    def uncertified(self) -> GroundingSettings:
        """These settings without certification (what calibration replays)."""
        return replace(self, certify=None)


DEFAULT_SETTINGS = GroundingSettings()
"""The defaults: the paper's HaReCAP with ``m = 2``, ``lambda = 1``, nothing beyond it."""


DEFAULT_SOURCES: tuple[str, ...] = ("llm", "exact_shortcut")
"""The executed-action sources learned from by default: model calls and the exact shortcut."""


@dataclass(frozen=True, slots=True, kw_only=True)
class LearningSettings:
    """How a library is learned: what every learner (leaf rules, plan rules) takes.

    The library records them in its :class:`~harecap.rules.library.LibrarySettings`.

    >>> LearningSettings().sources, LearningSettings(typed_ids=False).min_episodes
    (('llm', 'exact_shortcut'), 1)
    """

    sources: tuple[str, ...] = DEFAULT_SOURCES
    """Action sources to learn from."""
    min_episodes: int = 1
    """Leave out rules (and plans) supported by fewer successful episodes."""
    max_examples: int = 3
    """Raw examples kept per rule (and per plan)."""
    typed_ids: bool = True
    """Keys keep the ids' types (the paper); ``False``: bare ``#`` placeholders."""
    type_words: bool = False
    """Also learn from id-free leaf tasks whose whole words name the type of exactly one id of
    the action (``grab the cheese`` -> ``Pick up cheese1 ...``)."""
    plans: bool = True
    """Learn plan rules from the DOWN calls too (learners given episodes)."""

    def __post_init__(self) -> None:
        if self.min_episodes < 1:
            raise ConfigError(f"min_episodes must be >= 1, got {self.min_episodes}")
        if self.max_examples < 0:
            raise ConfigError(f"max_examples must be >= 0, got {self.max_examples}")


DEFAULT_LEARNING = LearningSettings()
"""The defaults: every rule seen once, typed keys, plan rules learned too."""
