"""``SimConfig``: the simulated LLM's settings, its error profiles and the per-episode skill.

The error model is a handful of probabilities, one per kind of mistake a model makes in these
protocols. A profile names a set of them; ``rates`` overrides single ones. Every probability is
scaled per episode by a *skill* drawn from the seed and the episode's first prompt, and per
decision by the *scope* of the decision: how many env steps the reply has to keep in view (one
for a leaf, the whole remaining task for a flat baseline's step). See ``docs/sim.md``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, cast, get_args

from pydantic import BaseModel, ConfigDict, Field

from harecap.llm.config import TokenizerName

ProfileName = Literal[
    "perfect", "careful", "default", "sloppy", "qwen3.5-27b", "qwen3.5-9b", "gemma4-26b"
]
"""The named error profiles: four from no mistakes to many, and three fitted to the ReCAP rows
the paper publishes for a model (``benchmarks/fit_sim.py``)."""

PROFILE_NAMES: tuple[ProfileName, ...] = get_args(ProfileName)

Benchmark = Literal["robotouille/synchronous", "robotouille/asynchronous", "alfworld"]
"""What a fitted profile sets its rates for: the benchmark of the episode the sim answers."""


def benchmark_for(env: str, split: str = "") -> Benchmark | None:
    """The benchmark a fitted profile sets its rates for: ALFWorld whole, or a Robotouille split.

    >>> benchmark_for("robotouille", "asynchronous"), benchmark_for("alfworld", "tiny")
    ('robotouille/asynchronous', 'alfworld')
    >>> benchmark_for("robotouille", "tiny") is None
    True
    """
    if env == "alfworld":
        return "alfworld"
    name = f"{env}/{split}"
    return cast(Benchmark, name) if name in get_args(Benchmark) else None


class SimRates(BaseModel):
    """The probabilities of the error model and the style knobs (all per decision).

    >>> SimRates().json_error
    0.0
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    json_error: float = Field(default=0.0, ge=0.0, le=1.0)
    """A reply that is not valid JSON (ReCAP) or has no ``Action:`` line (flat): exercises the
    agent's retry path."""
    ground_inexact: float = Field(default=0.0, ge=0.0, le=1.0)
    """A leaf grounding reply that is close to, but not exactly, a valid action (lower case,
    without ``using robot1``, the subtask text itself): exercises the FAIL path."""
    ground_wrong: float = Field(default=0.0, ge=0.0, le=1.0)
    """A leaf grounding reply that is a valid but wrong action: costs an env step."""
    detour: float = Field(default=0.0, ge=0.0, le=1.0)
    """A decomposition that starts with a needless subtask (a wrong station, the wrong item):
    costs env steps and a repair."""
    early_done: float = Field(default=0.0, ge=0.0, le=1.0)
    """A subtask declared complete before it is: costs calls (the parent re-plans)."""
    false_finish: float = Field(default=0.0, ge=0.0, le=1.0)
    """At a root judgement (a flat step), the goal declared reached while work is left: the
    episode fails. Its scope is the episode so far (the steps the context holds), so the longer
    an episode runs, the likelier the model loses track."""
    finish_left: float = Field(default=0.0, ge=0.0)
    """Robotouille: the weight of the steps the plan still has in a root judgement's scope for
    ``false_finish`` (0: the scope is the episode so far, as the context shows it; 1: the whole
    task, done and left). Above 0, a long recipe is declared done too early more often than a
    short one at every point of the episode, so failures fall on the long tasks."""
    flat_drift: float = Field(default=0.0, ge=0.0, le=1.0)
    """A flat baseline's step that takes a plausible but useless action (ReAct, CoT)."""
    skill_spread: float = Field(default=0.0, ge=0.0, le=1.0)
    """How much the per-episode skill moves every error rate: rates are multiplied by a factor
    in ``[1 - spread, 1 + spread]`` (0: every episode alike)."""
    horizon: int = Field(default=12, ge=1)
    """Scope scaling: a decision that keeps ``n`` env steps in view has its error rates
    multiplied by ``1 + n / horizon``."""
    exact_leaf: float = Field(default=0.45, ge=0.0, le=1.0)
    """Style: share of leaf subtasks written as the exact action string (Robotouille's exact
    shortcut then executes them without a call). Waiting is written ``Do nothing`` half as
    often: people say "wait"."""
    idfree_leaf: float = Field(default=0.1, ge=0.0, le=1.0)
    """Style: share of the other leaves written without object ids ("move to the stove"), which
    a rule library cannot ground."""
    inline_steps: int = Field(default=0, ge=0)
    """Style, Robotouille: a segment of the plan (the steps about one item) of at most this
    many steps is listed as its actions in the parent's subtasks, not as one subtask of its
    own (0: never). A model that plans in finer steps opens fewer nodes: each inlined segment
    spares its DOWN call and its return, and its actions return to the parent, so the parent
    judges more often."""


PROFILES: dict[ProfileName, SimRates] = {
    "perfect": SimRates(),
    "careful": SimRates(
        json_error=0.01,
        ground_inexact=0.03,
        ground_wrong=0.005,
        detour=0.02,
        early_done=0.01,
        false_finish=0.002,
        flat_drift=0.03,
        skill_spread=0.6,
    ),
    "default": SimRates(
        json_error=0.02,
        ground_inexact=0.05,
        ground_wrong=0.01,
        detour=0.04,
        early_done=0.02,
        false_finish=0.005,
        flat_drift=0.06,
        skill_spread=0.8,
    ),
    "sloppy": SimRates(
        json_error=0.06,
        ground_inexact=0.12,
        ground_wrong=0.03,
        detour=0.10,
        early_done=0.05,
        false_finish=0.03,
        flat_drift=0.12,
        skill_spread=0.9,
    ),
}
"""The error rates of each profile. ``default`` is tuned so that ReCAP solves roughly 70-95 % of
the episodes of each benchmark; ``perfect`` makes no mistakes (every episode the planner can
solve is solved). The fitted profiles start from ``default`` and set their own rates per
benchmark (:data:`FITTED`)."""


class RateOverrides(BaseModel):
    """Single rates that replace the profile's (``None`` keeps the profile's value)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    json_error: float | None = Field(default=None, ge=0.0, le=1.0)
    ground_inexact: float | None = Field(default=None, ge=0.0, le=1.0)
    ground_wrong: float | None = Field(default=None, ge=0.0, le=1.0)
    detour: float | None = Field(default=None, ge=0.0, le=1.0)
    early_done: float | None = Field(default=None, ge=0.0, le=1.0)
    false_finish: float | None = Field(default=None, ge=0.0, le=1.0)
    finish_left: float | None = Field(default=None, ge=0.0)
    flat_drift: float | None = Field(default=None, ge=0.0, le=1.0)
    skill_spread: float | None = Field(default=None, ge=0.0, le=1.0)
    horizon: int | None = Field(default=None, ge=1)
    exact_leaf: float | None = Field(default=None, ge=0.0, le=1.0)
    idfree_leaf: float | None = Field(default=None, ge=0.0, le=1.0)
    inline_steps: int | None = Field(default=None, ge=0)


def scaled_rates(scale: float, **style: float) -> RateOverrides:
    """The ``default`` error rates times ``scale`` (each at most 1), and the knobs ``style``.

    The knobs a fit may set are ``exact_leaf``, ``idfree_leaf``, ``inline_steps`` and
    ``finish_left``.

    >>> scaled_rates(32.0).ground_inexact, scaled_rates(2.0).false_finish
    (1.0, 0.01)
    """
    base = PROFILES["default"]
    scaled = {name: min(1.0, getattr(base, name) * scale) for name in SCALED}
    return RateOverrides.model_validate({**scaled, **style})


SCALED = ("json_error", "ground_inexact", "ground_wrong", "detour", "early_done", "false_finish")
"""The error rates a fit scales together (``flat_drift`` is left alone: the fit sees ReCAP only)."""

FITTED: dict[ProfileName, dict[Benchmark, RateOverrides]] = {
    "qwen3.5-27b": {  # Robotouille: a flat planner whose false finishes grow with the task
        "robotouille/synchronous": scaled_rates(
            0.2973, inline_steps=99, finish_left=3.0, exact_leaf=0.65
        ),  # whole split, token counts
        "robotouille/asynchronous": scaled_rates(
            0.4204, inline_steps=99, finish_left=3.0, exact_leaf=0.55
        ),  # whole split, token counts
        "alfworld": scaled_rates(2.8284),
    },
    "qwen3.5-9b": {
        "robotouille/synchronous": scaled_rates(11.3137),  # whole split, token counts
        "robotouille/asynchronous": scaled_rates(22.6274),  # whole split, token counts
        "alfworld": scaled_rates(6.7272),  # whole split, token counts
    },
    "gemma4-26b": {
        "robotouille/synchronous": scaled_rates(2.181, inline_steps=99),  # whole split, tokens
        "robotouille/asynchronous": scaled_rates(9.5137),  # whole split, token counts
        "alfworld": scaled_rates(7.1602),  # whole split, token counts
    },
}
"""The per-benchmark rates of the fitted profiles, as ``benchmarks/fit_sim.py`` found them: the
scale of the ``default`` error rates at which the simulated ReCAP solves the share of episodes
the paper's ReCAP rows give for that model (docs/sim.md, "Fitted profiles"). The scope model
alone does not reproduce how much harder one benchmark is than another for a given model, so a
fitted profile sets its rates per benchmark."""
PROFILES.update(dict.fromkeys(FITTED, PROFILES["default"]))  # where the fitted ones start


class SimConfig(BaseModel):
    """The simulated LLM: a deterministic stand-in for tests, demos and harness benchmarks.

    Its numbers are never a model's results; every completion names the model ``sim:<profile>``
    and runs record ``simulated_model: true``.

    >>> SimConfig().model_name
    'sim:default'
    >>> SimConfig(profile="sloppy", rates={"json_error": 0.0}).effective_rates().json_error
    0.0
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["sim"] = "sim"
    """Discriminator among model configs."""
    seed: int = 0
    """Seed of every random choice; the same seed and the same prompts give the same replies."""
    profile: ProfileName = "default"
    """The error profile (see :data:`PROFILES`)."""
    rates: RateOverrides = RateOverrides()
    """Rates that replace the profile's."""
    latency_s: float = Field(default=0.0, ge=0.0)
    """Simulated latency per call, slept before answering (0: answer at once)."""
    tokenizer: TokenizerName = "qwen3.5"
    """Which Qwen tokenizer counts the usage, as a server would (``none``: report no usage)."""
    enable_thinking: bool | None = None
    """The generation prompt the count renders (``None``: the template's default)."""
    json_mode: bool | None = None
    """Answer as under JSON mode (no unparsable ReCAP reply). ``None``: the agent's default,
    resolved by the run config (on for ReCAP and HaReCAP, as the official request), read as
    off outside a run."""
    robotouille_dir: Path | None = None
    """The Robotouille data folder the sim reads its knowledge from (domain and task goals);
    ``None``: ``$HARECAP_DATA_DIR`` or the user cache, as the env finds it."""

    def reading_from(self, robotouille_dir: Path | None) -> SimConfig:
        """This config, reading Robotouille from ``robotouille_dir`` unless it names a folder.

        A run's sim reads the run's Robotouille folder.

        >>> SimConfig().reading_from(Path("data")).robotouille_dir
        PosixPath('data')
        """
        if self.robotouille_dir is not None:
            return self
        return self.model_copy(update={"robotouille_dir": robotouille_dir})

    @property
    def model_name(self) -> str:
        """The model name every completion reports."""
        return f"sim:{self.profile}"

    @property
    def fitted_rates(self) -> dict[str, dict[str, float | int]]:
        """A fitted profile's rates per benchmark as :data:`FITTED` sets them (``{}`` otherwise).

        They are part of a run's identity, so a run directory played before a refit is not
        resumed with the new rates.

        >>> SimConfig().fitted_rates
        {}
        >>> SimConfig(profile="qwen3.5-27b").fitted_rates["alfworld"]["false_finish"]
        0.014142
        """
        return {name: _given(rates) for name, rates in FITTED.get(self.profile, {}).items()}

    def effective_rates(self, benchmark: Benchmark | None = None) -> SimRates:
        """The profile's rates (its fitted ones for ``benchmark``) with the overrides applied.

        >>> SimConfig().effective_rates("alfworld") == SimConfig().effective_rates()
        True
        """
        fitted = FITTED.get(self.profile, {}).get(benchmark) if benchmark else None
        changed = {} if fitted is None else _given(fitted)
        changed.update(_given(self.rates))
        return PROFILES[self.profile].model_copy(update=changed)


def _given(overrides: RateOverrides) -> dict[str, float | int]:
    return {k: v for k, v in overrides.model_dump().items() if v is not None}
