"""Leaf grounding: the exact shortcut, learned rule libraries and the rule grounder (HaReCAP).

Typical use::

    from harecap.rules import learn_library, RuleGrounder
    from harecap.trajectory import read_episodes

    library = learn_library(read_episodes([run_dir]))
    library.save(Path("lib.json"))
    grounder = RuleGrounder(library, ids, GroundingSettings(min_support=2))
    decision = grounder.ground("Pick up bread1", valid_actions)

See ``docs/rules.md``.
"""

from harecap.rules.audit import (
    AuditCase,
    AuditReport,
    RuleContribution,
    audit_library,
)
from harecap.rules.canonical import Canonical, IdMatcher, canonical_leaf_text, ids
from harecap.rules.exact import ChainGrounder, ExactGrounder, NoGrounder
from harecap.rules.factory import GrounderConfig, GrounderKind, make_grounder, make_planner
from harecap.rules.ground import RuleGrounder, rho
from harecap.rules.learn import (
    LeafEvent,
    leaf_events,
    learn_from_leaf_events,
    learn_from_leaves,
    learn_library,
    read_leaf_events,
)
from harecap.rules.library import (
    LIBRARY_VERSION,
    LibrarySettings,
    Rule,
    RuleLibrary,
    load_library,
    rule_id,
)
from harecap.rules.plan_rule import PlanRule
from harecap.rules.plans import PlanGrounder, learn_plans
from harecap.rules.settings import (
    DEFAULT_SOURCES,
    Certification,
    GroundingSettings,
    LearningSettings,
)
from harecap.stats import wilson_interval

__all__ = [
    "DEFAULT_SOURCES",
    "LIBRARY_VERSION",
    "AuditCase",
    "AuditReport",
    "Canonical",
    "Certification",
    "ChainGrounder",
    "ExactGrounder",
    "GrounderConfig",
    "GrounderKind",
    "GroundingSettings",
    "IdMatcher",
    "LeafEvent",
    "LearningSettings",
    "LibrarySettings",
    "NoGrounder",
    "PlanGrounder",
    "PlanRule",
    "Rule",
    "RuleContribution",
    "RuleGrounder",
    "RuleLibrary",
    "audit_library",
    "canonical_leaf_text",
    "ids",
    "leaf_events",
    "learn_from_leaf_events",
    "learn_from_leaves",
    "learn_library",
    "learn_plans",
    "load_library",
    "make_grounder",
    "make_planner",
    "read_leaf_events",
    "rho",
    "rule_id",
    "wilson_interval",
]
