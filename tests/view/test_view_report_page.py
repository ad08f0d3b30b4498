"""A report's Markdown as blocks of text spans for the site's report page."""

from __future__ import annotations

from pathlib import Path

from harecap.view.report_page import blocks, copy_report

REPORT = """# harecap report

> **SIMULATED MODEL: not a model's results.**

- 6 finished episodes

### Success rate

| Model | Calls |
| --- | ---: |
| [recap](../view/index.html#file/%2Fruns%2Fa%20b.jsonl) | 3 |
| [x](javascript:window.x=1) | [table](success.csv) |
| a \\| b | [site](https://example.org/x) |

*Mean ± standard error; `harecap run --retry-errors` plays them again.*
"""


def test_report_markdown_becomes_blocks_of_text() -> None:
    found = blocks(REPORT, {"success.csv"})
    assert [b["type"] for b in found] == ["h", "quote", "list", "h", "table", "p"]
    assert found[0] == {"type": "h", "level": 1, "text": [{"text": "harecap report"}]}
    assert found[1]["text"] == [{"strong": "SIMULATED MODEL: not a model's results."}]
    table = found[4]
    assert table["align"] == ["", "n"]
    assert table["head"] == [[{"text": "Model"}], [{"text": "Calls"}]]
    first, second, third = table["rows"]
    assert first[0] == [{"link": "recap", "route": "file//runs/a b.jsonl"}]
    assert second == [[{"text": "x"}], [{"link": "table", "href": "report/success.csv"}]]
    assert third == [[{"text": "a | b"}], [{"link": "site", "href": "https://example.org/x"}]]
    assert found[5]["text"] == [
        {"em": "Mean ± standard error; harecap run --retry-errors plays them again."}
    ]


def test_copy_report_copies_plots_and_tables(tmp_path: Path) -> None:
    folder = tmp_path / "report"
    folder.mkdir()
    (folder / "report.md").write_text(REPORT)
    (folder / "success.csv").write_text("a\n1\n")
    (folder / "success.png").write_bytes(b"\x89PNG")
    (folder / "notes.bin").write_bytes(b"x")
    page = copy_report(folder / "report.md", tmp_path / "site" / "report")
    assert page["plots"] == ["success.png"]
    assert page["files"] == ["report.md", "success.csv"]
    assert sorted(p.name for p in (tmp_path / "site" / "report").iterdir()) == [
        "report.md", "success.csv", "success.png"
    ]  # fmt: skip
