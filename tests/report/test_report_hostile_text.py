"""Labels, task ids and model names come from run folders nobody here controls.

Every CSV of a report neutralises cells a spreadsheet would evaluate, and ``report.md`` shows
such text literally (no raw HTML, no link a label smuggled in).
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

from harecap.report.build import build_report, write_report
from tests.report.test_report_build import HARECAP, RECAP, write_episode

FORMULA = '=HYPERLINK("http://evil.example/x","click")'
SCRIPT = '<img src=x onerror="document.title=1">'
LINK = "[open](javascript:alert(1))"
UNESCAPED_PIPE = re.compile(r"(?<!\\)\|")


def _hostile_runs(tmp_path: Path) -> list[Path]:
    recap, harecap = tmp_path / "recap", tmp_path / "harecap"
    for task, spec in RECAP.items():
        write_episode(recap, task, spec, method="recap", model=f"+{SCRIPT}")
    for task, spec in HARECAP.items():
        write_episode(harecap, task, spec, method="harecap", model=f"+{SCRIPT}",
                      settings={"label": f"{FORMULA} {LINK} | x", "grounder": {"kind": "rules",
                                "min_support": 2}})  # fmt: skip
    return [recap, harecap]


def test_no_csv_cell_of_a_report_starts_a_formula(tmp_path: Path) -> None:
    files = write_report(build_report(_hostile_runs(tmp_path)), tmp_path / "out", plots=False)
    csvs = [p for p in files if p.suffix == ".csv"]
    assert len(csvs) >= 5
    seen_label = False
    for path in csvs:
        for row in csv.reader(io.StringIO(path.read_text(encoding="utf-8"))):
            for cell in row:
                assert not cell.startswith(("=", "+", "@")), (path.name, cell)
                seen_label = seen_label or cell == f"'{FORMULA} {LINK} | x"
    assert seen_label  # the label is kept, behind an apostrophe


def test_report_markdown_shows_hostile_labels_literally(tmp_path: Path) -> None:
    write_report(build_report(_hostile_runs(tmp_path)), tmp_path / "out", plots=False)
    markdown = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    assert "<img" not in markdown
    assert "&lt;img src=x onerror=" in markdown
    assert "[open](javascript:" not in markdown
    assert "[open\\](javascript:alert(1)) \\| x" in markdown
    cells = 0
    rows = 0
    for line in markdown.splitlines():  # the label's pipe splits no cell of any table
        if not line.startswith("| "):
            cells = 0
        elif cells == 0:
            cells = len(UNESCAPED_PIPE.findall(line))
        elif "HYPERLINK" in line:
            rows += 1
            assert len(UNESCAPED_PIPE.findall(line)) == cells, line
    assert rows >= 3
