"""What a new user needs to read the site: the report as a page, run names that tell runs apart,
rule links, a legend, one row per trim, plural counts, and a layout that holds at 800 px.

Screenshots of each page at 1280 and 800 px go to conftest.SCREENSHOTS.
"""

from __future__ import annotations

import shutil
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from harecap.cli import app
from harecap.trajectory import GroundFire, read_episodes
from harecap.view.serve import site_server
from harecap.view.site import Site, build_site
from tests.view.hostile import hostile_runs
from tests.view.test_view_browser import url

pytestmark = pytest.mark.slow

Page = Any


@pytest.fixture(scope="module")
def folded(sim_runs: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Site:
    """The ReCAP run, its HaReCAP run as two held-out folds (one label), a report of all three."""
    root = tmp_path_factory.mktemp("folded")
    base = root / "exp" / "recap"
    shutil.copytree(sim_runs[0], base)
    folds = [root / "exp" / f"harecap-s1-heldout-{f}" for f in (1, 2)]
    for fold in folds:
        shutil.copytree(sim_runs[1], fold)
    report = root / "exp" / "report"
    result = CliRunner().invoke(app, ["report", str(base), str(folds[0]), "-o", str(report)])
    assert result.exit_code == 0, result.output
    return build_site([base, *folds], root / "site")


@pytest.fixture(scope="module")
def served(folded: Site) -> Iterator[str]:
    server = site_server(folded.out)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


def test_the_report_is_a_page_of_the_site_linked_both_ways(
    page: Page, folded: Site, served: str
) -> None:
    report = folded.out.parent / "exp" / "report"
    markdown = (report / "report.md").read_text()
    for base in (url(folded), served):
        page.page.goto(base + "#runs")
        page.page.click("#report-link")
        page.page.wait_for_selector("#report .report-table")
        assert page.page.url.endswith("#report")
        assert page.page.inner_text("#report h1") == "harecap report"
        tables = page.page.locator("#report .report-table").count()
        assert tables == markdown.count("\n### ")
        assert "<" not in page.page.inner_text("#report")  # Markdown drawn, not shown raw
        assert "|" not in page.page.inner_text("#report h3")
        plots = sorted(p.name for p in report.glob("*.png"))
        assert plots, "the report should have plots (matplotlib is a dev dependency)"
        images = page.page.locator("#report-plots img")
        assert images.count() == len(plots)
        assert all(w > 0 for w in images.evaluate_all("(xs) => xs.map((x) => x.naturalWidth)"))
        page.page.locator("#report a", has_text="recap").first.click()  # a label: its episodes
        page.page.wait_for_selector("#episodes-table tbody tr")
        assert page.page.inner_text("#ep-count") == "3 of 9 episodes"
    page.shot("report")
    page.page.set_viewport_size({"width": 800, "height": 900})
    page.page.goto(url(folded, "#report"))
    page.page.wait_for_selector("#report .report-table")
    page.shot("report-800")


def test_runs_and_pairs_are_named_by_suite_method_fold_and_support(
    page: Page, folded: Site
) -> None:
    page.page.goto(url(folded, "#runs"))
    page.page.wait_for_selector("#runs-table tbody tr")
    names = [
        t.splitlines()[0]
        for t in page.page.locator("#runs-table tbody td:first-child").all_inner_texts()
    ]
    assert sorted(names) == ["harecap s=1 · fold 1", "harecap s=1 · fold 2", "recap"]
    heads = page.page.locator("#runs-table thead th").all_inner_texts()
    assert {"Suite", "Method", "Support m", "Fold"} <= set(heads)
    supports = page.page.locator(f"#runs-table tbody td:nth-child({heads.index('Support m') + 1})")
    assert sorted(supports.all_inner_texts()) == ["1", "1", "\N{EN DASH}"]
    comparisons = page.page.locator("#comparisons li a").all_inner_texts()
    assert comparisons == [
        "harecap s=1 · fold 1 vs recap · robotouille/synchronous",
        "harecap s=1 · fold 2 vs recap · robotouille/synchronous",
    ]
    page.page.goto(url(folded, "#pairs"))
    page.page.wait_for_selector("#pairs-table")
    options = page.page.locator("#f-comp option").all_inner_texts()
    assert options == comparisons
    page.page.goto(url(folded, "#episodes"))
    page.page.wait_for_selector("#episodes-table tbody tr")
    runs = page.page.locator("#f-run option").all_inner_texts()[1:]
    assert len(set(runs)) == 3
    assert all(r.endswith(" · robotouille/synchronous") for r in runs)


def test_a_rule_links_to_the_library_filtered_by_benchmark(
    page: Page, sim_site: Site, sim_runs: tuple[Path, Path]
) -> None:
    episode = max(read_episodes([sim_runs[1]]), key=lambda e: len(e.of_kind(GroundFire)))
    fire = next(f for f in episode.of_kind(GroundFire) if f.rule_id)
    page.page.goto(url(sim_site, f"#episode/harecap/{episode.path.stem}"))
    page.page.wait_for_selector("#tree .tree")
    page.page.locator("#tree a.src-rule", has_text=f"rule {fire.rule_id} ").first.click()
    page.page.wait_for_selector("#rules-table tbody tr")
    assert page.page.input_value("#f-bench") == episode.start.env
    assert page.page.locator("#f-bench option").all_inner_texts() == [
        "all benchmarks",
        episode.start.env,
    ]
    rows = page.page.locator("#rules-table tbody tr")
    assert rows.count() == 1
    assert rows.first.get_attribute("class") == "picked"
    assert page.page.inner_text("#rules-table tbody td:first-child") == fire.rule_id
    page.page.fill("#f-rule", "")
    assert rows.count() == len(
        {
            f.rule_id
            for e in read_episodes([sim_runs[1]])
            for f in e.of_kind(GroundFire)
            if f.rule_id
        }
    )
    page.page.select_option("#f-bench", "")
    page.page.click("#legend summary")
    legend = page.page.inner_text("#legend")
    assert "exact_shortcut: not_a_valid_action" in legend
    assert "Not an error" in legend
    assert "1.6·(n+1)/(n+2) + 0.1·min(n, 10)" in legend
    assert "rules: below_support" in legend
    page.shot("library")


def test_episode_page_explains_folds_trims_and_counts_in_words(page: Page, tmp_path: Path) -> None:
    site = build_site(hostile_runs(tmp_path / "runs", "plain"), tmp_path / "site")
    page.page.goto(url(site, "#episode/recap/ep"))
    page.page.wait_for_selector("#timeline")
    trims = page.page.locator("#timeline .trim-row")
    assert trims.count() == 1
    assert "dropped 2 old messages to fit the token budget; 3 left" in trims.inner_text()
    assert "token_budget_trim" in trims.inner_text()
    notes = page.page.locator("#timeline .note-row").all_inner_texts()
    assert not any("deviation name=token_budget_trim" in n for n in notes)
    assert "1 call ·" in page.page.inner_text("#tree li[data-node=n0plain] > .row")
    assert "1 calls" not in page.page.inner_text("main")
    assert page.page.inner_text("#all-calls summary") == "All 2 calls"
    assert "after 1 step" in page.page.inner_text("#timeline .tl.end")
    page.page.click("#legend summary")
    assert "ReCAP's exact-name shortcut did not apply" in page.page.inner_text("#legend")


ROUTES = ("#runs", "#episodes", "#episode/{ep}", "#pairs", "#pair/c0p0", "#library", "#report")


def test_the_layout_holds_at_800_pixels(
    page: Page, folded: Site, sim_runs: tuple[Path, Path]
) -> None:
    episode = max(read_episodes([sim_runs[1]]), key=lambda e: len(e.of_kind(GroundFire)))
    ep = f"harecap-s1-heldout-1/{episode.path.stem}"
    for width in (1280, 800):
        page.page.set_viewport_size({"width": width, "height": 900})
        for route in ROUTES:
            page.page.goto(url(folded, route.format(ep=ep)))
            page.page.wait_for_selector("main h1, main .crumbs")
            page.page.wait_for_timeout(100)
            tops = page.page.evaluate(
                """() => [...document.querySelectorAll('.brand, nav a:not([hidden]), #sim-flag')]
                    .map((e) => e.getBoundingClientRect())
                    .map((r) => (r.top + r.bottom) / 2)"""
            )
            assert max(tops) - min(tops) < 6, (width, route, tops)  # the header is one line
            wide = page.page.evaluate("document.scrollingElement.scrollWidth")
            assert wide <= width, (width, route, wide)
            overflowing = page.page.evaluate(
                """() => [...document.querySelectorAll(
                      '.pane, .panel, .stats, .crumbs, h1, .legend, .report, .filters')]
                    .filter((e) => e.scrollWidth > e.clientWidth + 1)
                    .map((e) => e.className || e.tagName)"""
            )
            assert overflowing == [], (width, route)
            name = route.split("/")[0].lstrip("#")
            page.shot(f"{name}-{width}")
