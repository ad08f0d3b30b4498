"""The site's own files: one place turns HTML into page content, no inline script anywhere."""

from __future__ import annotations

import re
from importlib import resources

STATIC = resources.files("harecap.view") / "static"


def test_html_reaches_the_page_in_one_place_only() -> None:
    script = (STATIC / "app.js").read_text(encoding="utf-8")
    sinks = re.findall(r"\.(innerHTML|outerHTML|insertAdjacentHTML)\b|document\.write", script)
    assert sinks == ["innerHTML", "insertAdjacentHTML"]  # render() and append(), fed by h``
    assert "const render = (el, value) => { el.innerHTML = html(value); };" in script
    assert (
        'const append = (el, value) => { el.insertAdjacentHTML("beforeend", html(value)); };'
        in script
    )
    assert not re.search(r"\.on[a-z]+\s*=", script)  # handlers are added, never set as text
    assert "eval(" not in script
    assert "new Function" not in script


def test_the_page_has_no_inline_script_or_handler() -> None:
    page = (STATIC / "index.html").read_text(encoding="utf-8")
    assert '<meta http-equiv="Content-Security-Policy" content="__CSP__">' in page
    assert re.findall(r"<script[^>]*>", page) == ['<script src="app.js">']
    assert not re.search(r"\son[a-z]+=", page)
