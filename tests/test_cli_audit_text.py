"""The text of `harecap rules audit`: its per-rule and per-plan lists and their disagreements."""

from harecap.cli.plans import audit_lines
from harecap.cli.rules import format_report
from harecap.rules.audit import AuditCase, AuditReport, RuleContribution
from harecap.rules.plan_audit import PlanAuditReport, PlanCase, PlanContribution


def _rule_report(*, with_rules: bool = True) -> AuditReport:
    cases = tuple(
        AuditCase(
            episode_id=f"ep{n}",
            call_id=n,
            task="cut lettuce",
            model_action="cut lettuce1 on board1",
            rule_action="cut lettuce2 on board1",
            rule_id="r1",
            score=1.0,
        )
        for n in range(3)
    )
    per_rule = (
        (
            RuleContribution(
                rule_id="r1",
                task_key="cut {I}",
                action_key="cut {I} on {S}",
                support=2,
                fired=7,
                agreed=4,
            ),
        )
        if with_rules
        else ()
    )
    return AuditReport(
        library_size=1,
        min_support=2,
        margin=0.0,
        order_aware=False,
        n_episodes=2,
        n_overlap_episodes=0,
        n_leaf_calls=10,
        n_unmatched_calls=0,
        n_fired=7,
        n_agree=4,
        abstentions={},
        per_rule=per_rule,
        disagreements=cases if with_rules else (),
    )


def test_rule_audit_lists_rules_and_the_first_disagreements() -> None:
    lines = list(format_report(_rule_report(), n_disagreements=2))
    start = lines.index("per rule (fired / agreed):")
    assert lines[start:] == [
        "per rule (fired / agreed):",
        "      7 / 4     r1  cut {I}  ->  cut {I} on {S}",
        "disagreements (3):",
        "  ep0 call 0: 'cut lettuce': model 'cut lettuce1 on board1', rule 'cut lettuce2 on "
        "board1' (r1)",
        "  ep1 call 1: 'cut lettuce': model 'cut lettuce1 on board1', rule 'cut lettuce2 on "
        "board1' (r1)",
    ]


def test_rule_audit_without_rules_or_with_no_cases_asked_lists_nothing() -> None:
    assert not any("per rule" in line for line in format_report(_rule_report(with_rules=False)))
    for n in (0, -1):
        assert not any("disagreements" in line for line in format_report(_rule_report(), n))


def _plan_report(n_cases: int) -> PlanAuditReport:
    cases = tuple(
        PlanCase(
            episode_id="ep0",
            call_id=n,
            task="make a sandwich",
            model_subtasks=("cut lettuce", "stack lettuce"),
            plan_subtasks=("cut the lettuce", "stack lettuce"),
            rule_id="p1",
            canonical=n == 0,
        )
        for n in range(n_cases)
    )
    return PlanAuditReport(
        n_plans=1,
        min_support=2,
        n_episodes=1,
        n_overlap_episodes=0,
        n_down_calls=4,
        n_multi_calls=2,
        n_fired=2,
        n_fired_multi=2,
        n_exact=0,
        n_canonical=1,
        abstentions={},
        per_plan=(
            PlanContribution(
                rule_id="p1", task_key="make {M}", support=3, fired=2, exact=0, canonical=1
            ),
        )
        if n_cases
        else (),
        disagreements=cases,
    )


def test_plan_audit_lists_plans_and_the_first_disagreements() -> None:
    lines = list(audit_lines(_plan_report(2), n_disagreements=1))
    start = lines.index("per plan (fired / exact / canonical):")
    assert lines[start:] == [
        "per plan (fired / exact / canonical):",
        "      2 / 0     / 1     p1  make {M}",
        "plan disagreements (2):",
        "  ep0 call 0: 'make a sandwich': model ['cut lettuce', 'stack lettuce'], "
        "plan ['cut the lettuce', 'stack lettuce'] (p1, same keys)",
    ]


def test_plan_audit_without_plans_or_with_no_cases_asked_lists_nothing() -> None:
    assert not any("per plan" in line for line in audit_lines(_plan_report(0)))
    for n in (0, -1):
        assert not any("disagreements" in line for line in audit_lines(_plan_report(2), n))
