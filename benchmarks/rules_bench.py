"""Rule grounding benchmark: per-call latency with a large library, and learning throughput.

Run: ``.venv/bin/python benchmarks/rules_bench.py [--rules 10000] [--calls 20000]``.
Everything is synthetic and seeded, so runs are comparable across commits.
"""

from __future__ import annotations

import argparse
import random
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from harecap.core import IdSyntax
from harecap.rules import (
    IdMatcher,
    LeafEvent,
    Rule,
    RuleGrounder,
    RuleLibrary,
    learn_from_leaves,
    load_library,
)
from harecap.rules.settings import GroundingSettings

IDS = IdSyntax(pattern=r"\b([a-z][a-z_]*?)(\d+)\b")
VERBS = ["pick up", "place", "cut", "cook", "fry", "stack", "unstack", "fill", "boil", "add"]
PREPS = ["from", "on", "onto", "into", "with", "at", "over", "under"]
TYPES = [
    f"{base}{suffix}"
    for base in [
        "bread",
        "patty",
        "cheese",
        "lettuce",
        "tomato",
        "onion",
        "potato",
        "chicken",
        "pot",
        "bowl",
        "table",
        "board",
        "stove",
        "fryer",
        "sink",
    ]
    for suffix in ["", "x", "y", "z"]
]


ENDINGS = ["using robot{r}", "with robot{r}", "by robot{r}"]


def _template(rng: random.Random) -> tuple[str, str]:
    """A (task template, action template) pair with {a}/{b}/{r} slots for typed ids.

    About half the task templates get two or three action variants, so task keys have several
    rules, as in learned libraries.
    """
    verb, prep = rng.choice(VERBS), rng.choice(PREPS)
    a, b = rng.sample(TYPES[:12], 2)
    ending = ENDINGS[min(int(rng.expovariate(1.0)), 2)]
    return f"{verb} {a}{{a}} {prep} {b}{{b}}", f"{verb} {a}{{a}} {prep} {b}{{b}} {ending}"


def build_library(n_rules: int, seed: int) -> tuple[RuleLibrary, list[tuple[str, str]]]:
    rng = random.Random(seed)
    matcher = IdMatcher(IDS)
    rules: dict[tuple[str, str], Rule] = {}
    templates: list[tuple[str, str]] = []
    while len(rules) < n_rules:
        task, action = _template(rng)
        keys = (
            matcher.scan(task.format(a=1, b=2)).key,
            matcher.scan(action.format(a=1, b=2, r=1)).key,
        )
        if keys in rules:
            continue
        rules[keys] = Rule(task_key=keys[0], action_key=keys[1], support=rng.randint(1, 12))
        templates.append((task, action))
    return RuleLibrary(rules.values(), settings=None), templates


def valid_set(
    rng: random.Random, templates: list[tuple[str, str]], size: int, target: str
) -> list[str]:
    actions = {target}
    while len(actions) < size:
        _, action = rng.choice(templates)
        actions.add(action.format(a=rng.randint(1, 4), b=rng.randint(1, 4), r=1))
    shuffled = sorted(actions)
    rng.shuffle(shuffled)
    return [*shuffled, "Do nothing"]


def time_calls(fn: Callable[[], object], n: int) -> list[float]:
    out = []
    for _ in range(n):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


def report(name: str, seconds: list[float]) -> None:
    us = sorted(s * 1e6 for s in seconds)
    p95 = us[int(0.95 * (len(us) - 1))]
    print(f"{name:<44} median {statistics.median(us):8.1f} us   p95 {p95:8.1f} us   n={len(us)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rules", type=int, default=10_000)
    parser.add_argument("--calls", type=int, default=5_000)
    parser.add_argument("--valid", type=int, default=30, help="valid actions per call")
    parser.add_argument("--events", type=int, default=100_000, help="leaf events to learn from")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = random.Random(args.seed)

    start = time.perf_counter()
    library, templates = build_library(args.rules, args.seed)
    print(
        f"library: {len(library)} rules, {len(library.task_keys)} task keys "
        f"(built in {time.perf_counter() - start:.2f} s)"
    )

    grounder = RuleGrounder(library, IDS, GroundingSettings(min_support=1))
    calls = []
    for _ in range(args.calls):
        task, action = rng.choice(templates)
        a, b = rng.randint(1, 4), rng.randint(1, 4)
        calls.append(
            (
                task.format(a=a, b=b),
                valid_set(rng, templates, args.valid, action.format(a=a, b=b, r=1)),
            )
        )
    fired = sum(
        RuleGrounder(library, IDS, GroundingSettings(min_support=1)).ground(t, v).fired
        for t, v in calls
    )
    fresh = RuleGrounder(library, IDS, GroundingSettings(min_support=1))
    cold = iter(calls)
    report(
        f"ground, known key, new actions ({args.valid + 1} valid)",
        time_calls(lambda: fresh.ground(*next(cold)), len(calls)),
    )
    episode = calls[:100] * (len(calls) // 100)
    warm = iter(episode)
    report(
        f"ground, known key, seen actions ({args.valid + 1} valid)",
        time_calls(lambda: grounder.ground(*next(warm)), len(episode)),
    )
    misses = iter([("prepare the lunch of robot1 " + t, v) for t, v in calls])
    report(
        "ground, unknown task key", time_calls(lambda: grounder.ground(*next(misses)), len(calls))
    )
    matcher = IdMatcher(IDS)
    texts = iter([v[0] for _, v in calls])
    report(
        "canonicalise one action string", time_calls(lambda: matcher.scan(next(texts)), len(calls))
    )
    print(f"fired on {fired}/{len(calls)} known-key calls (the rest: no unique match or margin)")

    events = []
    for i in range(args.events):
        task, action = rng.choice(templates)
        a, b = rng.randint(1, 4), rng.randint(1, 4)
        events.append(
            LeafEvent(
                episode_id=f"ep{i // 20}",
                success=rng.random() < 0.7,
                task=task.format(a=a, b=b),
                action=action.format(a=a, b=b, r=1),
            )
        )
    start = time.perf_counter()
    learned = learn_from_leaves(events, ids=IDS)
    elapsed = time.perf_counter() - start
    print(
        f"learn: {len(events)} leaf events -> {len(learned)} rules in {elapsed:.2f} s "
        f"({len(events) / elapsed:,.0f} events/s)"
    )

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "lib.json"
        start = time.perf_counter()
        learned.save(path)
        saved = time.perf_counter() - start
        start = time.perf_counter()
        load_library(path)
        loaded = time.perf_counter() - start
        size_mb = path.stat().st_size / 1e6
    print(f"library file: {size_mb:.1f} MB; save {saved:.2f} s, load {loaded:.2f} s")


if __name__ == "__main__":
    main()
