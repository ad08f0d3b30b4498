"""Links from the report to the episodes in a ``harecap view`` site.

The viewer opens an episode by its file (``index.html#file/<absolute path>``), so the report
needs to know only where the site's ``index.html`` is, not how the site names its pages.
"""

from __future__ import annotations

from collections.abc import Sequence
from urllib.parse import quote

from harecap.escape import markdown_text
from harecap.report.episodes import Comparison, EpisodeRow
from harecap.report.tables import Column, MarkdownCell, Table, texts

PER_SIDE = 3
"""How many of the biggest savings and the biggest extra costs each comparison lists."""


def episode_link(index: str, row: EpisodeRow, text: str) -> MarkdownCell:
    """A Markdown link opening ``row``'s episode in the viewer whose page is ``index``.

    The text is escaped and the target percent-encoded, so neither can leave the link.
    """
    target = quote(f"{index}#file/{row.path.resolve()}", safe="/#:")
    return MarkdownCell(f"[{markdown_text(text)}]({target})")


def episodes_table(comparisons: Sequence[Comparison], index: str) -> Table:
    """Per comparison, the paired episodes worth opening in the viewer.

    Those are the tasks only one side solved, and the pairs where the method saved the most
    calls and where it spent the most extra calls.
    """
    rows = []
    for c in comparisons:
        pairs = list(c.pairs)
        split = [(b, m) for b, m in pairs if b.success != m.success]
        by_saving = sorted(pairs, key=lambda p: (p[1].n_calls - p[0].n_calls, p[0].key))
        saved = [p for p in by_saving if p[1].n_calls < p[0].n_calls][:PER_SIDE]
        spent = [p for p in reversed(by_saving) if p[1].n_calls > p[0].n_calls][:PER_SIDE]
        picked = {b.key: (b, m, why) for b, m, why in (
            *((b, m, "fewest calls") for b, m in saved),
            *((b, m, "most extra calls") for b, m in spent),
            *((b, m, "only one solved it") for b, m in split),
        )}  # fmt: skip
        for key in sorted(picked):
            base, method, why = picked[key]
            rows.append((
                c.method.key.suite, f"{c.method.label} vs {c.baseline.label}", base.task_id,
                base.sample_index, why, _verdict(base), _verdict(method),
                episode_link(index, base, c.baseline.label),
                episode_link(index, method, c.method.label),
            ))  # fmt: skip
    return Table(
        key="episode_links",
        title="Episodes to look at (links open them in harecap view)",
        columns=(
            *texts("Suite", "Comparison", "Task"),
            Column("Sample", "int"),
            *texts("Why", "Baseline", "Method", "Baseline episode", "Method episode"),
        ),
        rows=tuple(rows),
        notes=(
            "Each comparison's pairs where only one side succeeded, and the "
            f"{PER_SIDE} with the largest saving and the largest extra cost in calls. "
            "The episode page links to the paired view.",
        ),
    )


def _verdict(row: EpisodeRow) -> str:
    return f"{'solved' if row.success else row.termination}, {row.n_calls} calls"
