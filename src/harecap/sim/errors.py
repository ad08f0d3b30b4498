"""The error model: when the simulated LLM slips, as a pure function of seed and request.

Each kind of mistake has a base rate (:class:`~harecap.sim.config.SimRates`). The rate of one
decision is ``base x skill factor x (1 + scope / horizon)``:

* the *skill factor* is drawn once per episode (from the seed and the episode's first prompt):
  a number in ``[1 - spread, 1 + spread]``, so some episodes go well and some badly;
* the *scope* is the number of env steps the decision has to keep in view: 1 for a leaf, the
  steps of a subtask for its decomposition, the whole remaining task for a flat baseline's step.
  Recursive decomposition keeps scopes small; that is why ReCAP's decisions slip less than a flat
  protocol's on long tasks.

Draws are keyed by the seed, the request's digest and the decision's name, so the same request
always gets the same answer (in-process, over HTTP, from a cache).
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from harecap.sim.config import SimRates
from harecap.sim.memo import digest, rng, unit


def skill_of(seed: int, init_message: str) -> float:
    """The episode's skill in ``[0, 1)`` (1 is best), keyed by the seed and the first prompt.

    >>> 0.0 <= skill_of(0, "Prepare a cheese sandwich") < 1.0
    True
    """
    return unit(seed, "skill", init_message)


@dataclass(frozen=True, slots=True)
class Dice:
    """The draws of one request: error chances and style choices, all deterministic."""

    rates: SimRates
    seed: int
    episode: str
    """Digest of the episode's first prompt: keys choices that must stay stable in an episode."""
    request: str
    """Digest of the whole request: keys choices that may change from one call to the next."""
    skill: float

    @property
    def factor(self) -> float:
        """The skill factor: ``1 + spread x (1 - 2 skill)``."""
        return 1.0 + self.rates.skill_spread * (1.0 - 2.0 * self.skill)

    def rate(self, name: str, scope: int = 1) -> float:
        """The probability of mistake ``name`` for a decision that keeps ``scope`` steps in view."""
        base: float = getattr(self.rates, name)
        return min(1.0, base * self.factor * (1.0 + max(scope, 0) / self.rates.horizon))

    def slip(self, name: str, scope: int = 1, *key: object) -> bool:
        """Whether this request makes mistake ``name`` (``key`` tells apart several draws)."""
        rate = self.rate(name, scope)
        return rate > 0.0 and unit(self.seed, self.request, name, *key) < rate

    def draw(self, *key: object) -> random.Random:
        """A generator for this request's choices."""
        return rng(self.seed, self.request, *key)

    def stable(self, *key: object) -> random.Random:
        """A generator that gives the same draws for ``key`` in every call of the episode."""
        return rng(self.seed, self.episode, *key)

    def chance(self, p: float, *key: object) -> bool:
        """A stable yes/no with probability ``p`` (style choices, e.g. exact wording)."""
        return p > 0.0 and unit(self.seed, self.episode, "chance", *key) < p


def make_dice(rates: SimRates, seed: int, init_message: str, request: str) -> Dice:
    """The dice of one request."""
    return Dice(
        rates=rates,
        seed=seed,
        episode=digest(init_message),
        request=request,
        skill=skill_of(seed, init_message),
    )
