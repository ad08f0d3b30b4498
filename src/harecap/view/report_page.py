"""A report folder as a page of the viewer site: ``report.md`` as blocks, its plots and tables.

``harecap report`` writes Markdown of a small, fixed shape (headings, a quote, lists, pipe
tables, italic notes, links), so a small reader turns it into blocks of text spans that the
page draws as text: nothing of the report is written into the page as HTML. Links to episodes
(``...index.html#file/<path>``) become links inside the site; links to files of the report
folder point at their copies in the site's ``report/`` folder; other links keep only their text
unless they are http(s) addresses.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Any
from urllib.parse import unquote

from harecap.view.episode import clip

_INLINE = re.compile(r"\[([^\]]*)\]\(([^)\s]*)\)|`([^`]*)`|\*\*(.+?)\*\*|\*([^*]+)\*")
FILES = (".png", ".csv", ".svg", ".tex", ".md")
"""Files of the report folder the site copies (plots, tables, the Markdown itself)."""


def spans(text: str, files: set[str]) -> list[dict[str, str]]:
    """Inline Markdown as spans: ``text``, ``code``, ``strong``, ``em`` or a link.

    >>> spans("a **b** [c](x.csv)", {"x.csv"})
    [{'text': 'a '}, {'strong': 'b'}, {'text': ' '}, {'link': 'c', 'href': 'report/x.csv'}]
    """
    out: list[dict[str, str]] = []
    at = 0
    for m in _INLINE.finditer(text):
        if m.start() > at:
            out.append({"text": text[at : m.start()]})
        label, target, code, strong, em = m.groups()
        if target is not None:
            out.append(_link(label, target, files))
        elif code is not None:
            out.append({"code": code})
        elif strong is not None:
            out.append({"strong": strong.replace("`", "")})
        else:
            out.append({"em": em.replace("`", "")})  # a note: its code shown as plain text
        at = m.end()
    if at < len(text):
        out.append({"text": text[at:]})
    return out


def _link(label: str, target: str, files: set[str]) -> dict[str, str]:
    if "#file/" in target:
        return {"link": label, "route": "file/" + unquote(target.split("#file/", 1)[1])}
    if target in files:
        return {"link": label, "href": f"report/{target}"}
    if re.match(r"https?://", target):
        return {"link": label, "href": target}
    return {"text": label}


def _cells(line: str) -> list[str]:
    inner = line.strip().removeprefix("|").removesuffix("|")
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def blocks(markdown: str, files: set[str]) -> list[dict[str, Any]]:
    """The blocks of a report: headings, paragraphs, quotes, lists and tables, in order."""
    out: list[dict[str, Any]] = []
    lines = markdown.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].rstrip()
        heading = re.match(r"(#{1,6})\s+(.*)", line)
        if not line.strip():
            i += 1
        elif heading:
            level = len(heading.group(1))
            out.append({"type": "h", "level": level, "text": spans(heading.group(2), files)})
            i += 1
        elif line.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(_cells(lines[i]))
                i += 1
            head, *body = rows
            rule = body[0] if body and all(re.fullmatch(r":?-+:?", c) for c in body[0]) else None
            align = ["n" if c.endswith(":") else "" for c in rule] if rule else []
            body = body[1:] if rule else body
            out.append({"type": "table", "head": [spans(c, files) for c in head], "align": align,
                        "rows": [[spans(c, files) for c in r] for r in body]})  # fmt: skip
        elif line.startswith("- "):
            items = []
            while i < len(lines) and lines[i].startswith("- "):
                items.append(spans(lines[i][2:], files))
                i += 1
            out.append({"type": "list", "items": items})
        else:
            kind = "quote" if line.startswith(">") else "p"
            text = []
            while i < len(lines) and lines[i].strip() and not re.match(r"#|\||- ", lines[i]):
                text.append(lines[i].removeprefix(">").strip() if kind == "quote" else lines[i])
                i += 1
            out.append({"type": kind, "text": spans(clip(" ".join(text)), files)})
    return out


def copy_report(report_md: Path, out: Path) -> dict[str, Any]:
    """Copy the report's files into ``out`` and return the page's data.

    The data: ``source`` (the report.md read), ``blocks``, ``plots`` (PNG names) and ``files``
    (the tables' CSV files and the other files copied).
    """
    folder = report_md.parent
    files = sorted(p.name for p in folder.iterdir() if p.is_file() and p.suffix.lower() in FILES)
    out.mkdir(parents=True, exist_ok=True)
    for name in files:
        shutil.copyfile(folder / name, out / name)
    text = report_md.read_text(encoding="utf-8", errors="replace")
    return {
        "source": str(report_md),
        "blocks": blocks(text, set(files)),
        "plots": [n for n in files if n.lower().endswith((".png", ".svg"))],
        "files": [n for n in files if not n.lower().endswith((".png", ".svg"))],
    }
