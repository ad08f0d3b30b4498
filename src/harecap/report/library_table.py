"""The report's library table: what each rule library was learned from and how big it is.

One row per library: the environment, the successful trajectories it was learned from, its
rules, and the rules left at each support threshold m (a rule with support s is used at every
m <= s). The paper's figures for its own libraries are of this kind (Robotouille, pooled over
both splits: 121 trajectories, 329 rules).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from harecap.report.document import SIMULATED_BANNER, Report
from harecap.report.tables import Cell, Table, ints, texts

LibraryRow = tuple[str, str, int | None, int, Sequence[int]]
"""One library: name, env, source trajectories (``None``: unknown), rules, and the rules left
at each support threshold (``harecap.experiments.protocol.library_rows`` reads them from the
files)."""


def library_table(rows: Sequence[LibraryRow], supports: Sequence[int]) -> Table:
    """The table of the libraries ``rows`` describe, at thresholds ``supports``."""
    cells: list[tuple[Cell, ...]] = [
        (name, env or "n/a", sources, rules, *at_support)
        for name, env, sources, rules, at_support in rows
    ]
    return Table(
        key="libraries",
        title="Rule libraries",
        columns=(
            *texts("Library", "Env"),
            *ints("Source trajectories", "Rules", *(f"Rules at m={m}" for m in supports)),
        ),
        rows=tuple(cells),
        notes=(
            "Source trajectories: the successful ReCAP episodes the library was learned from. "
            "Rules at m: the rules supported by at least m of them, which HaReCAP at threshold "
            "m can use.",
        ),
    )


def with_libraries(report: Report, rows: Sequence[LibraryRow], supports: Sequence[int]) -> Report:
    """``report`` with the library table first (unchanged when there is no library)."""
    if not rows:
        return report
    table = library_table(rows, supports)
    if report.simulated:
        table = table.with_note(SIMULATED_BANNER)
    return dataclasses.replace(report, tables=(table, *report.tables))
