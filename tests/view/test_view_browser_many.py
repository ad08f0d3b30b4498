"""A site of 206 episodes copied from a simulated one: pages of the table, unfinished episodes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from harecap.trajectory import episode_files
from harecap.view.site import Site, build_site

pytestmark = pytest.mark.slow
"""The simulated runs behind these tests take a minute or more to play on a busy machine."""

Page = Any
"""The ``page`` fixture (conftest.Page)."""


@pytest.fixture(scope="module")
def many(sim_runs: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Site:
    source = min(episode_files([sim_runs[1]]), key=lambda f: f.stat().st_size)
    lines = source.read_text().splitlines(keepends=True)
    start = json.loads(lines[0])
    run = tmp_path_factory.mktemp("many") / "copies"
    for i in range(205):
        start_i = {**start, "task_id": f"{start['task_id']}#{i}", "episode_id": f"e{i}"}
        text = json.dumps(start_i) + "\n" + "".join(lines[1:])
        (run / "episodes").mkdir(parents=True, exist_ok=True)
        (run / "episodes" / f"copy{i:03}.jsonl").write_text(text)
    # A killed episode: no episode_end, an event kind no harecap writes yet, a torn last line.
    extra = {"v": 1, "ts": 1.0, "kind": "macro_step", "node_id": "n0", "pattern": "p-42"}
    killed = [json.dumps({**start, "task_id": "killed"}) + "\n", *lines[1:-1], json.dumps(extra)]
    (run / "episodes" / "killed.jsonl").write_text("".join(killed) + '\n{"v": 1, "ki')
    return build_site([run], run.parent / "site")


def test_the_table_pages_through_many_episodes(page: Page, many: Site) -> None:
    page.page.goto(many.index.resolve().as_uri() + "#episodes")
    page.page.wait_for_selector("#episodes-table tbody tr")
    assert page.page.inner_text("#ep-count") == "206 of 206 episodes"
    assert page.page.locator("#episodes-table tbody tr").count() == 200
    assert "page 1 of 2" in page.page.inner_text("#ep-pages")
    page.page.click("#ep-pages button:has-text('next')")
    assert page.page.locator("#episodes-table tbody tr").count() == 6
    assert "rows 201-206, page 2 of 2" in page.page.inner_text("#ep-pages")
    page.page.fill("#f-q", "#20")
    matching = sum("#20" in f"#{i}" for i in range(205))  # #20 and #200 to #204
    assert page.page.inner_text("#ep-count") == f"{matching} of 206 episodes"
    assert page.page.inner_text("#ep-pages") == ""


def test_an_unfinished_episode_shows_what_it_did(page: Page, many: Site) -> None:
    page.page.goto(many.index.resolve().as_uri() + "#episodes")
    page.page.wait_for_selector("#episodes-table tbody tr")
    page.page.select_option("#f-end", "unfinished")
    assert page.page.inner_text("#ep-count") == "1 of 206 episodes"
    page.page.click("#episodes-table tbody tr td:nth-child(2) a")
    page.page.wait_for_selector("#timeline")
    assert "unfinished" in page.page.inner_text("h1.ep-title")
    assert page.page.locator("#timeline .tl.end").count() == 0
    assert "did not finish" in page.page.inner_text("#timeline .tl.unfinished")
    notes = page.page.locator("#timeline .note-row").all_inner_texts()
    assert any("macro_step" in n and "pattern=p-42" in n for n in notes)
    assert page.page.locator("li[data-node=n0] > .row .badge.note", has_text="macro_step").count()
    page.shot("episode-unfinished")
