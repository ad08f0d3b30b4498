"""How fast the viewer opens a 1,000-episode run in headless Chromium.

    .venv/bin/python benchmarks/view_bench.py                         # runs `harecap demo` first
    .venv/bin/python benchmarks/view_bench.py --from harecap-out/demo --episodes 1000

The 1,000 episodes are real trajectories of the simulated LLM (the demo's runs, or the run
directories given with --from), copied with new task ids until there are enough; each copy
keeps its run, so ReCAP/HaReCAP pairs stay pairs. The site is built with ``harecap view``'s
builder, then opened from its file in Debian's Chromium through Playwright:

- index: from navigation start to the episode table drawn, counting all episodes and showing
  its first page of rows (the goal: under 2 s);
- episode: from opening an episode of the table (its address) to its plan tree and timeline
  drawn (the goal: under 1 s), for the largest episode file and the median over 10 episodes.

Times are measured in the page (``performance.now()``), up to two painted frames after the
last element appeared.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harecap.trajectory import episode_files
from harecap.view.site import build_site

PAGE = 200
"""Rows the episode table draws at a time (app.js)."""
ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip


def synthesise(sources: list[Path], out: Path, total: int) -> int:
    """Copy the episodes under ``sources`` into ``out/<run>/episodes`` until ``total``."""
    files = episode_files(sources)
    if not files:
        sys.exit(f"no episode files under {sources}")
    written, copy = 0, 0
    while written < total:
        for file in files:
            if written == total:
                break
            run = file.parent.parent.name
            lines = file.read_text(encoding="utf-8").splitlines(keepends=True)
            start = json.loads(lines[0])
            start["task_id"] = f"{start['task_id']}#{copy}"
            start["episode_id"] = f"{start['episode_id']}#{copy}"
            target = out / run / "episodes" / f"{file.stem}__copy{copy}.jsonl"
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(json.dumps(start) + "\n" + "".join(lines[1:]), encoding="utf-8")
            written += 1
        copy += 1
    return written


DRAWN = """(sel) => new Promise((done) => {
  const check = () => document.querySelector(sel)
    ? requestAnimationFrame(() => requestAnimationFrame(() => done(performance.now())))
    : setTimeout(check, 5);
  check();
})"""
"""Resolves once ``sel`` exists and two frames were painted after it: the page is drawn."""

OPEN_EPISODE = """async ([key, sel]) => {
  const t0 = performance.now();
  location.hash = "#episode/" + key;
  const shown = await new Promise((done) => {
    const check = () => document.querySelector(sel)
      ? requestAnimationFrame(() => requestAnimationFrame(() => done(performance.now())))
      : setTimeout(check, 5);
    check();
  });
  return shown - t0;
}"""


def open_times(index: Path, n_rows: int, keys: list[str]) -> tuple[float, float, list[float]]:
    """Seconds to draw the index (from navigation start) and each episode (from its click)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        errors: list[str] = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        last_row = f"#episodes-table tbody tr:nth-child({min(n_rows, PAGE)})"
        start = time.perf_counter()
        page.goto(index.resolve().as_uri() + "#episodes", wait_until="commit")
        index_ms = page.evaluate(DRAWN, last_row)
        wall_s = time.perf_counter() - start
        count = page.inner_text("#ep-count")
        if count != f"{n_rows:,} of {n_rows:,} episodes":
            sys.exit(f"the table says {count!r}")
        episode_s = []
        for key in keys:
            episode_s.append(page.evaluate(OPEN_EPISODE, [key, "#timeline .tl"]) / 1000)
            page.go_back()
            page.evaluate(DRAWN, last_row)
        browser.close()
    if errors:
        sys.exit(f"console errors: {errors}")
    return index_ms / 1000, wall_s, episode_s


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--from", dest="sources", type=Path, nargs="*", default=None,
        help="run directories to copy (default: run `harecap demo` first)",
    )  # fmt: skip
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--keep", type=Path, default=None, help="keep the site in this folder")
    args = parser.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="view-bench-"))
    try:
        sources = args.sources
        if not sources:
            demo = work / "demo"
            cli = "from harecap.cli import main; main()"
            cmd = [sys.executable, "-c", cli, "demo", "-q", "--only", "robotouille"]
            subprocess.run([*cmd, "-o", str(demo)], check=True, stdout=subprocess.DEVNULL)
            sources = [demo]
        n = synthesise(sources, work / "runs", args.episodes)
        start = time.perf_counter()
        site = build_site([work / "runs"], args.keep or work / "site")
        build_s = time.perf_counter() - start
        data = site.out / "data"
        size = sum(f.stat().st_size for f in site.out.rglob("*") if f.is_file())
        pages = sorted((data / "ep").rglob("*.js"), key=lambda f: f.stat().st_size)
        largest = pages[-1].relative_to(data / "ep").with_suffix("").as_posix()
        step = max(1, len(pages) // 10)
        sample = [p.relative_to(data / "ep").with_suffix("").as_posix() for p in pages[::step]]
        index_s, wall_s, episode_s = open_times(site.index, n, [largest, *sample[:10]])
        print(f"episodes: {n} in {site.runs} runs ({site.pairs} pairs)")
        print(f"site: built in {build_s:.1f} s, {size / 1e6:.1f} MB, "
              f"index data {(data / 'index.js').stat().st_size / 1e3:.0f} KB")  # fmt: skip
        print(f"index open, navigation start to the table drawn ({n} episodes, first "
              f"{min(n, PAGE)} rows): {index_s:.2f} s "
              f"(goal < 2 s; {wall_s:.2f} s as the driver saw it)")  # fmt: skip
        print(f"episode open, largest ({pages[-1].stat().st_size / 1e3:.0f} KB of data): "
              f"{episode_s[0]:.2f} s (goal < 1 s)")  # fmt: skip
        print(f"episode open, median of {len(episode_s) - 1}: "
              f"{statistics.median(episode_s[1:]):.2f} s, max {max(episode_s):.2f} s")  # fmt: skip
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
