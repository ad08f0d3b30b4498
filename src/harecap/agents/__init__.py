"""Agents: the ReCAP recursive planner and the ReAct and CoT baselines."""
