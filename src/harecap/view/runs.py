"""Runs, comparisons and the rule library, from the summaries and trees of their episodes.

A *run* is a folder holding ``episodes/`` (or a plain folder of episode files). Runs are paired
as the report pairs groups: each run that is not ReCAP is compared with every ReCAP run of the
same suite and model, episode by episode on ``(task id, sample index)``.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harecap.trajectory import GroundAbstain, GroundFire, episode_files
from harecap.view.episode import library_of
from harecap.view.load import Trace


@dataclass(frozen=True, slots=True)
class RunFiles:
    """One run: a short id used in page addresses, its folder and its episode files."""

    id: str
    path: Path
    files: tuple[Path, ...]


def slug(text: str) -> str:
    """A name safe in a file path and a page address.

    >>> slug("robotouille/harecap s=2")
    'robotouille-harecap-s-2'
    """
    return re.sub(r"[^A-Za-z0-9_.]+", "-", text).strip("-.") or "run"


def find_runs(paths: Iterable[Path]) -> list[RunFiles]:
    """Split the episode files under ``paths`` into runs, each with a unique id.

    Raises:
        TrajectoryError: A path does not exist.
    """
    by_run: dict[Path, list[Path]] = {}
    for file in episode_files(paths):
        folder = file.parent.parent if file.parent.name == "episodes" else file.parent
        by_run.setdefault(folder, []).append(file)
    folders = sorted(by_run)
    if len(folders) == 1:
        names = [folders[0].resolve().name]
    else:
        root = Path(_common([f.resolve() for f in folders]))
        names = [str(f.resolve().relative_to(root)) for f in folders]
    runs, used = [], set()
    for folder, name in zip(folders, names, strict=True):
        run_id, n = slug(name), 2
        while run_id in used:
            run_id, n = f"{slug(name)}-{n}", n + 1
        used.add(run_id)
        runs.append(RunFiles(run_id, folder, tuple(by_run[folder])))
    return runs


def _common(paths: Sequence[Path]) -> str:
    parts = [p.parts for p in paths]
    shared = []
    for column in zip(*parts, strict=False):
        if len(set(column)) != 1:
            break
        shared.append(column[0])
    return str(Path(*shared)) if shared else "/"


def episode_key(run_id: str, file: Path) -> str:
    """The id of an episode in the site: ``<run id>/<file name without .jsonl>``."""
    return f"{run_id}/{slug(file.stem)}"


def run_summary(run: RunFiles, starts: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]],
                ) -> dict[str, Any]:  # fmt: skip
    """One row of the runs table, from its episodes' start facts and summary rows."""

    def values(name: str) -> str:
        return ", ".join(sorted({str(s[name]) for s in starts})) or "?"

    finished = [r for r in rows if r["termination"] not in ("unfinished", "unreadable")]
    label, method = values("label"), values("method")
    supports = sorted({s["support"] for s in starts if s["support"] is not None})
    fold = fold_of(run.path, {s["library"] for s in starts if s["library"]})
    return {
        "id": run.id,
        "path": str(run.path),
        "name": run_name(label, method, supports, fold),
        "label": label,
        "method": method,
        "support": ", ".join(map(str, supports)) or None,
        "fold": fold,
        "model": values("model"),
        "simulated": any(s["simulated"] for s in starts),
        "suite": values("suite"),
        "env": values("env"),
        "episodes": len(rows),
        "finished": len(finished),
        "success": sum(r["success"] for r in rows),
        "calls": sum(r["calls"] for r in rows),
        "tokens": sum(r["tokens"] for r in rows),
        "fires": sum(r["fires"] for r in rows),
        "shortcuts": sum(r["shortcuts"] for r in rows),
        "plans": sum(r["plans"] for r in rows),
        "errors": sum(r["termination"] == "error" for r in rows),
        "unfinished": sum(r["termination"] == "unfinished" for r in rows),
        "unreadable": sum(r["termination"] == "unreadable" for r in rows),
    }


_FOLD_RUN = re.compile(r"heldout-(\d+)$")
_FOLD_RULES = re.compile(r"fold(\d+)\.json$")


def fold_of(folder: Path, libraries: Iterable[str]) -> str | None:
    """Which fold of a held-out run this is, from its folder and library names.

    ``harecap experiment`` plays fold f in ``harecap-s<m>-heldout-<f>`` with the library
    ``rules/fold<g>.json`` of the other fold.

    >>> fold_of(Path("exp/harecap-s2-heldout-1"), ["exp/rules/fold2.json"])
    'fold 1 (rules of fold 2)'
    >>> fold_of(Path("exp/harecap-s2"), ["exp/rules/all.json"]) is None
    True
    """
    run = _FOLD_RUN.search(folder.name)
    rules = sorted({m.group(1) for name in libraries if (m := _FOLD_RULES.search(name))})
    of = f"rules of fold {rules[0]}" if len(rules) == 1 else None
    if run:
        return f"fold {run.group(1)}" + (f" ({of})" if of else "")
    return of


def run_name(label: str, method: str, supports: Sequence[int], fold: str | None) -> str:
    """A run's name in every list of the site: its label, with method, support and fold.

    >>> run_name("harecap s=2 held-out", "harecap", [2], "fold 1 (rules of fold 2)")
    'harecap s=2 held-out · fold 1 (rules of fold 2)'
    >>> run_name("mine", "harecap", [3], None)
    'mine · harecap m=3'
    """
    head = label if method in label else f"{label} · {method}"
    if supports and not any(f"={m}" in label for m in supports):
        head += f" m={'/'.join(map(str, supports))}"
    parts = [head, fold] if fold else [head]
    return " · ".join(parts)


def name_runs(runs: Sequence[dict[str, Any]]) -> None:
    """Make the runs' names unique within their suite: a name two of its runs share gets the id.

    Every list of runs shows the suite beside the name.
    """
    seen = Counter((r["name"], r["suite"]) for r in runs)
    for run in runs:
        if seen[run["name"], run["suite"]] > 1:
            run["name"] = f"{run['name']} ({run['id']})"


def comparisons(runs: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]],
                starts: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:  # fmt: skip
    """Each non-ReCAP run against each ReCAP run of its suite and model, with the shared tasks.

    ``starts`` maps an episode key to its start facts; episodes pair on task id and sample.
    """
    by_run: dict[str, dict[tuple[str, int], str]] = {}
    for row in rows:
        if row["key"] in starts:
            by_run.setdefault(row["run"], {})[(row["task"], row["sample"])] = row["key"]
    found: list[dict[str, Any]] = []
    for base in runs:
        if base["method"] != "recap":
            continue
        for other in runs:
            same = other["suite"] == base["suite"] and other["model"] == base["model"]
            if other is base or other["method"] == "recap" or not same:
                continue
            left, right = by_run.get(base["id"], {}), by_run.get(other["id"], {})
            shared = sorted(set(left) & set(right))
            pairs = [
                {"id": f"c{len(found)}p{i}", "task": task, "sample": sample,
                 "base": left[task, sample], "method": right[task, sample]}
                for i, (task, sample) in enumerate(shared)
            ]  # fmt: skip
            title = f"{other['name']} vs {base['name']} · {base['suite']}"
            found.append({"id": f"c{len(found)}", "base": base["id"], "method": other["id"],
                          "title": title, "pairs": pairs})  # fmt: skip
    return found


def _side(detail: dict[str, Any]) -> dict[str, Any]:
    row = detail["summary"]
    kinds = Counter(c["kind"] for c in detail["calls"])
    return {
        **{k: row[k] for k in ("key", "success", "termination", "calls", "tokens", "steps")},
        **{k: row[k] for k in ("grounding_calls", "fires", "shortcuts", "plans")},
        "label": (detail["start"] or {}).get("label", "?"),
        "by_kind": dict(sorted(kinds.items())),
    }


def pair_detail(base: dict[str, Any], method: dict[str, Any]) -> dict[str, Any]:
    """Two episodes of one task side by side, and the leaf calls the method's rules removed.

    A rule-grounded leaf of the method removed a call when the baseline asked the model to
    ground a leaf with the same subtask text (each baseline leaf is matched once).
    """
    calls = {c["id"]: c for c in base["calls"]}
    model_leaves: dict[str, list[dict[str, Any]]] = {}
    for node in base["nodes"]:
        grounding = node["grounding"]
        if not node["children"] and grounding and grounding["source"] == "model":
            model_leaves.setdefault(node["task"], []).append(node)
    removed = []
    for node in method["nodes"]:
        grounding = node["grounding"]
        if node["children"] or not grounding or grounding["source"] != "rule":
            continue
        match = model_leaves.get(node["task"], [])
        twin = match.pop(0) if match else None
        call = calls.get(twin["grounding"]["call_id"]) if twin else None
        removed.append({
            "task": node["task"], "node": node["id"], "rule_id": grounding["rule_id"],
            "score": grounding["score"], "action": grounding["action"],
            "base_node": twin["id"] if twin else None,
            "base_call": call["id"] if call else None,
            "base_tokens": call["prompt"] + call["completion"] if call else None,
        })  # fmt: skip
    return {"base": _side(base), "method": _side(method), "removed": removed}


def library(traces: Iterable[tuple[str, Trace]]) -> dict[str, Any]:
    """The rules that fired, how often and where, and why the grounders declined.

    ``traces`` are ``(episode key, trace)`` pairs. Everything comes from ``ground_fire`` and
    ``ground_abstain`` events, so no library file is needed (it may have moved).
    """
    rules: dict[tuple[str, str], dict[str, Any]] = {}
    reasons: Counter[str] = Counter()
    libraries: Counter[str] = Counter()
    for key, trace in traces:
        path = library_of(trace.start.settings) if trace.start else None
        if path:
            libraries[path] += 1
        benchmark = trace.start.env if trace.start else "?"
        for event in trace.events:
            if isinstance(event, GroundAbstain) and event.grounder != "exact_shortcut":
                reasons[event.reason] += 1
            if not isinstance(event, GroundFire) or event.rule_id is None:
                continue
            rule = rules.setdefault((benchmark, event.rule_id), _rule(event, benchmark))
            rule["fires"] += 1
            rule["episodes"][key] = rule["episodes"].get(key, 0) + 1
    ordered = sorted(rules.values(), key=lambda r: (-r["fires"], r["benchmark"], r["rule_id"]))
    for rule in ordered:
        rule["episodes"] = sorted(rule["episodes"].items())
    return {"rules": ordered, "abstentions": dict(reasons.most_common()),
            "libraries": dict(libraries.most_common())}  # fmt: skip


def _text(value: object) -> str:
    """A field of an event's free-form details as text (JSON for anything but a string)."""
    return value if isinstance(value, str) else json.dumps(value, default=str)


def _count(value: object) -> int | None:
    """A count from an event's details; ``None`` for anything but a whole number."""
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _rule(fire: GroundFire, benchmark: str) -> dict[str, Any]:
    listed = fire.details.get("rules", [])
    facts = next(
        (r for r in listed if isinstance(r, dict) and r.get("rule_id") == fire.rule_id), {}
    ) if isinstance(listed, list) else {}  # fmt: skip
    return {
        "rule_id": fire.rule_id,
        "benchmark": benchmark,
        "task_key": _text(fire.details.get("task_key", "")),
        "action_key": _text(facts.get("action_key", "")),
        "support": _count(facts.get("support")),
        "example": f"{fire.task} -> {fire.action}",
        "fires": 0,
        "episodes": {},
    }
