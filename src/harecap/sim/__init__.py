"""The simulated LLM: an offline stand-in that answers the agents' real prompts.

``make_sim(SimConfig(seed=0, profile="default"))`` gives a :class:`~harecap.core.ChatModel` that
plays ReCAP, ReAct and CoT on Robotouille and ALFWorld deterministically, with a configurable
error model and server-like token usage. It is for tests, demos and harness benchmarks; its
numbers are never a model's results (see ``docs/sim.md``).
"""

from harecap.sim.config import (
    PROFILE_NAMES,
    PROFILES,
    ProfileName,
    RateOverrides,
    SimConfig,
    SimRates,
)
from harecap.sim.model import SimModel, make_sim

__all__ = [
    "PROFILES",
    "PROFILE_NAMES",
    "ProfileName",
    "RateOverrides",
    "SimConfig",
    "SimModel",
    "SimRates",
    "make_sim",
]
