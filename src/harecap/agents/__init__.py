"""Agents: the ReCAP recursive planner and the ReAct and CoT baselines."""

from harecap.agents.config import AgentConfig, CotConfig, ReactConfig, RecapConfig
from harecap.agents.recap import RecapAgent

__all__ = ["AgentConfig", "CotConfig", "ReactConfig", "RecapAgent", "RecapConfig"]
