"""A small table type that renders to Markdown, CSV and LaTeX.

Cells hold raw values; each column says how to show them. In CSV a mean with its standard error
becomes three columns (``x``, ``x_se``, ``x_n``) and an interval two (``x_low``, ``x_high``), so the
files stay machine-readable while Markdown and LaTeX show ``mean ± se``.

>>> t = Table(
...     key="demo",
...     title="Demo",
...     columns=(Column("Method"), Column("Success", "pct"), Column("Calls", "num")),
...     rows=(("recap", MeanSE(0.75, 0.05, 100), MeanSE(31.5, 1.25, 100)),),
... )
>>> print(t.to_markdown())
### Demo
<BLANKLINE>
| Method | Success | Calls |
| --- | ---: | ---: |
| recap | 75.0% ± 5.0 (n=100) | 31.50 ± 1.25 |
>>> print(t.to_csv(), end="")
Method,Success,Success_se,Success_n,Calls,Calls_se,Calls_n
recap,0.75,0.05,100,31.5,1.25,100
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

from harecap.escape import csv_cell, markdown_text
from harecap.report.metrics import Interval, MeanSE

Format = Literal["text", "int", "num", "pct", "p"]
"""How a column shows numbers: ``text`` as is, ``int`` with thousands separators, ``num`` with
two decimals, ``pct`` as a percentage (values are fractions), ``p`` as a p-value."""


class MarkdownCell(str):
    """A cell already written as Markdown (a link, say), shown as it is in ``report.md``.

    Whoever builds one escapes the text parts in it (:func:`harecap.escape.markdown_text`);
    every other text cell, title and note is escaped by the table itself.
    """

    __slots__ = ()


@dataclass(frozen=True, slots=True)
class Shown:
    """A number or interval with its own format, overriding its column's.

    For a column whose rows hold different measures (a success rate in one row, an average of
    tokens in the next).

    >>> _show(Shown(0.1467, "pct"), "num"), _show(Shown(Interval(1.0, 2.5), "num"), "pct")
    ('14.67%', '[1.00, 2.50]')
    """

    value: float | Interval | None
    fmt: Format


Cell = str | int | float | MeanSE | Interval | Shown | None
"""A raw cell value; ``None`` shows as ``n/a``. Text is shown literally in every format (escaped
for Markdown and LaTeX, neutralised for spreadsheets in CSV) unless it is a
:class:`MarkdownCell`; a :class:`Shown` value keeps its own format (in CSV, its raw value)."""


@dataclass(frozen=True, slots=True)
class Column:
    """A column's header and number format."""

    name: str
    fmt: Format = "text"


def texts(*names: str) -> tuple[Column, ...]:
    """Text columns, one per name.

    >>> texts("Model", "Suite")
    (Column(name='Model', fmt='text'), Column(name='Suite', fmt='text'))
    """
    return tuple(Column(name) for name in names)


def ints(*names: str) -> tuple[Column, ...]:
    """Columns of whole numbers, one per name.

    >>> ints("Pairs")
    (Column(name='Pairs', fmt='int'),)
    """
    return tuple(Column(name, "int") for name in names)


@dataclass(frozen=True, slots=True, kw_only=True)
class Table:
    """A titled table with notes (shown under it)."""

    key: str
    """File stem of the table's CSV and LaTeX files."""
    title: str
    columns: tuple[Column, ...]
    rows: tuple[tuple[Cell, ...], ...]
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for row in self.rows:
            if len(row) != len(self.columns):
                raise ValueError(
                    f"table {self.key!r}: a row has {len(row)} cells for {len(self.columns)} "
                    "columns"
                )

    def with_note(self, note: str) -> Table:
        """The same table with ``note`` added after its notes."""
        return replace(self, notes=(*self.notes, note))

    def to_markdown(self) -> str:
        """A Markdown section: a ``###`` title, a pipe table, the notes in italics.

        Text is escaped (:func:`harecap.escape.markdown_text`), so a label or task id shows
        literally and cannot carry HTML or a link; a :class:`MarkdownCell` is kept as written.
        """
        header = "| " + " | ".join(markdown_text(c.name) for c in self.columns) + " |"
        rule = "| " + " | ".join("---" if c.fmt == "text" else "---:" for c in self.columns) + " |"
        body = [
            "| "
            + " | ".join(_markdown_cell(v, c.fmt) for v, c in zip(row, self.columns, strict=True))
            + " |"
            for row in self.rows
        ]
        lines = [f"### {markdown_text(self.title)}", "", header, rule, *body]
        if not self.rows:
            lines.append("| " + " | ".join("" for _ in self.columns) + " |")
        if self.notes:
            lines.append("")
            lines.extend(f"*{markdown_text(note)}*" for note in self.notes)
        return "\n".join(lines)

    def to_csv(self) -> str:
        """CSV with raw numbers: ``x_se``, ``x_n``, ``x_low``, ``x_high`` for composite cells.

        Text cells a spreadsheet would evaluate as formulas are neutralised
        (:func:`harecap.escape.csv_cell`).
        """
        kinds = [_csv_kind(self.rows, i) for i in range(len(self.columns))]
        header: list[str] = []
        for column, kind in zip(self.columns, kinds, strict=True):
            header.extend(csv_cell(name) for name in _csv_names(column.name, kind))
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(header)
        for row in self.rows:
            cells: list[str] = []
            for value, kind in zip(row, kinds, strict=True):
                cells.extend(_csv_values(value, kind))
            writer.writerow(cells)
        return out.getvalue()

    def to_latex(self) -> str:
        """A ``table`` float with a booktabs ``tabular``, the title as caption, notes below."""
        align = "".join("l" if c.fmt == "text" else "r" for c in self.columns)
        lines = [
            "\\begin{table}[t]",
            "\\centering",
            "\\small",
            f"\\caption{{{latex_escape(self.title)}}}",
            f"\\label{{tab:{self.key}}}",
            f"\\begin{{tabular}}{{@{{}}{align}@{{}}}}",
            "\\toprule",
            " & ".join(latex_escape(c.name) for c in self.columns) + " \\\\",
            "\\midrule",
        ]
        for row in self.rows:
            shown = [latex_escape(_show(v, c.fmt)) for v, c in zip(row, self.columns, strict=True)]
            lines.append(" & ".join(shown) + " \\\\")
        lines += ["\\bottomrule", "\\end{tabular}"]
        lines.extend(f"\\par\\footnotesize {latex_escape(note)}" for note in self.notes)
        lines.append("\\end{table}")
        return "\n".join(lines) + "\n"


def pipe_table(
    header: Sequence[str], rows: Sequence[Sequence[str]], *, simulated: bool = False
) -> str:
    """A bare Markdown pipe table of cells as given, as a script prints it to paste elsewhere.

    No title, escaping or alignment (a :class:`Table` has those); with ``simulated`` a last line
    says the rows come from the simulated LLM.

    >>> print(pipe_table(("a", "b"), [("1", "2")], simulated=True))
    | a | b |
    |---|---|
    | 1 | 2 |
    <BLANKLINE>
    SIMULATED: rows come from harecap's simulated LLM, not from a language model.
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    if simulated:
        lines += [
            "",
            "SIMULATED: rows come from harecap's simulated LLM, not from a language model.",
        ]
    return "\n".join(lines)


def _markdown_cell(value: Cell, fmt: Format) -> str:
    if isinstance(value, MarkdownCell):
        return str(value)
    if isinstance(value, str):
        return markdown_text(value)
    return _show(value, fmt)


def _show(value: Cell, fmt: Format) -> str:
    """Format one cell for people.

    >>> _show(0.1467, "pct"), _show(753455.4, "int"), _show(Interval(0.02, 0.2), "pct")
    ('14.67%', '753,455', '[2.00%, 20.00%]')
    >>> _show(0.000012, "p"), _show(None, "num"), _show(MeanSE(0.5, 0.01, 3), "pct")
    ('<0.0001', 'n/a', '50.0% ± 1.0 (n=3)')
    """
    if isinstance(value, Shown):
        return _show(value.value, value.fmt)
    if value is None:
        return "n/a"
    if isinstance(value, str):
        return value
    if isinstance(value, MeanSE):
        if fmt == "pct":
            return f"{100 * value.mean:.1f}% ± {100 * value.se:.1f} (n={value.n})"
        return f"{_number(value.mean, fmt)} ± {_number(value.se, fmt)}"
    if isinstance(value, Interval):
        if fmt == "pct":
            return f"[{100 * value.low:.2f}%, {100 * value.high:.2f}%]"
        return f"[{_number(value.low, fmt)}, {_number(value.high, fmt)}]"
    return _number(value, fmt)


def _number(value: float, fmt: Format) -> str:
    match fmt:
        case "int":
            return f"{value:,.0f}"
        case "num":
            return f"{value:,.2f}"
        case "pct":
            return f"{100 * value:.2f}%"
        case "p":
            return "<0.0001" if value < 1e-4 else f"{value:.4f}"
        case "text":
            return f"{value:g}" if isinstance(value, float) else str(value)


_CsvKind = Literal["plain", "mean", "interval"]


def _csv_kind(rows: Sequence[Sequence[Cell]], index: int) -> _CsvKind:
    for row in rows:
        cell = _raw(row[index])
        if isinstance(cell, MeanSE):
            return "mean"
        if isinstance(cell, Interval):
            return "interval"
    return "plain"


def _raw(cell: Cell) -> Cell:
    return cell.value if isinstance(cell, Shown) else cell


def _csv_names(name: str, kind: _CsvKind) -> list[str]:
    if kind == "mean":
        return [name, f"{name}_se", f"{name}_n"]
    if kind == "interval":
        return [f"{name}_low", f"{name}_high"]
    return [name]


def _csv_values(cell: Cell, kind: _CsvKind) -> list[str]:
    value = _raw(cell)
    if kind == "mean":
        if isinstance(value, MeanSE):
            return [repr(value.mean), repr(value.se), str(value.n)]
        return ["", "", ""]
    if kind == "interval":
        if isinstance(value, Interval):
            return [repr(value.low), repr(value.high)]
        return ["", ""]
    if value is None:
        return [""]
    return [csv_cell(value) if isinstance(value, str) else repr(value)]


_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "±": r"$\pm$",
    "≥": r"$\geq$",
}


def latex_escape(text: str) -> str:
    r"""Escape LaTeX's special characters (and write ``±`` as ``$\pm$``).

    >>> print(latex_escape("14.67% ± 2 & s_1"))
    14.67\% $\pm$ 2 \& s\_1
    """
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)
