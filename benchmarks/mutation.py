"""Mutation testing of the decision core with mutmut: which changes to a decision no test notices.

    .venv/bin/pip install "mutmut==3.8.*"
    HARECAP_SHARED=../shared .venv/bin/python benchmarks/mutation.py [--max-children N] [FILE ...]

It mutates the files of :data:`CORE` (or the ``FILE`` arguments, paths under ``src/``) with the
settings of ``[tool.mutmut]`` in ``pyproject.toml`` (the tests of ``tests/rules`` and
``tests/agents``), then prints, per file, the mutants killed, the survivors and the score. A
survivor listed in :data:`EQUIVALENT` with its reason (a change no behaviour can show, such as
a different but equal way of writing a bound) counts as equivalent, not as surviving; any other
survivor is printed with its diff, and the exit code is 1 while one is left.

mutmut writes its work under ``mutants/`` (ignored by git) and resumes from it; it needs fork,
so it runs on Linux or macOS. Not part of CI: a full run takes hours on two cores.
"""

from __future__ import annotations

import argparse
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
EQUIVALENT: dict[str, str] = {}
"""Mutant name (as ``mutmut results`` prints it) -> why no behaviour can tell it apart."""


def _mutmut(*args: str) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "mutmut", *args]
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)


def _module(path: str) -> str:
    """``src/harecap/rules/ground.py`` -> ``harecap.rules.ground`` (mutmut's mutant prefix)."""
    return path.removeprefix("src/").removesuffix(".py").replace("/", ".")


def _results() -> dict[str, str]:
    """Every mutant's name -> its status (``killed``, ``survived``, ``timeout``, ...)."""
    listed = _mutmut("results", "--all", "true")
    found: dict[str, str] = {}
    for line in listed.stdout.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep:
            found[name] = status
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", default=list(CORE), help="files under src/ to mutate")
    parser.add_argument("--max-children", type=int, default=2, help="mutants tested at once")
    args = parser.parse_args()
    patterns = [f"{_module(f)}*" for f in args.files]
    ran = _mutmut("run", "--max-children", str(args.max_children), *patterns)
    if ran.returncode != 0:
        print(ran.stdout[-2000:], ran.stderr[-2000:], sep="\n")
        return 2
    results = _results()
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
              f"timed out, {counts['survived']} survived, {counts['equivalent']} equivalent: "
              f"score {score}/{real}")  # fmt: skip
        for name, status in sorted(mine.items()):
            if status == "survived" and name not in EQUIVALENT:
                left += 1
                print(f"--- {name}\n{_mutmut('show', name).stdout.strip()}")
    return 1 if left else 0


if __name__ == "__main__":
    sys.exit(main())
