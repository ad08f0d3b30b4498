"""Mutation testing of the decision core with mutmut: which changes to a decision no test notices.

    .venv/bin/pip install "mutmut==3.8.*"
    HARECAP_SHARED=../shared .venv/bin/python benchmarks/mutation.py [--max-children N]
        [--narrow | --tests PATH ...] [--rerun-survivors] [FILE ...]

It mutates the files of :data:`CORE` (or the ``FILE`` arguments, paths under ``src/``; no other
file) with the settings of ``[tool.mutmut]`` in ``pyproject.toml`` (the tests of
``tests/rules`` and ``tests/agents``), then prints, per file, the mutants killed, the survivors
and the score. ``--narrow`` runs only the tests that :data:`TESTS` lists for the files (give the
files first), ``--tests`` the tests named. A survivor listed in :data:`EQUIVALENT` with its
reason (a change no behaviour can show, such as a different but equal way of writing a bound)
counts as equivalent, not as surviving; any other survivor is printed with its diff, and the
exit code is 1 while one is left. A mutant that no selected test runs (mutmut's ``no tests``) or
that is not tested yet (``not checked``) is left open the same way.

mutmut writes its work under ``mutants/`` (ignored by git; delete it when done, it is large) and
resumes from it: a plain run tests only the mutants without a result (and those of functions
changed since), ``--rerun-survivors`` tests the open mutants again after tests were added. A
run with another test selection (another ``--narrow`` file set, or a file added to
:data:`TESTS`) tests the files' mutants anew.
To see that a new test kills a survivor, run it against the mutated copy with the mutant on:
``MUTANT_UNDER_TEST=<name> PYTHONPATH=mutants/src python -m pytest tests/... -k <test>`` (only
the files of the last run are mutated there). It needs fork, so it runs on Linux or macOS. Not
part of CI. Times on two shared cores, one mutant at a time (``--max-children 1``),
``--narrow``, first run / ``--rerun-survivors``:

=========================  =======  =================
file                       mutants  time
=========================  =======  =================
rules/ground.py            393      29 min / 40 s
rules/certify.py           170      3 min / 25 s
rules/plans.py             628      8 min / 40 s
rules/canonical.py         178      2 min / 20 s
rules/learn.py             400      4 min
rules/plan_scene.py        122      2 min / 25 s
agents/tree.py             257      2 min / 20 s
agents/context.py          144      1 min / 15 s
=========================  =======  =================

The whole default selection over all of :data:`CORE` takes hours (its stats run alone is long).
No survivor is left open on any of them: ``learn.x_read_leaf_events__mutmut_2`` (``read_text``
with the locale's encoding) is killed by a test that reads a leaf-events file in a subprocess
under an ASCII locale.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = (
    "src/harecap/rules/ground.py",
    "src/harecap/rules/canonical.py",
    "src/harecap/rules/learn.py",
    "src/harecap/rules/certify.py",
    "src/harecap/rules/plans.py",
    "src/harecap/rules/plan_scene.py",
    "src/harecap/agents/tree.py",
    "src/harecap/agents/context.py",
)
TESTS: dict[str, tuple[str, ...]] = {
    "src/harecap/rules/ground.py": (
        "tests/rules/test_ground.py",
        "tests/rules/test_ground_properties.py",
        "tests/rules/test_type_words.py",
        "tests/rules/test_certify.py",
        "tests/rules/test_settings.py",
    ),
    "src/harecap/rules/certify.py": ("tests/rules/test_certify.py", "tests/rules/test_settings.py"),
    "src/harecap/rules/plans.py": ("tests/rules/test_plans.py",),
    "src/harecap/rules/learn.py": (
        "tests/rules/test_learn.py",
        "tests/rules/test_type_words.py",
        "tests/rules/test_plans.py",
    ),
    "src/harecap/rules/canonical.py": (
        "tests/rules/test_canonical.py",
        "tests/rules/test_type_words.py",
    ),
    "src/harecap/rules/plan_scene.py": (
        "tests/rules/test_plan_scene.py",
        "tests/rules/test_plans.py",
        "tests/agents/test_recap_plans.py",
    ),
    "src/harecap/agents/tree.py": (
        "tests/agents/test_tree.py",
        "tests/agents/test_recap.py",
        "tests/agents/test_recap_plans.py",
    ),
    "src/harecap/agents/context.py": (
        "tests/agents/test_context.py",
        "tests/agents/test_calls.py",
        "tests/agents/test_flat.py",
        "tests/agents/test_recap.py",
    ),
}
"""With ``--narrow``: the tests that exercise a file (the stats run then takes about a minute)."""
_G = "harecap.rules.ground."
_C = "harecap.rules.certify."
_P = "harecap.rules.plans."
_K = "harecap.rules.canonical."
_L = "harecap.rules.learn."
_S = "harecap.rules.plan_scene."
_IDS_RECORDED = "given ids become the library's syntax, which with_plans reads first"
_LAZY = "without a matcher the first event builds the same one from the given syntax"
_POSITION = (("scan", 14), ("scan_type_words", 18))
_SLOTTED = "every id of the lower-case text was scanned into the slots: the default is unused"
_ZIP_SAME = "zip's strict: one plan's examples have the same free slots"
_UNTYPED_NONE = "IdMatcher reads typed as a truth value: None is False"
_FLOAT_TIE = "differs only on an exact float tie of the bisection (the CDF or the width)"
_ZIP_CHECKED = "zip's strict: the lengths were compared just before"
_DEFAULT_UNUSED = "error_bounds gives every rule of the library a bound: the default is unused"
_CACHE_ONLY = "the cache of scanned actions only saves time: a miss scans again"
_DRAW_EDGE = "the draw is k/2**64: it equals the rate, or 1, with probability about 2**-53"
_ZIP_NEXT = "zip's strict: where all() reads every pair, the strict zip after it raises the same"
EQUIVALENT: dict[str, str] = {
    **{f"{_G}x__bound__mutmut_{n}": _ZIP_CHECKED for n in (9, 12, 13)},
    **{f"{_G}xǁRuleGrounderǁ_bound_types__mutmut_{n}": _ZIP_CHECKED for n in (12, 15, 16)},
    **{f"{_G}xǁRuleGrounderǁ_certified__mutmut_{n}": _DEFAULT_UNUSED for n in (6, 8, 9)},
    f"{_G}xǁRuleGrounderǁ_is_shadow__mutmut_1": "a rate of 0 draws, and no draw is below 0",
    **{f"{_G}xǁRuleGrounderǁ_is_shadow__mutmut_{n}": _DRAW_EDGE for n in (4, 5, 24)},
    f"{_G}xǁRuleGrounderǁ_is_shadow__mutmut_16": "int.from_bytes is big-endian by default",
    f"{_G}xǁRuleGrounderǁ_candidates__mutmut_1": "by_type's default: its one caller passes it",
    **{f"{_G}xǁRuleGrounderǁ_scan_action__mutmut_{n}": _CACHE_ONLY for n in (1, 2, 4)},
    f"{_G}xǁRuleGrounderǁground__mutmut_40": "every traced rule's outcome is set before it shows",
    f"{_G}xǁRuleGrounderǁground__mutmut_50": "an eligible rule's outcome is set again by matching",
    f"{_C}x_clopper_pearson_upper__mutmut_39": "the bisection is down to 1e-12 in 40 halvings",
    f"{_C}x_clopper_pearson_upper__mutmut_53": "never stopping early moves the bound by < 1e-12",
    **{f"{_C}x_clopper_pearson_upper__mutmut_{n}": _FLOAT_TIE for n in (50, 54)},
    **{
        f"{_C}x_pool_key__mutmut_{n}": "the library pool's key only has to be one string"
        for n in (10, 11)
    },
    f"{_P}x_down_examples__mutmut_14": "the first two events are the start and the root's push",
    f"{_P}x_down_examples__mutmut_24": "no step before and none after: both give no actions",
    f"{_P}x_down_examples__mutmut_29": "an episode has one INIT call, before any other call",
    f"{_P}x_down_examples__mutmut_62": "no node has an empty id or that one: both find no task",
    f"{_P}x__template__mutmut_19": "text[None:i] is text[0:i]",
    **{f"{_P}x__template__mutmut_{n}": _SLOTTED for n in (25, 27, 30)},
    f"{_P}x__binders__mutmut_5": "a free slot's id was found by the pattern: it matches itself",
    f"{_P}xǁ_PlanGroupǁadd__mutmut_4": "counting wordings by two keeps their order",
    **{f"{_P}xǁ_PlanGroupǁadd__mutmut_{n}": _ZIP_SAME for n in (12, 15, 16)},
    f"{_P}x_learn_plans__mutmut_11": _UNTYPED_NONE,
    f"{_P}xǁPlanGrounderǁ__init____mutmut_14": _UNTYPED_NONE,
    **{f"{_K}xǁIdMatcherǁ{f}__mutmut_{n}": "text[None:i] is text[0:i]" for f, n in _POSITION},
    f"{_L}x_read_leaf_events__mutmut_4": "'UTF-8' and 'utf-8' name one codec",
    f"{_L}x_learn_library__mutmut_21": "keeping the episodes without plans only costs memory",
    **{f"{_L}x_learn_library__mutmut_{n}": _IDS_RECORDED for n in (26, 29)},
    **{
        f"{_L}xǁ_Groupǁadd__mutmut_{n}": "zip's strict: one task key has one id count"
        for n in (13, 16, 17)
    },
    f"{_L}xǁ_SyntaxChoiceǁ__init____mutmut_1": "typed's default: its one caller passes it",
    **{f"{_L}xǁ_SyntaxChoiceǁ__init____mutmut_{n}": _LAZY for n in (4, 5)},
    **{f"{_S}xǁSceneǁresolve__mutmut_{n}": _ZIP_NEXT for n in (35, 38, 39)},
    **{f"{_S}xǁSceneǁresolve__mutmut_{n}": _ZIP_CHECKED for n in (43, 46, 47)},
}
"""Mutant name (as ``mutmut results`` prints it) -> why no behaviour can tell it apart."""


_LAUNCH = """
import json, sys
from mutmut.__main__ import cli
from mutmut.configuration import config
narrow = json.loads(sys.argv[1])
settings = config()
settings.only_mutate = narrow["files"]
if narrow["tests"]:
    settings.pytest_add_cli_args_test_selection = narrow["tests"]
cli(args=sys.argv[2:], prog_name="mutmut")
"""
"""Runs mutmut with ``only_mutate`` set to the files asked (no other file gets trampolines, so
the stats run is faster) and, with ``--tests``, only those tests."""


def _mutmut(
    narrow: dict[str, list[str]], *args: str, capture: bool = True
) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-c", _LAUNCH, json.dumps(narrow), *args]
    return subprocess.run(command, cwd=ROOT, capture_output=capture, text=True, check=False)


def _module(path: str) -> str:
    """``src/harecap/rules/ground.py`` -> ``harecap.rules.ground`` (mutmut's mutant prefix)."""
    return path.removeprefix("src/").removesuffix(".py").replace("/", ".")


def _results(narrow: dict[str, list[str]]) -> dict[str, str]:
    """Every mutant's name -> its status (``killed``, ``survived``, ``timeout``, ...)."""
    listed = _mutmut(narrow, "results", "--all", "true")
    found: dict[str, str] = {}
    for line in listed.stdout.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep:
            found[name] = status
    return found


def _drop_plain_copies(files: list[str]) -> None:
    """Remove the plain ``mutants/`` copy of each file (one left by a run that did not mutate
    it is newer than its source, so mutmut would take it as already mutated); mutmut then
    mutates the file again and keeps the results of its unchanged functions."""
    for path in files:
        copy = ROOT / "mutants" / path
        if copy.is_file() and "_mutmut_mutated" not in copy.read_text(encoding="utf-8"):
            copy.unlink()


_OPEN = ("survived", "no tests", "not checked")
"""Not killed: a survivor, a mutant no selected test runs, and one not tested yet."""


def _survivors(results: dict[str, str]) -> list[str]:
    return sorted(n for n, s in results.items() if s in _OPEN and n not in EQUIVALENT)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", default=list(CORE), help="files under src/ to mutate")
    parser.add_argument("--max-children", type=int, default=2, help="mutants tested at once")
    parser.add_argument(
        "--tests",
        nargs="+",
        default=[],
        metavar="PATH",
        help="run only these tests (default: pyproject's pytest_add_cli_args_test_selection)",
    )
    parser.add_argument(
        "--narrow", action="store_true", help="run only the tests that TESTS lists for the files"
    )
    parser.add_argument(
        "--rerun-survivors",
        action="store_true",
        help="test the open mutants (survivors not in EQUIVALENT, and those without a result) "
        "again (after adding tests; a plain run keeps every earlier result)",
    )
    args = parser.parse_args()
    tests = list(args.tests)
    if args.narrow and not tests:
        unlisted = [f for f in args.files if f not in TESTS]
        if unlisted:
            parser.error(f"--narrow: TESTS lists no tests for {', '.join(unlisted)}; use --tests")
        tests = list(dict.fromkeys(t for f in args.files for t in TESTS[f]))
    narrow = {"files": list(args.files), "tests": tests}
    _drop_plain_copies(args.files)
    # only_mutate limits the mutants to the files asked; named mutants are tested again
    names = _survivors(_results(narrow)) if args.rerun_survivors else []
    if names or not args.rerun_survivors:
        run = ("run", "--max-children", str(args.max_children), *names)
        if _mutmut(narrow, *run, capture=False).returncode != 0:
            return 2
    results = _results(narrow)
    left = 0
    for path in args.files:
        prefix = _module(path) + "."
        mine = {n: s for n, s in results.items() if n.startswith(prefix)}
        counts = Counter(
            "equivalent" if n in EQUIVALENT and s == "survived" else s for n, s in mine.items()
        )
        judged = len(mine) - counts["skipped"]
        score = counts["killed"] + counts["timeout"]
        real = judged - counts["equivalent"]
        print(f"{path}: {len(mine)} mutants, {counts['killed']} killed, {counts['timeout']} "
              f"timed out, {counts['survived']} survived, {counts['no tests']} without tests, "
              f"{counts['not checked']} not checked, "
              f"{counts['equivalent']} equivalent: "
              f"score {score}/{real}")  # fmt: skip
        for name, status in sorted(mine.items()):
            if status in _OPEN and name not in EQUIVALENT:
                left += 1
                print(f"--- {name}\n{_mutmut(narrow, 'show', name).stdout.strip()}")
    return 1 if left else 0


if __name__ == "__main__":
    sys.exit(main())
