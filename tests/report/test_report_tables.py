"""Table rendering: Markdown, CSV with raw numbers, escaped LaTeX."""

from __future__ import annotations

import csv
import io

import pytest

from harecap.report.metrics import Interval, MeanSE
from harecap.report.tables import Column, Table

TABLE = Table(
    key="t",
    title="Cost & success_rate",
    columns=(
        Column("Method"),
        Column("Tokens", "int"),
        Column("Red.", "pct"),
        Column("CI", "pct"),
        Column("p", "p"),
    ),
    rows=(
        ("recap", MeanSE(753455.0, 1200.5, 64), "", None, 1.0),
        ("harecap_s2", MeanSE(658777.0, 1100.0, 64), 0.1467, Interval(0.1, 0.2), 0.00001),
    ),
    notes=("50% of tasks",),
)


def test_markdown_formats_numbers_for_people() -> None:
    text = TABLE.to_markdown()
    assert "| harecap_s2 | 658,777 ± 1,100 | 14.67% | [10.00%, 20.00%] | <0.0001 |" in text
    assert "| recap | 753,455 ± 1,200 |  | n/a | 1.0000 |" in text
    assert text.endswith("*50% of tasks*")


def test_csv_keeps_raw_numbers_and_splits_composites() -> None:
    rows = list(csv.reader(io.StringIO(TABLE.to_csv())))
    assert rows[0] == [
        "Method",
        "Tokens",
        "Tokens_se",
        "Tokens_n",
        "Red.",
        "CI_low",
        "CI_high",
        "p",
    ]
    assert rows[2] == ["harecap_s2", "658777.0", "1100.0", "64", "0.1467", "0.1", "0.2", "1e-05"]
    assert rows[1][5:7] == ["", ""]


def test_latex_escapes_and_uses_booktabs() -> None:
    tex = TABLE.to_latex()
    assert "\\caption{Cost \\& success\\_rate}" in tex
    assert (
        "harecap\\_s2 & 658,777 $\\pm$ 1,100 & 14.67\\% & [10.00\\%, 20.00\\%] & <0.0001 \\\\"
        in tex
    )
    assert "\\toprule" in tex
    assert "\\bottomrule" in tex
    assert "50\\% of tasks" in tex


def test_rows_must_match_columns() -> None:
    with pytest.raises(ValueError, match="2 cells for 1 columns"):
        Table(key="x", title="x", columns=(Column("a"),), rows=(("a", "b"),))
