"""Hostile run folders for ``harecap run`` (a resume) and ``harecap report``, and the property
they must keep: exit 0, 1 (episodes errored, as the table says), 2 (one error line) or 3 (a
write failure), never a traceback, and nothing written outside the run folder or the report's
output folder.

``tests/runs/test_fuzz_runs.py`` checks a few examples in CI; ``benchmarks/fuzz_runs.py`` checks
as many as asked for.
"""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / "configs" / "demo-robotouille.yaml"
TINY = ["--model", "sim", "--set", "suite.name=robotouille/tiny", "--set", 'suite.tasks=["tiny/*"]']
SECRET = b"a line of a file outside the run folder\n"


@dataclass(frozen=True)
class Outcome:
    """What a ``harecap`` command line did."""

    code: int
    out: str
    err: str


def harecap(*args: str | Path) -> Outcome:
    """Run the ``harecap`` entry point in this process, as the shell would."""
    from harecap.cli import main

    argv, sys.argv = sys.argv, ["harecap", *map(str, args)]
    out, err = io.StringIO(), io.StringIO()
    try:
        with redirect_stdout(out), redirect_stderr(err):
            try:
                main()
                code = 0
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        sys.argv = argv
    return Outcome(code, out.getvalue(), err.getvalue())


def play_tiny(out: Path) -> None:
    """Play three tiny simulated episodes into ``out`` (the folder every example copies)."""
    argv = [sys.executable, "-c", "from harecap.cli import main; main()", "run", str(DEMO),
            *TINY, "--limit", "3", "-q", "-o", str(out)]  # fmt: skip
    subprocess.run(argv, capture_output=True, timeout=300, check=True)


# -- hostile rows and folders ------------------------------------------------------------------

JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats()
    | st.text(max_size=12),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=6,
)
FIELDS = ["task_id", "sample_index", "status", "success", "termination", "steps", "n_calls",
          "prompt_tokens", "wall_s", "episode_file", "error", "deviations"]  # fmt: skip


@st.composite
def hostile_line(draw: st.DrawFn, rows: list[dict[str, Any]]) -> bytes:
    """One line of a results table: a real row, a retyped one, random JSON or random bytes."""
    kind = draw(st.sampled_from(["row", "retyped", "json", "bytes", "huge"]))
    if kind == "row":
        return json.dumps(draw(st.sampled_from(rows))).encode()
    if kind == "retyped":
        row = dict(draw(st.sampled_from(rows)))
        row[draw(st.sampled_from(FIELDS))] = draw(JSON_VALUES)
        return json.dumps(row).encode()
    if kind == "huge":
        row = dict(draw(st.sampled_from(rows)))
        row[draw(st.sampled_from(["steps", "n_calls", "prompt_tokens", "sample_index"]))] = 10**300
        return json.dumps(row).encode()
    if kind == "json":
        return json.dumps(draw(JSON_VALUES)).encode()
    return draw(st.binary(max_size=60)).replace(b"\n", b" ")


FOLDER_CHANGES = [
    "none", "link results.jsonl", "link manifest.json", "link an episode", "link episodes",
    "link run.lock", "garbage episode", "torn episode", "garbage manifest", "extra episode",
]  # fmt: skip


@dataclass(frozen=True)
class Damage:
    """What an example does to the copy of the played run folder."""

    lines: tuple[bytes, ...]
    torn_tail: bytes
    folder: str
    garbage: bytes


def damages(rows: list[dict[str, Any]]) -> st.SearchStrategy[Damage]:
    """Random and hostile changes to a run folder whose results rows are ``rows``."""
    return st.builds(
        Damage,
        lines=st.lists(hostile_line(rows), max_size=6).map(tuple),
        torn_tail=st.binary(max_size=20).map(lambda b: b.replace(b"\n", b"")),
        folder=st.sampled_from(FOLDER_CHANGES),
        garbage=st.binary(max_size=80),
    )


def damage(run: Path, outside: Path, change: Damage) -> None:
    """Apply ``change`` to the run folder ``run``; links point into ``outside``."""
    (run / "results.jsonl").write_bytes(b"".join(line + b"\n" for line in change.lines)
                                        + change.torn_tail)  # fmt: skip
    episodes = sorted((run / "episodes").iterdir())
    target = outside / "target"
    if change.folder.startswith("link "):
        name = change.folder.removeprefix("link ")
        path = {"an episode": episodes[0], "episodes": run / "episodes"}.get(name, run / name)
        if path.is_dir():
            shutil.move(path, target)
        else:
            if path.exists():
                path.unlink()
            target.write_bytes(SECRET)
        path.symlink_to(target)
    elif change.folder == "garbage episode":
        episodes[0].write_bytes(change.garbage)
    elif change.folder == "torn episode":
        data = episodes[0].read_bytes()
        episodes[0].write_bytes(data[: len(data) // 2])
    elif change.folder == "garbage manifest":
        (run / "manifest.json").write_bytes(change.garbage)
    elif change.folder == "extra episode":
        (run / "episodes" / "tiny__9_extra__42.jsonl").write_bytes(change.garbage)


# -- the property ------------------------------------------------------------------------------


def snapshot(folder: Path, *, leave_out: Path) -> dict[str, bytes | str]:
    """Every file and link under ``folder`` but ``leave_out`` (bytes, or a link's target)."""
    found: dict[str, bytes | str] = {}
    for path in sorted(folder.rglob("*")):
        if path == leave_out or leave_out in path.parents:
            continue
        if path.is_symlink():
            found[str(path)] = str(path.readlink())
        elif path.is_file():
            found[str(path)] = path.read_bytes()
    return found


def check_one(played: Path, work: Path, change: Damage) -> None:
    """Copy ``played`` into ``work``, damage it, resume it and report it; assert the property."""
    run, outside = work / "run", work / "outside"
    shutil.copytree(played, run, symlinks=True)
    outside.mkdir()
    damage(run, outside, change)
    before = snapshot(work, leave_out=run)
    done = harecap("run", DEMO, *TINY, "--limit", "3", "-q", "-o", run)
    check_outcome(done, allowed=(0, 1, 2, 3))
    if done.code == 1:
        assert "errors 0" not in done.out, done.out  # 1 only when episodes errored
    assert snapshot(work, leave_out=run) == before, "the run wrote outside its folder"
    report = work / "report"
    before = snapshot(work, leave_out=report)
    shown = harecap("report", run, "-o", report, "--no-plots")
    check_outcome(shown, allowed=(0, 2))
    assert snapshot(work, leave_out=report) == before, "the report wrote outside its folder"


def check_outcome(done: Outcome, *, allowed: tuple[int, ...]) -> None:
    text = done.out + done.err
    assert done.code in allowed, text
    assert "Traceback" not in text, text
    assert SECRET.decode().strip() not in text, "printed a line of a linked file"
    errors = [line for line in done.err.splitlines() if line.startswith("error:")]
    assert len(errors) == (1 if done.code in (2, 3) else 0), done.err
