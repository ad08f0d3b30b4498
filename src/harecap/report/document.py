"""What a report is: its tables, the groups and comparisons behind them, and its Markdown form.

:func:`harecap.report.build.build_report` makes one; the plots and files are drawn from it.
"""

from __future__ import annotations

from dataclasses import dataclass

from harecap.escape import markdown_text
from harecap.report.episodes import Comparison, Group
from harecap.report.risk_curve import RiskCurve
from harecap.report.tables import Table

SIMULATED_BANNER = (
    "SIMULATED MODEL: rows marked [SIMULATED] come from harecap's simulated LLM, not from a "
    "language model. They exercise the pipeline; never report them as a model's results."
)


@dataclass(frozen=True, slots=True, kw_only=True)
class Report:
    """The tables of a report and the groups and comparisons they were computed from."""

    tables: tuple[Table, ...]
    groups: tuple[Group, ...]
    comparisons: tuple[Comparison, ...]
    simulated: bool
    """True when any group comes from the simulated model."""
    notes: tuple[str, ...] = ()
    seed: int = 0
    resamples: int = 2000
    risk: tuple[RiskCurve, ...] = ()
    """Risk-coverage curves of certified reflexes (:mod:`harecap.report.risk_table`)."""

    def table(self, key: str) -> Table:
        """The table with this key."""
        return next(t for t in self.tables if t.key == key)

    def to_markdown(self) -> str:
        """The whole report as one Markdown document."""
        parts = ["# harecap report", ""]
        if self.simulated:
            parts += [f"> **{SIMULATED_BANNER}**", ""]
        parts += [f"- {markdown_text(note)}" for note in self.notes]
        if self.notes:
            parts.append("")
        parts += [part for t in self.tables for part in (t.to_markdown(), "")]
        return "\n".join(parts).rstrip() + "\n"
