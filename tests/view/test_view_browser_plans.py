"""Plan reflexes in the viewer, in headless Chromium, over a real simulated run that used them.

The run is HaReCAP with ``--plan-reflexes`` at m = 1 and the library of the viewer tests'
ReCAP run (``conftest.sim_runs``), so the plans it learned fire on the same tasks.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from harecap.cli import app
from harecap.trajectory import Episode, PlanReflex, read_episodes
from harecap.view.site import Site, build_site
from tests.view.conftest import REPO
from tests.view.test_view_browser import url

pytestmark = pytest.mark.slow

Page = Any


def run_id(site: Site, label: str) -> str:
    """The site's id of the run labelled ``label`` (ids are made unique from folder names)."""
    text = (site.index.parent / "data" / "index.js").read_text()
    index = json.loads(text.split(", ", 1)[1].removesuffix(");\n").removesuffix(");"))
    (found,) = [r["id"] for r in index["runs"] if r["label"] == label]
    return str(found)


@pytest.fixture(scope="module")
def planned(
    sim_runs: tuple[Path, Path], robotouille_data: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Site, list[Episode]]:
    base, _ = sim_runs
    run = tmp_path_factory.mktemp("planned") / "harecap-plans"
    args = ["run", str(REPO / "configs/harecap-robotouille-sync.yaml"), "-o", str(run),
            "--model", "sim", "--limit", "3", "-q",
            "--set", f"env.data_dir={json.dumps(str(robotouille_data))}",
            "--library", str(base.parent / "rules.json"), "--plan-reflexes",
            "--set", "grounder.min_support=1"]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    episodes = read_episodes([run])
    assert any(e.of_kind(PlanReflex) for e in episodes), "plan reflexes should fire here"
    return build_site([base, run], run.parent / "site"), episodes


def test_episode_page_marks_plan_reflex_nodes(
    page: Page, planned: tuple[Site, list[Episode]]
) -> None:
    site, episodes = planned
    episode = max(episodes, key=lambda e: len(e.of_kind(PlanReflex)))
    reflexes = episode.of_kind(PlanReflex)
    page.page.goto(url(site, f"#episode/{run_id(site, 'harecap s=1 +plans')}/{episode.path.stem}"))
    page.page.wait_for_selector("#tree .tree")
    assert page.page.inner_text('[data-stat="plan reflexes"]') == str(len(reflexes))
    for reflex in reflexes:
        badge = page.page.locator(f"li[data-node={reflex.node_id}] > .row .badge.src-plan")
        assert badge.count() == 1
        assert f"plan reflex {reflex.rule_id}" in badge.inner_text()
    assert page.page.locator("#tree .badge.src-plan").count() == len(reflexes)
    rows = page.page.locator("#timeline .plan-row").all_inner_texts()
    assert len(rows) == len(reflexes)
    assert all(r.task in row for r, row in zip(reflexes, rows, strict=True))
    first = reflexes[0]
    page.page.click(f"li[data-node={first.node_id}] > .row")
    panel = page.page.locator("#node-panel")
    assert "instead of a DOWN call" in panel.inner_text()
    assert panel.locator(".plan-subtasks li").all_inner_texts() == first.subtasks
    page.shot("episode-plan-reflexes")


def test_episode_table_and_runs_page_count_plan_reflexes(
    page: Page, planned: tuple[Site, list[Episode]]
) -> None:
    site, episodes = planned
    page.page.goto(url(site, "#episodes"))
    page.page.wait_for_selector("#episodes-table tbody tr")
    page.page.fill("#f-q", "plans>0")
    with_plans = sum(bool(e.of_kind(PlanReflex)) for e in episodes)
    total = page.page.inner_text("#ep-count").split(" of ")[1]
    assert page.page.inner_text("#ep-count") == f"{with_plans} of {total}"
    page.page.goto(url(site, "#runs"))
    page.page.wait_for_selector("#runs-table tbody tr")
    headers = page.page.locator("#runs-table thead th").all_inner_texts()
    column = headers.index("Plan reflexes") + 1
    counts = page.page.locator(f"#runs-table tbody tr td:nth-child({column})").all_inner_texts()
    assert sorted(counts) == sorted(["0", str(sum(len(e.of_kind(PlanReflex)) for e in episodes))])
