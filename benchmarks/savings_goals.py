"""Savings against success, per method and library, from finished experiment folders.

Run: ``.venv/bin/python benchmarks/savings_goals.py EXPERIMENT_DIR [MORE_DIRS...]
[--prices input=0.5,cached=0.05,output=1.5] [--min-reduction 23]``.

For every HaReCAP group paired with its ReCAP baseline (same suite and model), it prints one row:
tasks solved by the baseline and by the method on the shared pairs, McNemar's exact p, and on
the tasks both solve the paired reductions of raw tokens, billable tokens (uncached prompt plus
completion) and calls, with the rule firings and plan reflexes that made them. The last column
says whether the row meets both goals: a token reduction of at least ``--min-reduction`` percent
and no fewer solved tasks than the baseline. It reads trajectories only (nothing is played), so
it runs in seconds; the experiment commands are in
``docs/results/away-from-the-evaluation.md``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from harecap.errors import HarecapError
from harecap.report.billing import billable_tokens
from harecap.report.build import comparisons_in
from harecap.report.episodes import Comparison, EpisodeRow, calls, tokens
from harecap.report.metrics import mcnemar_exact, paired_reduction
from harecap.report.tables import pipe_table

HEADER = (
    "suite",
    "method",
    "pairs",
    "solved (base -> method)",
    "McNemar p",
    "both succ.",
    "token red.",
    "billable red.",
    "call red.",
    "rule fires",
    "plan reflexes",
    "goals",
)


def _percent(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} %"


def _reduction(pairs: Sequence[tuple[EpisodeRow, EpisodeRow]], metric: str) -> float | None:
    if not pairs:
        return None
    pick = {"tokens": tokens, "calls": calls, "billable": billable_tokens}[metric]
    return paired_reduction([pick(b) for b, _ in pairs], [pick(m) for _, m in pairs])


def goal_row(c: Comparison, *, min_reduction: float) -> tuple[str, ...]:
    """One printed row for a method and its baseline."""
    solved_base = sum(b.success for b, _ in c.pairs)
    solved_method = sum(m.success for _, m in c.pairs)
    only_base = sum(b.success and not m.success for b, m in c.pairs)
    only_method = sum(m.success and not b.success for b, m in c.pairs)
    both = c.both_success
    token_red = _reduction(both, "tokens")
    met = (
        token_red is not None and 100 * token_red >= min_reduction and solved_method >= solved_base
    )
    return (
        c.method.key.suite,
        c.method.label,
        str(len(c.pairs)),
        f"{solved_base} -> {solved_method}",
        f"{mcnemar_exact(only_base, only_method):.2f}",
        str(len(both)),
        _percent(token_red),
        _percent(_reduction(both, "billable")),
        _percent(_reduction(both, "calls")),
        str(sum(m.n_rule_fires for _, m in c.pairs)),
        str(sum(m.n_plan_reflexes for _, m in c.pairs)),
        "met" if met else "not met",
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, help="experiment or run folders")
    parser.add_argument(
        "--min-reduction", type=float, default=23.0, help="token goal in percent (default 23)"
    )
    args = parser.parse_args(argv)
    try:
        groups, comparisons = comparisons_in(args.folders)
    except HarecapError as e:  # a folder that is not a run, an episode given twice: one line
        print(f"error: {e}", file=sys.stderr)
        return 2
    rows = [goal_row(c, min_reduction=args.min_reduction) for c in comparisons]
    if not rows:
        parser.error("no method with a baseline found under the folders given")
    print(pipe_table(HEADER, rows, simulated=any(g.key.simulated for g in groups)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
