"""Plan reflexes on recorded runs: what the learner keeps, and held-out coverage and agreement.

    python benchmarks/plan_reflex_coverage.py RUN_DIR...                # two folds
    python benchmarks/plan_reflex_coverage.py RUN_DIR... --learn OTHER_RUN...  # learned elsewhere

Without ``--learn`` the episodes of RUN_DIR (sorted by episode id) are split into two folds,
every other episode; plans are learned on one fold and replayed on the other's recorded DOWN
calls (``harecap.rules.plan_audit``), both ways, and the figures are summed. With ``--learn``
the plans come from the other runs and every episode of RUN_DIR is replayed.

In-sample it prints how many non-root DOWN calls with 2+ subtasks the learner turns into plan
rules with bindable free slots, and how many of those calls belong to a plan of support >= m.
"""

from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from harecap.core import IdSyntax
from harecap.rules.library import RuleLibrary
from harecap.rules.plan_audit import PlanAuditReport, audit_plans
from harecap.rules.plans import episode_down_examples, learn_plans
from harecap.rules.settings import LearningSettings
from harecap.stats import wilson_interval
from harecap.trajectory import Episode, read_episodes

TYPED = [True]
"""Parent task keys keep the ids' types (``--untyped-ids`` clears it)."""


def learn(episodes: Sequence[Episode], ids: IdSyntax) -> RuleLibrary:
    return learn_plans(
        episode_down_examples(episodes), ids, settings=LearningSettings(typed_ids=TYPED[0])
    )


def in_sample(episodes: Sequence[Episode], ids: IdSyntax, gates: Sequence[int]) -> list[str]:
    """What the learner keeps of these episodes' DOWN calls, every example kept per plan."""
    library = learn_plans(
        episode_down_examples(episodes),
        ids,
        settings=LearningSettings(max_examples=1 << 30, typed_ids=TYPED[0]),
    )
    stats = library.stats
    lines = [
        f"episodes: {len(episodes)} ({sum(e.success for e in episodes)} successful)",
        f"non-root DOWN calls with 2+ subtasks: {stats.get('plan_down_calls', 0)}; in successful "
        f"episodes and learnable: {stats.get('plan_kept_calls', 0)}",
        f"plans: {stats.get('plans', 0)} bindable, {stats.get('plans_unbindable', 0)} left out "
        "(a free slot with no common binder)",
    ]
    for m in gates:
        kept = [p for p in library.plans if p.support >= m]
        calls = sum(len(p.examples) for p in kept)
        lines.append(f"  support >= {m}: {len(kept)} plans, made of {calls} of those calls")
    return lines


def figures(report: PlanAuditReport, title: str) -> list[str]:
    def share(part: int, whole: int) -> str:
        if not whole:
            return "n/a"
        ci = wilson_interval(part, whole)
        interval = f" [95% CI {ci[0]:.1%}-{ci[1]:.1%}]" if ci else ""
        return f"{part}/{whole} = {part / whole:.1%}{interval}"

    reasons = ", ".join(f"{k}={v}" for k, v in report.abstentions.items())
    return [
        f"{title}: {report.n_episodes} episodes, {report.n_down_calls} non-root DOWN calls "
        f"({report.n_multi_calls} with 2+ subtasks)",
        f"  coverage: {share(report.n_fired, report.n_down_calls)}; "
        f"of 2+ subtask calls {share(report.n_fired_multi, report.n_multi_calls)}",
        f"  fired where the model gave fewer than 2 subtasks: "
        f"{report.n_fired - report.n_fired_multi}",
        f"  agreement: exact {share(report.n_exact, report.n_fired)}; "
        f"canonical {share(report.n_canonical, report.n_fired)}",
        f"  abstentions: {reasons or 'none'}",
    ]


def add(reports: Sequence[PlanAuditReport]) -> PlanAuditReport:
    """The sum of several audits (the folds)."""
    first = reports[0]
    abstentions: Counter[str] = Counter()
    for r in reports:
        abstentions.update(r.abstentions)

    def total(name: str) -> int:
        return sum(int(getattr(r, name)) for r in reports)

    return PlanAuditReport(
        n_plans=total("n_plans"),
        min_support=first.min_support,
        n_episodes=total("n_episodes"),
        n_overlap_episodes=total("n_overlap_episodes"),
        n_down_calls=total("n_down_calls"),
        n_multi_calls=total("n_multi_calls"),
        n_fired=total("n_fired"),
        n_fired_multi=total("n_fired_multi"),
        n_exact=total("n_exact"),
        n_canonical=total("n_canonical"),
        abstentions=dict(sorted(abstentions.items())),
        per_plan=(),
        disagreements=tuple(d for r in reports for d in r.disagreements),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="Run directories to replay.")
    parser.add_argument("--learn", nargs="+", type=Path, help="Learn the plans from these runs.")
    parser.add_argument("-m", "--min-support", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--show", type=int, default=0, help="Disagreements to print.")
    parser.add_argument("--untyped-ids", action="store_true", help="Untyped parent task keys.")
    args = parser.parse_args()
    TYPED[0] = not args.untyped_ids
    episodes = sorted(read_episodes(args.runs), key=lambda e: e.start.episode_id)
    if not episodes:
        raise SystemExit("no episodes under " + ", ".join(map(str, args.runs)))
    start = episodes[0].start
    ids = IdSyntax(pattern=start.id_pattern, type_group=start.id_type_group)
    source = read_episodes(args.learn) if args.learn else episodes
    print("\n".join(in_sample(source, ids, args.min_support)))
    for m in args.min_support:
        if args.learn:
            report = audit_plans(learn(source, ids), episodes, ids=ids, min_support=m)
            title = f"m={m}, learned on {len(source)} other episodes"
        else:
            folds = [episodes[0::2], episodes[1::2]]
            report = add(
                [audit_plans(learn(folds[k], ids), folds[1 - k], min_support=m) for k in (0, 1)]
            )
            title = f"m={m}, held-out folds"
        print("\n".join(figures(report, title)))
        for case in report.disagreements[: args.show]:
            print(f"    {case.task!r}\n      model {list(case.model_subtasks)}")
            print(f"      plan  {list(case.plan_subtasks)}")


if __name__ == "__main__":
    main()
