"""Grounding and learning settings as values, and what a grounder kind uses."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.core import IdSyntax
from harecap.errors import ConfigError
from harecap.rules import (
    Certification,
    GrounderConfig,
    GroundingSettings,
    LearningSettings,
    Rule,
    RuleGrounder,
    RuleLibrary,
    audit_library,
)
from harecap.rules.factory import CertifyConfig

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")


def test_a_run_config_gives_its_grounding_settings_whole() -> None:
    config = GrounderConfig(
        kind="exact+rules",
        library=Path("lib.json"),
        min_support=3,
        margin=0.25,
        order_aware=True,
        shadow_rate=0.5,
        shadow_seed=9,
        certify=CertifyConfig(max_error=0.2, confidence=0.9, pool="library"),
    )
    assert config.settings == GroundingSettings(
        min_support=3,
        margin=0.25,
        order_aware=True,
        shadow_rate=0.5,
        shadow_seed=9,
        certify=Certification(max_error=0.2, confidence=0.9, pool="library"),
    )
    assert GrounderConfig(kind="exact").settings == GroundingSettings()


@pytest.mark.parametrize(
    ("kind", "exact", "library"),
    [("none", False, False), ("exact", True, False), ("rules", False, True),
     ("exact+rules", True, True)],
)  # fmt: skip
def test_a_grounder_kind_says_what_it_uses(kind: str, exact: bool, library: bool) -> None:
    config = GrounderConfig.model_validate({"kind": kind, "library": "lib.json"})
    assert (config.uses_exact, config.uses_library) == (exact, library)


def test_settings_are_frozen_and_checked_when_made() -> None:
    settings = GroundingSettings()
    with pytest.raises(AttributeError):
        settings.min_support = 1  # type: ignore[misc]
    with pytest.raises(ConfigError, match="max_error"):
        Certification(max_error=1.5)
    with pytest.raises(ConfigError, match="min_episodes"):
        LearningSettings(min_episodes=0)
    with pytest.raises(ConfigError, match="max_examples"):
        LearningSettings(max_examples=-1)


def test_certified_keeps_confidence_and_pool_and_uncertified_drops_them() -> None:
    pooled = GroundingSettings(
        margin=0.5, certify=Certification(max_error=0.01, confidence=0.8, pool="action_key")
    )
    assert pooled.certified(0.3).certify == Certification(
        max_error=0.3, confidence=0.8, pool="action_key"
    )
    assert pooled.certified(0.3).margin == 0.5
    assert pooled.uncertified().certify is None


def test_the_audit_replays_with_the_settings_it_is_given() -> None:
    # Two rules of one task key, supports 5 and 1: margin 1 abstains (gap 0.70), margin 0.5 fires.
    library = RuleLibrary(
        [
            Rule(task_key="handle bread#", action_key="pick up bread# from table#", support=5),
            Rule(task_key="handle bread#", action_key="cut bread# on table#", support=1),
        ]
    )
    valid = ["Pick up bread1 from table1", "Cut bread1 on table1"]
    strict = RuleGrounder(library, RT, GroundingSettings(min_support=1))
    assert strict.ground("handle bread1", valid).reason == "ambiguous_margin"
    loose = GroundingSettings(min_support=1, margin=0.5)
    assert RuleGrounder(library, RT, loose).ground("handle bread1", valid).action == valid[0]
    report = audit_library(library, [], ids=RT, settings=loose)
    assert (report.min_support, report.margin, report.order_aware) == (1, 0.5, False)
