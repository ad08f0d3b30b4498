"""Write the static viewer site: one HTML page, its script and style, and data files.

The site needs no network and no server: ``index.html`` opens from a file. Browsers refuse to
``fetch()`` files from a page opened from disk, so data travels as small scripts that hand
their JSON to the page (``harecap.put(name, data)``): ``data/index.js`` carries the runs and one
summary row per episode; ``data/ep/<run>/<episode>.js`` (loaded when an episode opens),
``data/pair/<id>.js``, ``data/library.js`` and ``data/report.js`` (with the report's files in
``report/``) carry the details. The page writes every text of the data as text, and its
Content-Security-Policy (:data:`CSP`) lets no inline script run.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Iterable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from harecap import __version__
from harecap.errors import ConfigError, TrajectoryError
from harecap.trajectory import GroundAbstain, GroundFire
from harecap.view.episode import detail, start_info
from harecap.view.load import Trace, ViewEvent, read_trace
from harecap.view.report_page import copy_report
from harecap.view.runs import (
    RunFiles,
    comparisons,
    episode_key,
    find_runs,
    library,
    name_runs,
    pair_detail,
    run_summary,
)

CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "base-uri 'none'; form-action 'none'"
)
"""The site's Content-Security-Policy (a meta tag of index.html, and a header under --serve):
scripts only from the site's own files, so no inline script or event handler runs, even one a
page wrote by mistake."""
MARKER = ".harecap-view"
"""A file every site holds, so a rebuild may replace the folder (and no other folder)."""
ASSETS = ("index.html", "app.js", "style.css")


@dataclass(frozen=True, slots=True)
class Site:
    """What :func:`build_site` wrote."""

    out: Path
    runs: int
    episodes: int
    pairs: int
    problems: tuple[str, ...]
    """One line per episode file that could not be read completely."""

    @property
    def index(self) -> Path:
        return self.out / "index.html"


def data_script(name: str, data: Any) -> str:
    """A data file: a script handing ``data`` to the page under ``name``.

    >>> print(data_script("index", {"a": [1, 2]}), end="")
    harecap.put("index", {"a":[1,2]});
    """
    return f"harecap.put({json.dumps(name)}, {json.dumps(data, separators=(',', ':'))});\n"


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def _find_report(paths: Iterable[Path]) -> Path | None:
    """``<path>/report/report.md`` of a given folder, else of a given folder's parent.

    The parent is the experiment folder when its run directories are given one by one.
    """
    folders = [p for p in paths if p.is_dir()]
    for folder in [*folders, *(p.resolve().parent for p in folders)]:
        candidate = folder / "report" / "report.md"
        if candidate.is_file():
            return candidate
    return None


def build_site(paths: list[Path], out: Path, *, report: Path | None = None) -> Site:
    """Read every episode under ``paths`` and write the site to ``out``.

    The site is built in a folder beside ``out`` and moved into place when complete; an older
    site at ``out`` is replaced, any other existing folder is refused. ``report`` is a report
    folder (or ``report.md``) to show as a page; by default ``<path>/report/report.md`` when
    one of ``paths`` (or the folder holding one of them) has one.

    Raises:
        ConfigError: ``out`` exists and is not a viewer site, or ``report`` has no report.md.
        TrajectoryError: A path does not exist or holds no episode files.
    """
    _check_out(out)
    report_md = _report_md(report) if report is not None else _find_report(paths)
    runs = find_runs(paths)
    if not runs:
        raise TrajectoryError(
            f"no episode files under {', '.join(map(str, paths))}; pass run directories "
            "(folders holding episodes/*.jsonl)"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    work = out.parent / f".{out.name}.building-{os.getpid()}"
    shutil.rmtree(work, ignore_errors=True)
    try:
        site = _fill(work, out, runs, report_md)
        _swap(work, out)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return site


def _report_md(report: Path) -> Path:
    path = report / "report.md" if report.is_dir() else report
    if not path.is_file():
        raise ConfigError(f"--report {report}: no report.md there; run `harecap report` first")
    return path


def _check_out(out: Path) -> None:
    if out.exists() and not (out.is_dir() and ((out / MARKER).exists() or not any(out.iterdir()))):
        raise ConfigError(
            f"{out} exists and is not a harecap view site; choose another folder with -o"
        )


def _swap(work: Path, out: Path) -> None:
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    if out.exists():
        out.rename(old)
    work.rename(out)
    shutil.rmtree(old, ignore_errors=True)


def _fill(work: Path, out: Path, runs: list[RunFiles], report_md: Path | None) -> Site:
    rows: list[dict[str, Any]] = []
    run_rows: list[dict[str, Any]] = []
    starts: dict[str, dict[str, Any]] = {}
    details: dict[str, dict[str, Any]] = {}
    traces: list[tuple[str, Trace]] = []
    problems: list[str] = []
    for run in runs:
        run_starts, run_rows_here = [], []
        for file in run.files:
            key = episode_key(run.id, file)
            trace = read_trace(file)
            page = detail(trace, key=key, run=run.id)
            _write(work / "data" / "ep" / f"{key}.js", data_script(f"ep/{key}", page))
            if trace.problem:
                problems.append(f"{file}: {trace.problem}")
            if trace.start is not None:
                starts[key] = start_info(trace.start)
                run_starts.append(starts[key])
                details[key] = {"summary": page["summary"], "start": page["start"],
                                "calls": page["calls"], "nodes": page["nodes"]}  # fmt: skip
                trace.events = [e for e in trace.events if _for_library(e)]
                traces.append((key, trace))
            run_rows_here.append(page["summary"])
        rows.extend(run_rows_here)
        run_rows.append(run_summary(run, run_starts, run_rows_here))
    name_runs(run_rows)
    found = comparisons(run_rows, rows, starts)
    n_pairs = 0
    for comparison in found:
        for pair in comparison["pairs"]:
            page = pair_detail(details[pair["base"]], details[pair["method"]])
            _write(work / "data" / "pair" / f"{pair['id']}.js", data_script(f"pair/{pair['id']}",
                   {**pair, **page}))  # fmt: skip
            n_pairs += 1
    rules = library(traces)
    report = copy_report(report_md, work / "report") if report_md else None
    if report is not None:
        _write(work / "data" / "report.js", data_script("report", report))
    _write(work / "data" / "library.js", data_script("library", rules))
    index = {
        "generated": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "version": __version__,
        "runs": run_rows,
        "episodes": rows,
        "comparisons": found,
        "rules": len(rules["rules"]),
        "report": report["source"] if report else None,
    }
    _write(work / "data" / "index.js", data_script("index", index))
    static = resources.files("harecap.view") / "static"
    for name in ASSETS:
        _write(work / name, (static / name).read_text(encoding="utf-8").replace("__CSP__", CSP))
    _write(work / MARKER, "written by harecap view; the folder is replaced on the next run\n")
    return Site(out, len(runs), len(rows), n_pairs, tuple(problems))


def _for_library(event: ViewEvent) -> bool:
    return isinstance(event, GroundFire | GroundAbstain)
