from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from pydantic import ValidationError

from harecap.core import IdSyntax
from harecap.errors import ConfigError
from harecap.rules import (
    ChainGrounder,
    ExactGrounder,
    GrounderConfig,
    LibrarySettings,
    NoGrounder,
    Rule,
    RuleGrounder,
    RuleLibrary,
    make_grounder,
    rho,
)
from harecap.rules.settings import GroundingSettings

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
AW = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b")

PICK = "pick up bread# from table# using robot#"
PLACE = "place bread# on table# using robot#"
VALID = [
    "Move robot1 from table1 to table2",
    "Pick up bread1 from table2 using robot1",
    "Place bread1 on table2 using robot1",
    "Do nothing",
]


def rule(task_key: str, action_key: str, support: int, **kw: object) -> Rule:
    return Rule(task_key=task_key, action_key=action_key, support=support, **kw)  # type: ignore[arg-type]


def grounder(*rules: Rule, **kw: Any) -> RuleGrounder:
    return RuleGrounder(RuleLibrary(rules), RT, GroundingSettings(**kw))


def test_fires_on_a_unique_match() -> None:
    decision = grounder(rule("pick up bread#", PICK, 3)).ground("Pick up bread1", VALID)
    assert decision.fired
    assert decision.action == "Pick up bread1 from table2 using robot1"
    assert decision.grounder == "rules"
    assert decision.reason == "fired"
    assert decision.rule_id == rule("pick up bread#", PICK, 3).id
    assert decision.score == pytest.approx(rho(3))
    assert decision.details["task_key"] == "pick up bread#"
    assert decision.details["candidates"][0]["support"] == 3
    assert decision.details["shadow"] is False


def test_abstains_on_empty_key() -> None:
    decision = grounder(rule("pick up bread#", PICK, 3)).ground(" ... ", VALID)
    assert (decision.action, decision.reason) == (None, "empty_key")


def test_abstains_when_task_has_no_ids() -> None:
    decision = grounder(rule("do nothing", "do nothing", 9)).ground("Do nothing", VALID)
    assert decision.reason == "no_ids"
    decision = grounder(rule("pick up bread#", PICK, 3)).ground("prepare the bread", VALID)
    assert decision.reason == "no_ids"


def test_abstains_without_a_rule_for_the_task_key() -> None:
    decision = grounder(rule("pick up bread#", PICK, 3)).ground("Pick up lettuce1", VALID)
    assert decision.reason == "no_rule"
    assert decision.details["task_key"] == "pick up lettuce#"


def test_abstains_below_support() -> None:
    g = grounder(rule("pick up bread#", PICK, 1), min_support=2)
    decision = g.ground("Pick up bread1", VALID)
    assert decision.reason == "below_support"
    assert decision.details["rules"][0]["outcome"] == "below_support"
    assert (
        grounder(rule("pick up bread#", PICK, 1), min_support=1)
        .ground("Pick up bread1", VALID)
        .fired
    )


def test_abstains_when_no_valid_action_matches() -> None:
    g = grounder(rule("pick up bread#", PICK, 3))
    assert g.ground("Pick up bread1", ["Do nothing"]).reason == "no_unique_match"
    # the only action of that shape does not mention the task's id: not covered
    decision = g.ground("Pick up bread7", VALID)
    assert decision.reason == "no_unique_match"
    assert decision.details["rules"][0]["outcome"] == "no_match"


def test_a_rule_matching_two_actions_yields_nothing() -> None:
    valid = ["Pick up bread1 from table2 using robot1", "Pick up bread1 from table3 using robot1"]
    decision = grounder(rule("pick up bread#", PICK, 5)).ground("pick up bread1", valid)
    assert decision.reason == "no_unique_match"
    assert decision.details["rules"][0]["outcome"] == "ambiguous"
    assert decision.details["rules"][0]["matches"] == 2


def test_duplicate_valid_actions_are_one_action() -> None:
    valid = ["Pick up bread1 from table2 using robot1"] * 2
    assert grounder(rule("pick up bread#", PICK, 5)).ground("pick up bread1", valid).fired


@pytest.mark.parametrize(
    ("low", "high", "fires"),
    [(1, 10, True), (2, 10, True), (1, 20, True), (3, 10, False), (4, 5, False), (1, 5, False)],
)
def test_margin_rule_with_concrete_supports(low: int, high: int, fires: bool) -> None:
    assert (rho(high) - rho(low) >= 1.0) == fires
    g = grounder(
        rule("handle bread#", PICK, high), rule("handle bread#", PLACE, low), min_support=1
    )
    decision = g.ground("handle bread1", VALID)
    assert [c["support"] for c in decision.details["candidates"]] == [high, low]
    assert decision.details["gap"] == pytest.approx(rho(high) - rho(low))
    if fires:
        assert decision.action == "Pick up bread1 from table2 using robot1"
        assert decision.score == pytest.approx(rho(high))
        assert decision.rule_id == rule("handle bread#", PICK, high).id
    else:
        assert (decision.action, decision.reason) == (None, "ambiguous_margin")


def test_the_details_list_each_candidate_best_first() -> None:
    pick, place = rule("handle bread#", PICK, 10), rule("handle bread#", PLACE, 1)
    decision = grounder(pick, place, min_support=1).ground("handle bread1", VALID)
    assert decision.details["candidates"] == [
        {"action": VALID[1], "score": pytest.approx(rho(10)), "rule_id": pick.id, "support": 10},
        {"action": VALID[2], "score": pytest.approx(rho(1)), "rule_id": place.id, "support": 1},
    ]
    assert decision.details["rules"] == [
        {"rule_id": r.id, "action_key": r.action_key, "support": r.support, "outcome": "candidate",
         "matches": 1}
        for r in (pick, place)
    ]  # fmt: skip


def test_a_low_support_rule_below_the_gate_does_not_block() -> None:
    g = grounder(rule("handle bread#", PICK, 5), rule("handle bread#", PLACE, 1), min_support=2)
    assert g.ground("handle bread1", VALID).action == VALID[1]


def test_margin_is_a_setting() -> None:
    rules = (rule("handle bread#", PICK, 5), rule("handle bread#", PLACE, 4))
    assert grounder(*rules).ground("handle bread1", VALID).reason == "ambiguous_margin"
    assert grounder(*rules, margin=0.1).ground("handle bread1", VALID).fired
    assert grounder(*rules, margin=0.0).ground("handle bread1", VALID).fired


def test_a_gap_of_exactly_the_margin_separates() -> None:
    # Algorithm 1 abstains when the gap is *less* than lambda: a gap equal to it fires.
    rules = (rule("handle bread#", PICK, 10), rule("handle bread#", PLACE, 1))
    gap = rho(10) - rho(1)
    decision = grounder(*rules, margin=gap, min_support=1).ground("handle bread1", VALID)
    assert decision.details["gap"] == gap
    assert decision.action == "Pick up bread1 from table2 using robot1"
    wider = grounder(*rules, margin=math.nextafter(gap, math.inf), min_support=1)
    assert wider.ground("handle bread1", VALID).reason == "ambiguous_margin"


def test_equal_scores_on_different_actions_abstain() -> None:
    rules = (rule("handle bread#", PICK, 3), rule("handle bread#", PLACE, 3))
    decision = grounder(*rules).ground("handle bread1", VALID)
    assert decision.reason == "ambiguous_margin"
    assert decision.details["gap"] == 0.0


def test_a_rule_without_a_match_does_not_compete() -> None:
    library = RuleLibrary([rule("handle bread#", PICK, 4), rule("handle bread#", PLACE, 4)])
    decision = RuleGrounder(library, RT).ground("handle bread1", [VALID[1]])
    assert decision.action == VALID[1]
    outcomes = {r["action_key"]: r["outcome"] for r in decision.details["rules"]}
    assert outcomes == {PICK: "candidate", PLACE: "no_match"}


def test_a_better_supported_rule_without_a_match_does_not_hide_the_next() -> None:
    # rules are tried highest support first; one that matches nothing passes the turn on
    library = RuleLibrary([rule("handle bread#", PLACE, 9), rule("handle bread#", PICK, 3)])
    decision = RuleGrounder(library, RT).ground("handle bread1", [VALID[1]])
    assert decision.action == VALID[1]
    assert [r["outcome"] for r in decision.details["rules"]] == ["no_match", "candidate"]


def test_an_abstention_before_the_rules_still_names_the_task() -> None:
    g = grounder(rule("pick up bread#", PICK, 3))
    assert g.ground(" ... ", VALID).details == {"task_key": "", "task_ids": []}
    assert g.ground("Do nothing", VALID).details == {"task_key": "do nothing", "task_ids": []}


@pytest.mark.parametrize("n", [20, 21, 25])
def test_the_trace_lists_twenty_rules_and_all_of_them_compete(n: int) -> None:
    # n rules of one key, highest support first; only the last (beyond the trace) matches
    rules = [rule("handle bread#", f"verb{i} bread#", 40 - i) for i in range(n - 1)]
    library = RuleLibrary([*rules, rule("handle bread#", PICK, 2)])
    decision = RuleGrounder(library, RT).ground("handle bread1", VALID)
    assert decision.action == VALID[1]
    assert len(decision.details["rules"]) == 20
    assert decision.details.get("n_rules") == (n if n > 20 else None)
    assert decision.details["candidates"][0]["support"] == 2


def test_order_aware_binding_resolves_the_stacking_order() -> None:
    stack = Rule(
        task_key="stack patty# on patty#",
        action_key="stack patty# on top of patty# using robot#",
        support=3,
        binding=(0, 1),
    )
    valid = [
        "Stack patty1 on top of patty2 using robot1",
        "Stack patty2 on top of patty1 using robot1",
    ]
    plain = RuleGrounder(RuleLibrary([stack]), RT)
    assert plain.ground("stack patty1 on patty2", valid).reason == "no_unique_match"
    aware = RuleGrounder(RuleLibrary([stack]), RT, GroundingSettings(order_aware=True))
    assert aware.ground("stack patty1 on patty2", valid).action == valid[0]
    assert aware.ground("stack patty2 on patty1", valid).action == valid[1]
    # a lone action in the reverse order contradicts the binding: abstain, not fire it
    assert aware.ground("stack patty1 on patty2", valid[1:]).reason == "no_unique_match"
    # without a binding, order-aware grounding behaves as the paper
    unbound = Rule(task_key=stack.task_key, action_key=stack.action_key, support=3)
    loose = RuleGrounder(RuleLibrary([unbound]), RT, GroundingSettings(order_aware=True))
    assert loose.ground("stack patty1 on patty2", valid).reason == "no_unique_match"


@pytest.mark.parametrize(
    ("support", "score"),
    [
        (1, 1.6 * 2 / 3 + 0.1),
        (3, 1.6 * 4 / 5 + 0.3),
        (10, 1.6 * 11 / 12 + 1.0),
        (30, 1.6 * 31 / 32 + 1.0),
    ],
)
def test_a_firing_scores_rho_of_its_support(support: int, score: float) -> None:
    # rho(n) = 1.6 (n+1)/(n+2) + 0.1 min(n, 10), written out: the score is recorded per firing.
    decision = grounder(rule("pick up bread#", PICK, support), min_support=1).ground(
        "Pick up bread1", VALID
    )
    assert decision.score == pytest.approx(score)


def test_a_binding_that_does_not_fit_its_keys_never_fires() -> None:
    # A library file's binding is not checked against the keys (a hand edit can break it):
    # one too short, or pointing past the action's ids, binds nothing.
    key, action_key = "stack patty# on patty#", "stack patty# on top of patty# using robot#"
    valid = ["Stack patty1 on top of patty2 using robot1"]
    aware = GroundingSettings(order_aware=True)
    for binding in [(0,), (0, 1, 2), (0, 3)]:
        bad = Rule(task_key=key, action_key=action_key, support=3, binding=binding)
        decision = RuleGrounder(RuleLibrary([bad]), RT, aware).ground(
            "stack patty1 on patty2", valid
        )
        assert decision.reason == "no_unique_match"
        assert decision.details["rules"][0]["matches_bound"] == 0


def test_a_type_word_binding_that_does_not_fit_its_keys_never_fires() -> None:
    settings = LibrarySettings(id_pattern=RT.pattern, typed_ids=False, type_words=True)
    valid = ["Pick up cheese1 from table3 using robot1"]
    for binding in [(0, 1), (3,)]:
        bad = Rule(task_key="grab the #", action_key="pick up # from # using #", support=5,
                   binding=binding)  # fmt: skip
        g = RuleGrounder(RuleLibrary([bad], settings=settings), RT)
        assert g.ground("grab the cheese", valid).reason == "no_unique_match"


def test_the_shadow_sample_of_a_seed_is_fixed() -> None:
    # The sample depends on the seed and the call only, so a rerun of a run (any version)
    # shadow-checks the same firings: x marks the shadowed ones of these 24 calls.
    library = RuleLibrary([rule("pick up bread#", PICK, 3)])
    g = RuleGrounder(library, RT, GroundingSettings(shadow_rate=0.5, shadow_seed=7))
    flags = [
        g.ground(f"pick up bread{i}", [f"Pick up bread{i} from table2 using robot1"]).shadow
        for i in range(24)
    ]
    assert "".join("x" if f else "." for f in flags) == "..xxx....xx..x...x.x.xxx"


def test_only_an_order_aware_bound_rule_counts_the_bound_matches() -> None:
    key, action_key = "stack patty# on patty#", "stack patty# on top of patty# using robot#"
    valid = [
        "Stack patty1 on top of patty2 using robot1",
        "Stack patty2 on top of patty1 using robot1",
    ]
    bound = Rule(task_key=key, action_key=action_key, support=3, binding=(0, 1))
    loose = Rule(task_key=key, action_key=action_key, support=3)

    def trace(rule: Rule, **kw: Any) -> dict[str, Any]:
        g = RuleGrounder(RuleLibrary([rule]), RT, GroundingSettings(**kw))
        entry: dict[str, Any] = g.ground("stack patty1 on patty2", valid).details["rules"][0]
        return entry

    assert trace(bound, order_aware=True)["matches_bound"] == 1
    for entry in (trace(bound), trace(loose), trace(loose, order_aware=True)):
        assert entry["matches"] == 2
        assert "matches_bound" not in entry
    # by type word the binding is the match itself: no second count
    settings = LibrarySettings(id_pattern=RT.pattern, typed_ids=False, type_words=True)
    grab = Rule(task_key="grab the #", action_key="pick up # from # using #", support=5,
                binding=(0,))  # fmt: skip
    typed = RuleGrounder(
        RuleLibrary([grab], settings=settings), RT, GroundingSettings(order_aware=True)
    )
    decision = typed.ground("grab the cheese", ["Pick up cheese1 from table3 using robot1"])
    assert decision.fired
    assert "matches_bound" not in decision.details["rules"][0]


def test_shadow_sample_is_deterministic_and_near_its_rate() -> None:
    library = RuleLibrary([rule("pick up bread#", PICK, 3)])
    g = RuleGrounder(library, RT, GroundingSettings(shadow_rate=0.3, shadow_seed=7))
    tasks = [f"pick up bread{i}" for i in range(400)]
    valid = [[f"Pick up bread{i} from table2 using robot1"] for i in range(400)]
    flags = [g.ground(t, v).details["shadow"] for t, v in zip(tasks, valid, strict=True)]
    assert flags == [g.ground(t, v).details["shadow"] for t, v in zip(tasks, valid, strict=True)]
    assert 0.22 < sum(flags) / len(flags) < 0.38
    other_seed = RuleGrounder(library, RT, GroundingSettings(shadow_rate=0.3, shadow_seed=8))
    assert flags != [
        other_seed.ground(t, v).details["shadow"] for t, v in zip(tasks, valid, strict=True)
    ]
    always = RuleGrounder(library, RT, GroundingSettings(shadow_rate=1.0))
    assert always.ground(tasks[0], valid[0]).details["shadow"] is True


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"min_support": 0}, "min_support"),
        ({"margin": -1.0}, "margin"),
        ({"shadow_rate": 1.5}, "shadow_rate"),
    ],
)
def test_bad_settings_are_config_errors(kw: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        GroundingSettings(**kw)


def test_library_of_another_id_syntax_is_refused() -> None:
    library = RuleLibrary([], settings=LibrarySettings(id_pattern=AW.pattern))
    with pytest.raises(ConfigError, match="learned with id pattern"):
        RuleGrounder(library, RT)
    RuleGrounder(library, AW)


def test_alfworld_ids() -> None:
    library = RuleLibrary([rule("check cabinet #", "go to cabinet #", 2)])
    g = RuleGrounder(library, AW)
    valid = ["go to cabinet 1", "go to cabinet 2", "look"]
    assert g.ground("Check cabinet 2", valid).action == "go to cabinet 2"


def test_grounder_config_validation() -> None:
    with pytest.raises(ValidationError, match="needs a library"):
        GrounderConfig(kind="rules")
    with pytest.raises(ValidationError):
        GrounderConfig(kind="rules", library=Path("x.json"), min_support=0)
    with pytest.raises(ValidationError):
        GrounderConfig(kind="exact", typo=1)  # type: ignore[call-arg]


def test_make_grounder_kinds(tmp_path: Path) -> None:
    path = tmp_path / "lib.json"
    RuleLibrary([rule("pick up bread#", PICK, 3)]).save(path)
    assert isinstance(make_grounder(GrounderConfig(kind="none"), RT), NoGrounder)
    assert isinstance(make_grounder(GrounderConfig(kind="exact"), RT), ExactGrounder)
    rules = make_grounder(
        GrounderConfig(kind="rules", library=Path("lib.json"), min_support=3, margin=0.5),
        RT,
        base_dir=tmp_path,
    )
    assert isinstance(rules, RuleGrounder)
    assert (rules.settings.min_support, rules.settings.margin) == (3, 0.5)
    assert rules.ids == RT
    chain = make_grounder(GrounderConfig(kind="exact+rules", library=path), RT)
    assert isinstance(chain, ChainGrounder)
    assert chain.name == "exact_shortcut+rules"
    assert chain.ground("Do nothing", VALID).grounder == "exact_shortcut"
    fired = chain.ground("pick up bread1", VALID)
    assert (fired.grounder, fired.action) == ("rules", VALID[1])
    abstained = chain.ground("pick up bread9", VALID)
    assert abstained.reason == "no_unique_match"
    assert [a["grounder"] for a in abstained.details["abstained"]] == ["exact_shortcut", "rules"]
    with pytest.raises(ConfigError, match="no such rule library"):
        make_grounder(GrounderConfig(kind="rules", library=tmp_path / "missing.json"), RT)
