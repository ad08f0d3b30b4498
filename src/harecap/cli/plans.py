"""The plan-reflex lines of `harecap rules learn`, `rules show` and `rules audit`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from harecap.cli.common import listed
from harecap.rules.library import RuleLibrary
from harecap.rules.plan_audit import PlanAuditReport


def learn_line(stats: Mapping[str, int]) -> str:
    """What plan learning kept, e.g. ``plans: 3 decompositions from 40 of 52 DOWN calls``."""
    calls = stats.get("plan_down_calls", 0)
    line = (
        f"plans: {stats.get('plans', 0)} decompositions from {stats.get('plan_kept_calls', 0)} "
        f"of {calls} non-root DOWN calls with 2+ subtasks"
    )
    left = [
        f"{k.removeprefix('plan_').removeprefix('plans_')}={v}"
        for k, v in sorted(stats.items())
        if k.startswith(("plan_skipped", "plan_rejected", "plans_")) and v
    ]
    return line + (f" (left out: {', '.join(left)})" if left else "")


def show_lines(library: RuleLibrary, top: int) -> list[str]:
    """The library's plans: counts per support gate and the top plans with their binders."""
    plans = library.plans
    if not plans:
        return []
    gates = "; ".join(f"m={m}: {sum(p.support >= m for p in plans)}" for m in (1, 2, 4))
    lines = [
        f"plans: {len(plans)} decompositions of {len({p.task_key for p in plans})} "
        f"task keys; by support gate {gates}"
    ]
    ranked = sorted(plans, key=lambda p: (-p.support, p.task_key, p.keys))[: max(top, 0)]
    if ranked:
        lines.append(f"top {len(ranked)} plans by support:")
        lines.append("  support  id            task key  ->  subtasks  [binders per free slot]")
    for plan in ranked:
        binders = "; ".join(f"F{n}: {' | '.join(b)}" for n, b in enumerate(plan.binders))
        lines.append(
            f"  {plan.support:>7}  {plan.id}  {plan.task_key}  ->  {' ; '.join(plan.subtasks)}"
            + (f"  [{binders}]" if binders else "")
        )
    return lines


def audit_lines(report: PlanAuditReport, n_disagreements: int = 20) -> Sequence[str]:
    """The plan audit as text lines."""
    if not report.n_plans:
        return []

    def ratio(part: int, whole: int) -> str:
        return f"{part / whole:.3f} ({part}/{whole})" if whole else "n/a"

    lines = [
        f"plan reflexes: {report.n_plans} plans (m={report.min_support}); "
        f"{report.n_episodes} episodes ({report.n_overlap_episodes} were learned from)",
        f"non-root DOWN calls: {report.n_down_calls} ({report.n_multi_calls} with 2+ subtasks)",
        f"plan coverage: {ratio(report.n_fired, report.n_down_calls)}; of 2+ subtask calls "
        f"{ratio(report.n_fired_multi, report.n_multi_calls)}",
        f"agreement with the model: exact {ratio(report.n_exact, report.n_fired)}, "
        f"canonical {ratio(report.n_canonical, report.n_fired)}",
    ]
    if report.abstentions:
        lines.append(
            "plan abstentions: " + ", ".join(f"{k}={v}" for k, v in report.abstentions.items())
        )
    if report.n_observed_reflexes:
        lines.append(f"in the trajectories: {report.n_observed_reflexes} plan reflexes")
    lines += listed(
        "per plan (fired / exact / canonical):",
        (
            f"{p.fired:>5} / {p.exact:<5} / {p.canonical:<5} {p.rule_id}  {p.task_key}"
            for p in report.per_plan
        ),
    )
    lines += listed(
        f"plan disagreements ({len(report.disagreements)}):",
        (
            f"{d.episode_id} call {d.call_id}: {d.task!r}: model {list(d.model_subtasks)}, "
            f"plan {list(d.plan_subtasks)} ({d.rule_id}{', same keys' if d.canonical else ''})"
            for d in report.disagreements[: max(n_disagreements, 0)]
        ),
    )
    return lines
