"""The viewer site in headless Chromium, over real runs of the simulated LLM.

Each test clicks through a page, compares what it shows with the trajectories and saves a
screenshot (see conftest.SCREENSHOTS). The ``page`` fixture fails a test that logged any console
error or failed to load a file.
"""

from __future__ import annotations

import re
import threading
from collections import Counter
from pathlib import Path
from typing import Any
from urllib.parse import quote

import pytest
from typer.testing import CliRunner

from harecap.cli import app
from harecap.trajectory import Action, GroundFire, LLMCall, NodePush, read_episodes
from harecap.view.serve import site_server
from harecap.view.site import Site

pytestmark = pytest.mark.slow
"""The simulated runs behind these tests take a minute or more to play on a busy machine."""

Page = Any
"""The ``page`` fixture (conftest.Page): ``.page`` is Playwright's page, ``.shot(name)`` saves."""


def url(site: Site, route: str = "") -> str:
    return site.index.resolve().as_uri() + route


def cells(page: Page, selector: str, column: int) -> list[str]:
    texts: list[str] = page.page.locator(
        f"{selector} tbody tr td:nth-child({column})"
    ).all_inner_texts()
    return texts


def test_runs_page_shows_each_run_with_its_totals(
    page: Page, sim_site: Site, sim_runs: tuple[Path, Path]
) -> None:
    page.page.goto(url(sim_site))
    page.page.wait_for_selector("#runs-table tbody tr")
    labels = cells(page, "#runs-table", 1)
    assert [t.splitlines()[0] for t in labels] == ["harecap s=1", "recap"]
    calls = [int(t.replace(",", "")) for t in cells(page, "#runs-table", 9)]
    expected = [
        sum(len(e.of_kind(LLMCall)) for e in read_episodes([run])) for run in sim_runs[::-1]
    ]
    assert calls == expected
    assert page.page.locator("#sim-flag").is_visible()
    page.shot("runs")
    page.page.click("#runs-table tbody tr:nth-child(2) td:first-child a")
    page.page.wait_for_selector("#episodes-table tbody tr")
    assert page.page.inner_text("#ep-count") == "3 of 6 episodes"


def test_episode_table_sorts_and_filters(
    page: Page, sim_site: Site, sim_runs: tuple[Path, Path]
) -> None:
    page.page.goto(url(sim_site, "#episodes"))
    page.page.wait_for_selector("#episodes-table tbody tr")
    assert page.page.inner_text("#ep-count") == "6 of 6 episodes"
    page.page.click("th[data-sort=calls]")
    ascending = [int(t) for t in cells(page, "#episodes-table", 7)]
    assert ascending == sorted(ascending)
    assert len(ascending) == 6
    page.page.click("th[data-sort=calls]")
    assert [int(t) for t in cells(page, "#episodes-table", 7)] == sorted(ascending, reverse=True)
    episodes = read_episodes(list(sim_runs))
    fired = [e for e in episodes if any(a.source == "rule" for a in e.of_kind(Action))]
    page.page.fill("#f-q", "fires>0")
    assert page.page.inner_text("#ep-count") == f"{len(fired)} of 6 episodes"
    threshold = sorted(ascending)[2]
    page.page.fill("#f-q", f"calls>={threshold}")
    shown = [int(t) for t in cells(page, "#episodes-table", 7)]
    assert shown
    assert all(c >= threshold for c in shown)
    assert len(shown) == sum(c >= threshold for c in ascending)
    page.page.fill("#f-q", "")
    page.page.select_option("#f-success", "no")
    failed = sum(not e.success for e in episodes)
    assert page.page.inner_text("#ep-count") == f"{failed} of 6 episodes"
    page.page.select_option("#f-success", "")
    page.shot("episodes")


def test_episode_page_shows_the_plan_tree_and_timeline(
    page: Page, sim_site: Site, sim_runs: tuple[Path, Path]
) -> None:
    episodes = read_episodes([sim_runs[1]])
    episode = max(episodes, key=lambda e: len(e.of_kind(GroundFire)))
    key = f"harecap/{episode.path.stem}"
    page.page.goto(url(sim_site, f"#episode/{key}"))
    page.page.wait_for_selector("#tree .tree")
    pushes = episode.of_kind(NodePush)
    tasks = page.page.locator("#tree .tree .task").all_inner_texts()
    assert tasks == [p.task for p in pushes]
    calls = episode.of_kind(LLMCall)
    assert page.page.inner_text("[data-stat=calls]") == str(len(calls))
    rules = {f.rule_id for f in episode.of_kind(GroundFire) if f.rule_id}
    assert rules, "the HaReCAP episode should have rule fires"
    shown = " ".join(page.page.locator("#tree .src-rule").all_inner_texts())
    assert all(rule in shown for rule in rules)
    actions = episode.of_kind(Action)
    assert page.page.locator("#timeline .step").count() == len(actions)
    assert page.page.locator("#timeline .step .act").all_inner_texts() == [
        a.action for a in actions
    ]
    first_action = episode.events.index(actions[0])
    before = [e for e in episode.events[:first_action] if isinstance(e, LLMCall)]
    fold = page.page.locator("#timeline .step").first.locator("details.step-calls")
    fold.locator("summary").click()
    fold.locator(".call").first.wait_for()  # drawn by the fold's toggle event, after the click
    assert fold.locator(".call").count() == len(before)
    root = pushes[0].node_id
    page.page.click(f"li[data-node={root}] > .row")
    panel = page.page.locator("#node-panel")
    at_root = [c for c in calls if c.node_id == root]
    assert panel.locator(".call").count() == len(at_root)
    assert f"{len(at_root)} calls here" in panel.inner_text()
    first_child = pushes[1].node_id
    assert page.page.locator(f"li[data-node={first_child}]").is_visible()
    page.page.click(f"li[data-node={root}] > .row > button.twist")
    assert not page.page.locator(f"li[data-node={first_child}]").is_visible()
    page.page.click(f"li[data-node={root}] > .row > button.twist")
    page.shot("episode")


def test_paired_view_shows_the_calls_the_rules_removed(
    page: Page, sim_site: Site, sim_runs: tuple[Path, Path]
) -> None:
    page.page.goto(url(sim_site, "#pairs"))
    page.page.wait_for_selector("#pairs-table tbody tr")
    tasks = cells(page, "#pairs-table", 1)
    assert len(tasks) == 3
    page.page.click("#pairs-table tbody tr:first-child td:first-child a")
    page.page.wait_for_selector("#pair-sum")
    base = {e.start.task_id: e for e in read_episodes([sim_runs[0]])}[tasks[0]]
    method = {e.start.task_id: e for e in read_episodes([sim_runs[1]])}[tasks[0]]
    row = page.page.locator("#pair-sum tr", has_text="calls").first.inner_text().split()
    assert row[-2:] == [str(len(base.of_kind(LLMCall))), str(len(method.of_kind(LLMCall)))]
    fires = Counter(a.rule_id for a in method.of_kind(Action) if a.source == "rule")
    if fires:
        shown = Counter(cells(page, "#removed", 2))
        assert shown == fires
    assert page.page.locator("#pair-base .tree").count() == 1
    assert page.page.locator("#pair-method .tree").count() == 1
    page.shot("pair")


def test_library_page_lists_the_rules_that_fired(
    page: Page, sim_site: Site, sim_runs: tuple[Path, Path]
) -> None:
    page.page.goto(url(sim_site, "#library"))
    page.page.wait_for_selector("#rules-table tbody tr")
    fires = Counter(
        a.rule_id
        for e in read_episodes([sim_runs[1]])
        for a in e.of_kind(Action)
        if a.source == "rule"
    )
    ids = cells(page, "#rules-table", 1)
    counts = [int(t) for t in cells(page, "#rules-table", 6)]
    assert dict(zip(ids, counts, strict=True)) == fires
    page.page.click("#rules-table tbody tr:first-child td:last-child a")
    page.page.wait_for_selector("#tree .tree")
    page.page.goto(url(sim_site, "#library"))
    page.page.wait_for_selector("#rules-table tbody tr")
    page.shot("library")


def test_served_site_works_over_http(page: Page, sim_site: Site) -> None:
    server = site_server(sim_site.out)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        port = server.server_address[1]
        page.page.goto(f"http://127.0.0.1:{port}/#episodes")
        page.page.wait_for_selector("#episodes-table tbody tr")
        page.page.click("#episodes-table tbody tr:first-child td:nth-child(2) a")
        page.page.wait_for_selector("#tree")
        assert page.page.locator("#timeline .step").count() > 0
    finally:
        server.shutdown()
        server.server_close()


def test_report_links_open_episodes_in_the_site(
    page: Page, sim_site: Site, sim_runs: tuple[Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "report"
    view = ["--view", str(sim_site.out)]
    result = CliRunner().invoke(
        app, ["report", *map(str, sim_runs), "-o", str(out), "--no-plots", *view]
    )
    assert result.exit_code == 0, result.output
    text = (out / "report.md").read_text()
    assert "### Episodes to look at" in text
    links = re.findall(r"\[(recap|harecap s=1)\]\(([^)]+)\)", text)
    assert links
    label, target = links[-1]
    page.page.goto((out / target.split("#")[0]).resolve().as_uri() + "#" + target.split("#")[1])
    page.page.wait_for_selector("#tree")
    episode = next(e for e in read_episodes(list(sim_runs)) if quote(str(e.path)) in target)
    assert episode.start.task_id in page.page.inner_text("h1.ep-title")
    run = "recap" if label == "recap" else "harecap"
    assert page.page.url.endswith(f"#episode/{run}/{episode.path.stem}")
