"""Hostile trajectories and libraries through `harecap rules learn / show / audit`.

Run folders and libraries are shared between people: any field of any line may hold anything.
The invariant, for every mutated input: the command exits 0 or 2, an error is one line (no
traceback), and nothing is written but the named output.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harecap.cli import main

REPO = Path(__file__).resolve().parents[2]
HOSTILE_VALUES = st.one_of(
    st.sampled_from(["<script>alert(1)</script>", "\x1b[31m\x07", "[/x] [bold]", "", "\x00",
                     "../../etc/passwd", "=cmd|' /C calc'!A0", "# {{ x }}"]),
    st.text(max_size=40),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.none(),
    st.booleans(),
    st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)  # fmt: skip
FUZZ = settings(
    max_examples=20,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def harecap(*argv: str | Path) -> tuple[int, str, str]:
    """The real entry point, in process: exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    old = sys.argv
    sys.argv = ["harecap", *map(str, argv)]
    code = 0
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            main()
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        sys.argv = old
    return code, out.getvalue(), err.getvalue()


def check(code: int, err: str) -> None:
    assert code in (0, 2), err
    assert "Traceback" not in err
    if code == 2:
        assert err.startswith("error: "), err
        assert err.count("error: ") == 1, err


@pytest.fixture(scope="module")
def played(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A real ReCAP run on harecap's tiny Robotouille tasks and the library learned from it."""
    return play_tiny(tmp_path_factory.mktemp("played"))


def play_tiny(root: Path) -> tuple[Path, Path]:
    """Play two tiny simulated ReCAP episodes into ``root/run``; learn ``root/lib.json``."""
    with pytest.MonkeyPatch.context() as patch:
        patch.delenv("HARECAP_DATA_DIR", raising=False)
        patch.setenv("XDG_CACHE_HOME", str(root / "cache"))
        code, _, err = harecap(
            "run", REPO / "configs" / "recap-robotouille-sync.yaml", "--model", "sim",
            "--set", "suite.name=robotouille/tiny", "--set", "model.tokenizer=none",
            "--limit", "2", "-o", root / "run", "-q",
        )  # fmt: skip
        assert code == 0, err
        code, _, err = harecap("rules", "learn", root / "run", "-o", root / "lib.json")
        assert code == 0, err
    return root / "run", root / "lib.json"


def _mutate(data: Any, choices: list[int], value: Any) -> Any:
    """``data`` with the value at a path picked by ``choices`` replaced by ``value``."""
    if not choices or not isinstance(data, (dict, list)) or not data:
        return value
    keys = list(data) if isinstance(data, dict) else list(range(len(data)))
    key = keys[choices[0] % len(keys)]
    copy = dict(data) if isinstance(data, dict) else list(data)
    copy[key] = _mutate(data[key], choices[1:], value)
    return copy


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}  # fmt: skip


LINE_FAULTS = st.sampled_from(["none", "garbage", "torn", "not_utf8", "deep", "empty_file"])


def trajectory_case(
    run: Path, library: Path, work: Path, line: int, path: list[int], value: Any, fault: str
) -> None:
    """One hostile trajectory through ``rules learn`` and ``rules audit``; asserts the invariant."""
    copy = work / "run"
    shutil.copytree(run, copy)
    episode = sorted((copy / "episodes").glob("*.jsonl"))[0]
    lines = episode.read_text(encoding="utf-8").splitlines()
    index = line % len(lines)
    lines[index] = json.dumps(_mutate(json.loads(lines[index]), path, value))
    text = "\n".join(lines) + "\n"
    raw = {
        "none": text.encode(),
        "garbage": (text + "{not json\n" + text).encode(),
        "torn": text.encode()[: len(text) // 2],
        "not_utf8": text.encode() + b"\xff\xfe\n",
        "deep": text.encode() + b"[" * 100_000 + b"\n",
        "empty_file": b"",
    }[fault]
    episode.write_bytes(raw)
    before = _snapshot(copy)
    code, _, err = harecap("rules", "learn", copy, "-o", work / "learned.json")
    check(code, err)
    code, _, err = harecap("rules", "audit", library, copy)
    check(code, err)
    assert _snapshot(copy) == before  # the run folder is read, never written
    assert {p.name for p in work.iterdir()} <= {"run", "learned.json"}


def library_case(run: Path, library: Path, work: Path, path: list[int], value: Any) -> None:
    """One hostile library through ``rules show`` and ``rules audit`` (asserts the invariant)."""
    hostile = work / "lib.json"
    hostile.write_text(json.dumps(_mutate(json.loads(library.read_text()), path, value)))
    commands: list[list[str | Path]] = [
        ["rules", "show", hostile],
        ["rules", "audit", hostile, run],
    ]
    for argv in commands:
        code, out, err = harecap(*argv)
        check(code, err)
        assert "\x1b" not in out  # no terminal control sequence from the file reaches the screen
    assert sorted(p.name for p in work.iterdir()) == ["lib.json"]


TRAJECTORY_CASES = {
    "line": st.integers(min_value=0, max_value=200),
    "path": st.lists(st.integers(min_value=0, max_value=50), max_size=4),
    "value": HOSTILE_VALUES,
    "fault": LINE_FAULTS,
}
LIBRARY_CASES = {
    "path": st.lists(st.integers(min_value=0, max_value=50), min_size=1, max_size=4),
    "value": HOSTILE_VALUES,
}


@FUZZ
@given(**TRAJECTORY_CASES)
def test_hostile_trajectories_through_learn_and_audit(
    played: tuple[Path, Path],
    tmp_path_factory: pytest.TempPathFactory,
    line: int,
    path: list[int],
    value: Any,
    fault: str,
) -> None:
    trajectory_case(*played, tmp_path_factory.mktemp("case"), line, path, value, fault)


@FUZZ
@given(**LIBRARY_CASES)
def test_hostile_libraries_through_show_and_audit(
    played: tuple[Path, Path],
    tmp_path_factory: pytest.TempPathFactory,
    path: list[int],
    value: Any,
) -> None:
    library_case(*played, tmp_path_factory.mktemp("lib"), path, value)


def test_rules_show_prints_no_control_sequence_of_a_well_formed_library(tmp_path: Path) -> None:
    from harecap.rules import LibrarySettings, Rule, RuleLibrary

    rule = Rule(task_key="cut \x1b]0;owned\x07onion#", action_key="cut onion# \x1b[2J", support=3)
    path = tmp_path / "lib.json"
    RuleLibrary([rule], settings=LibrarySettings(env="robotouille")).save(path)
    code, out, err = harecap("rules", "show", path)
    assert code == 0, err
    assert "onion#" in out
    assert "\x1b" not in out
    assert "\x07" not in out
