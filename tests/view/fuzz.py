"""The fuzz property of `harecap view`: any episode files give exit 0 or 2, one line, no traceback.

Shared by ``tests/view/test_view_fuzz.py`` (a few examples in CI) and ``benchmarks/fuzz_view.py``
(as many as asked). Files are well-formed trajectories with hostile strings, numbers and nesting
in their fields, or broken ones: lines that are not JSON, non-UTF-8 bytes, a torn last line.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import sys
import tempfile
from pathlib import Path
from typing import Any
from unittest import mock

from hypothesis import strategies as st

from harecap.cli import main
from tests.view.hostile import HTML, TERMINAL

TEXTS = st.one_of(
    st.text(max_size=40),
    st.sampled_from([*HTML, *TERMINAL, "", "\x00", "\ud800", "../../etc", "a/../../b", "%2e%2e"]),
)
JUNK: st.SearchStrategy[Any] = st.recursive(
    st.one_of(
        st.none(), st.booleans(), st.integers(), st.floats(), TEXTS,
        st.sampled_from([2**70, -1, 0, 1e308, -0.0]),
    ),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(TEXTS, inner, max_size=3)),
    max_leaves=8,
)  # fmt: skip
"""Any JSON value: what a field may hold in a hostile file."""

_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f]")
"""Control characters but newline and tab: output to a file holds none unless a run's text did."""
USAGE = {"prompt_tokens": 10, "completion_tokens": 2}
TEMPLATE: list[dict[str, Any]] = [
    {"kind": "episode_start", "episode_id": "e", "task_id": "t", "env": "robotouille",
     "suite": "s", "goal": "g", "max_steps": 5, "method": "harecap", "model": "m",
     "settings": {"label": "l", "grounder": {"library": "lib.json", "min_support": 1}}},
    {"kind": "node_push", "node_id": "n0", "parent_id": None, "depth": 0, "task": "root"},
    {"kind": "llm_call", "call_id": 1, "node_id": "n0", "prompt_kind": "down", "messages": [],
     "raw": "r", "parsed": {"think": "t", "subtasks": ["s"]}, "usage": USAGE},
    {"kind": "node_push", "node_id": "n1", "parent_id": "n0", "depth": 1, "task": "leaf",
     "call_id": 1},
    {"kind": "ground_abstain", "node_id": "n1", "task": "leaf", "grounder": "exact_shortcut",
     "reason": "not_a_valid_action", "details": {}},
    {"kind": "ground_fire", "node_id": "n1", "task": "leaf", "grounder": "rules", "action": "a",
     "rule_id": "r1", "score": 1.5,
     "details": {"task_key": "k", "rules": [{"rule_id": "r1", "action_key": "a", "support": 2}]}},
    {"kind": "plan_reflex", "node_id": "n0", "task": "root", "planner": "plans",
     "subtasks": ["s"], "rule_id": "p1", "support": 2},
    {"kind": "window_trim", "reason": "token_budget", "n_dropped": 1, "n_messages": 2},
    {"kind": "deviation", "name": "token_budget_trim", "detail": "d"},
    {"kind": "action", "t": 0, "action": "a", "source": "rule", "node_id": "n1",
     "node_task": "leaf", "rule_id": "r1", "valid_actions": ["a", "b"], "observation": "o"},
    {"kind": "node_pop", "node_id": "n1", "reason": "executed"},
    {"kind": "episode_end", "success": True, "steps": 1, "termination": "goal"},
]  # fmt: skip
"""A small valid episode; examples change its fields, drop and repeat its events."""


@st.composite
def events(draw: st.DrawFn) -> list[dict[str, Any]]:
    """The template's events, some left out or repeated, with hostile values in some fields."""
    out = []
    for template in TEMPLATE:
        for _ in range(draw(st.sampled_from([1, 1, 1, 0, 2]))):
            event = {"v": 1, "ts": 1.0, **template}
            for field in list(event):
                change = draw(st.integers(0, 8))
                if change == 0:
                    event[field] = draw(JUNK)
                elif change == 1 and isinstance(event[field], str):
                    event[field] = event[field] + draw(TEXTS)
            if draw(st.integers(0, 8)) == 0:
                event[draw(TEXTS)] = draw(JUNK)
            out.append(event)
    return out


def hostile_example() -> list[bytes]:
    """The template with rich markup and escape codes where the terminal tree prints them."""
    lines = []
    for template in TEMPLATE:
        event = {"v": 1, "ts": 1.0, **template}
        for field in ("node_id", "parent_id", "task", "action", "rule_id", "reason"):
            if isinstance(event.get(field), str) and event["kind"] != "node_pop":
                event[field] = f"{event[field]}[/x]\x1b[2J\x9b31m"
        lines.append(json.dumps(event).encode())
    return [b"\n".join(lines)]


@st.composite
def episode_bytes(draw: st.DrawFn) -> bytes:
    """One episode file: JSON lines, maybe broken by a bad line, bad bytes or a torn end."""
    lines = [json.dumps(e).encode("utf-8", "surrogatepass") for e in draw(events())]
    for _ in range(draw(st.integers(0, 2))):
        odd = [b"\xff\xfe\xfa", b"{", b"[1, 2]", b"null", b'"x"', b"\xef\xbb\xbf{}", b"\x00"]
        bad = draw(st.one_of(st.binary(max_size=20), st.sampled_from(odd)))
        lines.insert(draw(st.integers(0, len(lines))), bad)
    data = b"\n".join(lines)
    if draw(st.booleans()):
        data = data[: draw(st.integers(0, len(data)))]
    return data


def runs_of_files() -> st.SearchStrategy[list[bytes]]:
    """One to three episode files."""
    return st.lists(episode_bytes(), min_size=1, max_size=3)


def _snapshot(root: Path, skip: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() if p.is_file() else b"<dir>"
        for p in sorted(root.rglob("*"))
        if p != skip and skip not in p.parents
    }


def _harecap(args: list[str]) -> tuple[int, str, str, str | None]:
    """Run the ``harecap`` entry point; exit code, stdout, stderr, and an escaped exception."""
    out, err = io.StringIO(), io.StringIO()
    code, escaped = 0, None
    with (
        mock.patch.object(sys, "argv", ["harecap", *args]),
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        try:
            main()
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
        except Exception as e:  # the property: no exception escapes
            escaped = f"{type(e).__name__}: {e}"
    return code, out.getvalue(), err.getvalue(), escaped


def _command_problem(args: list[str], out: Path) -> str | None:
    """Run one command; what broke the property, or ``None``."""
    code, stdout, stderr, escaped = _harecap(args)
    where = f"harecap {' '.join(args[:2])}"
    if escaped:
        return f"{where}: {escaped}"
    if code not in (0, 2):
        return f"{where}: exit code {code}"
    if _CONTROL.search(stdout + stderr):
        return f"{where}: a control character reached the terminal: {stdout + stderr!r:.300}"
    if "Traceback" in stderr or "Traceback" in stdout:
        return f"{where}: a traceback: {stderr[-300:]!r}"
    if code == 2 and len(stderr.strip().splitlines()) != 1:
        return f"{where}: exit 2 with {stderr!r} (one line expected)"
    if code == 0 and args[1] != "--tree":
        if len(stdout.strip().splitlines()) != 1 or not (out / "index.html").is_file():
            return f"{where}: exit 0 but {stdout!r} and no site"
        if any(not line.startswith("warning:") for line in stderr.splitlines()):
            return f"{where}: a stderr line that is no warning: {stderr!r}"
    return None


def view_problem(files: list[bytes]) -> str | None:
    """Run ``harecap view`` (site, then ``--tree``) over ``files``; what broke, or ``None``."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        run = root / "runs" / "run" / "episodes"
        run.mkdir(parents=True)
        for i, data in enumerate(files):
            (run / f"ep{i}.jsonl").write_bytes(data)
        out = root / "out" / "site"
        before = _snapshot(root, out.parent)
        for args in (["view", str(root / "runs"), "-o", str(out)],
                     ["view", "--tree", str(run / "ep0.jsonl")]):  # fmt: skip
            problem = _command_problem(args, out)
            if problem:
                return problem
        after = _snapshot(root, out.parent)
        if after != before:
            changed = sorted(set(after) ^ set(before)) or [
                k for k in after if after[k] != before[k]
            ]
            return f"files outside the output folder changed: {changed[:5]}"
        left = sorted(p.name for p in out.parent.iterdir()) if out.parent.exists() else []
        if left not in ([], ["site"]):
            return f"left beside the output folder: {left}"
    return None
