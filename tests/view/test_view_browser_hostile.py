"""Hostile trajectories in the viewer: texts carrying HTML and script show as text, run nothing.

Every text field of the episodes (task ids, labels, subtasks, node and rule ids, rule support,
model names, actions, observations, reasons, errors) and of a report carries payloads that run
script (``window.__pwned``, the page title) if a page wrote them into its HTML. The site is
opened from a file and over HTTP; every page is visited and every fold opened.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import pytest

from harecap.view.serve import site_server
from harecap.view.site import CSP, Site, build_site
from tests.view.hostile import HTML, hostile_runs

Page = Any
PAYLOAD = "".join(HTML)
ROUTES = ("#runs", "#episodes", "#episode/harecap/ep", "#episode/recap/ep", "#pairs",
          "#pair/c0p0", "#library", "#report")  # fmt: skip


@pytest.fixture(scope="module")
def hostile_site(tmp_path_factory: pytest.TempPathFactory) -> Site:
    root = tmp_path_factory.mktemp("hostile")
    runs = hostile_runs(root / "runs", PAYLOAD)
    report = root / "report"
    report.mkdir()
    (report / "report.md").write_text(
        f"# report {PAYLOAD}\n\n> **{PAYLOAD}**\n\n- note {PAYLOAD}\n\n### table {PAYLOAD}\n\n"
        f"| group {PAYLOAD} | calls |\n| --- | ---: |\n| [x](javascript:window.__pwned=1) | 3 |\n"
        f"| [y]({PAYLOAD}) | `{PAYLOAD}` |\n\n*{PAYLOAD}*\n"
    )
    (report / f"plot{HTML[0][:4]}.csv").write_text("a\n")
    return build_site(runs, root / "site", report=report)


@pytest.fixture(scope="module")
def served(hostile_site: Site) -> Iterator[str]:
    server = site_server(hostile_site.out)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


def visit_everything(page: Page, base: str) -> list[str]:
    """Open every page, every tree node and every fold; return what the pages showed."""
    dialogs: list[str] = []

    def dialog(d: Any) -> None:
        dialogs.append(d.message)
        d.dismiss()

    page.page.on("dialog", dialog)
    texts = []
    for route in ROUTES:
        page.page.goto(base + route)
        page.page.wait_for_selector("main h1, main .crumbs")
        for row in page.page.locator(".tree .row").all():
            row.click(position={"x": 2, "y": 2})
        closed = page.page.locator("details:not([open]) > summary:visible")
        for _ in range(50):  # each click opens one fold (and may show folds inside it)
            if not closed.count():
                break
            closed.first.click()
        texts.append(page.page.inner_text("body"))
        if route == "#library":  # a support that is not a number is left out
            assert page.page.inner_text("#rules-table tbody td:nth-child(5)") == "n/a"
        assert page.page.evaluate("window.__pwned") is None, route
        assert "XSS" not in page.page.title(), route
    assert dialogs == []
    return texts


def check_literal(texts: list[str]) -> None:
    runs, episodes, episode, _, pairs, pair, library, report = texts
    assert f"harecap {PAYLOAD}" in runs  # the label
    assert f"model {PAYLOAD}" in runs
    assert f"task {PAYLOAD}" in episodes
    spaced = ("task", "goal", "root", "leaf", "do", "obs", "think", "err", "tb", "detail")
    joined = ("n1", "rule r", "not_a_valid_action", "plan reflex plan")
    for text in [f"{t} {PAYLOAD}" for t in spaced] + [f"{t}{PAYLOAD}" for t in joined]:
        assert text in episode, text
    assert f"rule r{PAYLOAD} score 1.25" in episode
    assert f"plan reflex plan{PAYLOAD} support 2" in episode
    assert f"task {PAYLOAD}" in pairs
    assert f"r{PAYLOAD}" in pair
    assert f"r{PAYLOAD}" in library
    assert f"key {PAYLOAD}" in library
    for text in (f"report {PAYLOAD}", f"group {PAYLOAD}", f"note {PAYLOAD}", f"table {PAYLOAD}"):
        assert text in report, text


def test_hostile_texts_show_as_text_from_a_file(page: Page, hostile_site: Site) -> None:
    texts = visit_everything(page, hostile_site.index.resolve().as_uri())
    check_literal(texts)
    assert page.page.locator("#report a[href^=javascript]").count() == 0


def test_hostile_texts_show_as_text_over_http(page: Page, served: str) -> None:
    check_literal(visit_everything(page, served))


def test_the_site_sends_and_declares_its_content_security_policy(
    hostile_site: Site, served: str
) -> None:
    import urllib.request

    assert "script-src 'self'" in CSP
    assert "'unsafe-inline'" not in CSP
    html = hostile_site.index.read_text()
    assert f'<meta http-equiv="Content-Security-Policy" content="{CSP}">' in html
    assert " on" not in html.split("<body>")[1].replace(" only", "")  # no inline handler
    assert "<script>" not in html
    with urllib.request.urlopen(served + "app.js") as response:
        assert response.headers["Content-Security-Policy"].startswith(CSP)
        assert response.headers["X-Content-Type-Options"] == "nosniff"


def test_the_policy_blocks_an_inline_handler_a_page_would_write(
    chromium: Any, hostile_site: Site, served: str
) -> None:
    """Were a text written into the page as HTML by mistake, its handler still would not run."""
    for base in (hostile_site.index.resolve().as_uri(), served):
        context = chromium.new_context()
        page = context.new_page()
        page.goto(base + "#runs")
        page.wait_for_selector("#runs-table")
        page.evaluate(
            """() => {
              window.__violations = [];
              document.addEventListener("securitypolicyviolation",
                (e) => window.__violations.push(e.violatedDirective));
              const box = document.createElement("div");
              document.body.appendChild(box);
              box.innerHTML = '<img src="data:," onerror="window.__pwned=1">'
                + '<img src="nothing.png" onerror="window.__pwned=2">';
            }"""
        )
        page.wait_for_function("window.__violations.length > 0")
        assert page.evaluate("window.__pwned") is None
        assert any(v.startswith("script-src") for v in page.evaluate("window.__violations"))
        context.close()


def test_an_address_cannot_load_a_script_from_outside_the_data(
    page: Page, hostile_site: Site
) -> None:
    (hostile_site.out / "evil.js").write_text("window.__pwned = 1;\n")
    for route in ("#episode/../../evil", "#pair/..%2F..%2Fevil", "#episode/%2e%2e/%2e%2e/evil"):
        page.page.goto(hostile_site.index.resolve().as_uri() + route)
        page.page.wait_for_selector("main .problem")
        assert "no such page in this site" in page.page.inner_text("main")
        assert page.page.evaluate("window.__pwned") is None
