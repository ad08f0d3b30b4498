"""Robotouille: a faithful text re-implementation that reads the upstream JSON data.

The engine is a set of pure functions over immutable values::

    instance = load_instance("synchronous/0_cheese_sandwich", 42, data_dir)
    state = instance.state
    valid_actions(state)           # ['Move robot1 from table1 to board1', ..., 'Do nothing']
    state = apply(state, "Pick up cheese1 from table1 using robot1")
    render(state)                  # the exact upstream observation string
    is_goal(state)

:class:`RobotouilleEnv` is the :class:`~harecap.core.TextEnv` over it, :func:`load_suite` gives
the task suites, :func:`expert_plan` / :func:`plan_from` shortest plans.
"""

from harecap.core import IdSyntax
from harecap.envs.robotouille.datafiles import resolve_robotouille_dir
from harecap.envs.robotouille.domain import Domain, load_domain, parse_domain
from harecap.envs.robotouille.effects import Atom, Effect, Entity
from harecap.envs.robotouille.env import RobotouilleEnv
from harecap.envs.robotouille.expert import PlanResult, expert_plan, plan_from, search_plan
from harecap.envs.robotouille.goal import Goal, compile_goal, find_assignment
from harecap.envs.robotouille.instance import Instance, build_instance, load_instance
from harecap.envs.robotouille.problem import Problem, load_problem, parse_problem
from harecap.envs.robotouille.state import (
    Grounding,
    InvalidActionError,
    State,
    apply,
    apply_grounding,
    groundings,
    is_goal,
    make_state,
    valid_actions,
)
from harecap.envs.robotouille.suites import EVAL_SEEDS, OPTIMAL_STEPS, SUITES, load_suite
from harecap.envs.robotouille.text import ParsedObservation, parse_observation, render

ROBOTOUILLE_IDS = IdSyntax(pattern=r"\b([a-z][a-z_]*?)(\d+)\b", type_group=1)
"""Object ids in Robotouille text: a base name followed by a number (``robot1``, ``table10``)."""

__all__ = [
    "EVAL_SEEDS",
    "OPTIMAL_STEPS",
    "ROBOTOUILLE_IDS",
    "SUITES",
    "Atom",
    "Domain",
    "Effect",
    "Entity",
    "Goal",
    "Grounding",
    "Instance",
    "InvalidActionError",
    "ParsedObservation",
    "PlanResult",
    "Problem",
    "RobotouilleEnv",
    "State",
    "apply",
    "apply_grounding",
    "build_instance",
    "compile_goal",
    "expert_plan",
    "find_assignment",
    "groundings",
    "is_goal",
    "load_domain",
    "load_instance",
    "load_problem",
    "load_suite",
    "make_state",
    "parse_domain",
    "parse_observation",
    "parse_problem",
    "plan_from",
    "render",
    "resolve_robotouille_dir",
    "search_plan",
    "valid_actions",
]
