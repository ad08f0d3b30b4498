"""Where HaReCAP's saved calls come from: leaf grounding calls, or every other call.

Run: ``.venv/bin/python benchmarks/saving_split.py EXPERIMENT_DIR [MORE_DIRS...]``.

On the tasks a HaReCAP group and its ReCAP baseline both solve, it splits the calls saved per
episode into the strict leaf grounding calls the method no longer makes and the rest (FAIL
prompts, JSON retries, re-plans and refinements the method did not need). A rule can only take
over a grounding call, so a saving larger than the baseline's grounding share means the rules
also spared the model mistakes it would have had to repair. The paper gives the grounding share
of ReCAP and the call reduction of HaReCAP, so ``reduction / share`` is the most of a model's
grounding calls its rules can have replaced (all of the saving were grounding calls); the
``replaced`` column is the same share measured here. It reads trajectories only.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from statistics import mean

from harecap.errors import HarecapError
from harecap.report.build import comparisons_in
from harecap.report.episodes import EpisodeRow
from harecap.report.tables import pipe_table

HEADER = (
    "suite",
    "method",
    "both succ.",
    "ReCAP calls",
    "grounding calls (share)",
    "saved",
    "of it grounding",
    "of it other",
    "replaced",
)


@dataclass(frozen=True, slots=True)
class Split:
    """Per episode of the tasks both solve: the baseline's calls, and what the method saved."""

    episodes: int
    calls: float
    """The baseline's calls."""
    grounding: float
    """The baseline's strict leaf grounding calls."""
    saved_grounding: float
    """Grounding calls the method did not make (the baseline's less its own)."""
    saved_other: float
    """Every other call the method did not make."""

    @property
    def replaced(self) -> float:
        """Share of the baseline's grounding calls the method did without."""
        return self.saved_grounding / self.grounding if self.grounding else 0.0


def split(pairs: Sequence[tuple[EpisodeRow, EpisodeRow]]) -> Split | None:
    """The saving of ``(baseline, method)`` pairs split by kind of call (``None``: no pair).

    Means over the pairs, so the parts add up: ``saved_grounding + saved_other`` is the mean
    baseline calls less the mean method calls.
    """
    if not pairs:
        return None
    calls = mean(b.n_calls for b, _ in pairs)
    grounding = mean(b.n_grounding_calls for b, _ in pairs)
    saved_grounding = grounding - mean(m.n_grounding_calls for _, m in pairs)
    saved = calls - mean(m.n_calls for _, m in pairs)
    return Split(len(pairs), calls, grounding, saved_grounding, saved - saved_grounding)


def _row(suite: str, label: str, s: Split) -> tuple[str, ...]:
    def share(part: float) -> str:
        return f"{100 * part / s.calls:.1f} %"

    saved = s.saved_grounding + s.saved_other
    return (
        suite,
        label,
        str(s.episodes),
        f"{s.calls:.2f}",
        f"{s.grounding:.2f} ({share(s.grounding)})",
        f"{saved:.2f} ({share(saved)})",
        f"{s.saved_grounding:.2f} ({share(s.saved_grounding)})",
        f"{s.saved_other:.2f} ({share(s.saved_other)})",
        f"{100 * s.replaced:.0f} %",
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, help="experiment or run folders")
    args = parser.parse_args(argv)
    try:
        groups, comparisons = comparisons_in(args.folders)
    except HarecapError as e:  # a folder that is not a run, an episode given twice: one line
        print(f"error: {e}", file=sys.stderr)
        return 2
    rows = []
    for c in comparisons:
        found = split(c.both_success)
        if found is not None:
            rows.append(_row(c.method.key.suite, c.method.label, found))
    if not rows:
        print("error: no method shares a solved task with its baseline there", file=sys.stderr)
        return 2
    print(pipe_table(HEADER, rows, simulated=any(g.key.simulated for g in groups)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
