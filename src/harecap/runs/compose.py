"""The composition root: turns a :class:`~harecap.config.RunConfig` into a run's parts."""

from __future__ import annotations

from harecap.config import RunConfig
from harecap.errors import ConfigError
from harecap.runs.runner import Components


def build_components(cfg: RunConfig) -> Components:
    """The env factory, tasks, shared model, grounder and agent factory of ``cfg``."""
    raise ConfigError(f"cannot build the parts of {cfg.method} yet")
