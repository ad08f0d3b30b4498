"""Fit the simulated LLM's profile for a model to the paper's ReCAP rows, then check it.

    HARECAP_SHARED=../shared .venv/bin/python benchmarks/fit_sim.py fit qwen3.5-27b
    HARECAP_SHARED=../shared .venv/bin/python benchmarks/fit_sim.py check qwen3.5-27b

``fit`` finds, per benchmark, the scale of the ``default`` profile's error rates at which the
simulated ReCAP solves the share of episodes the paper reports for that model
(``benchmarks/sim_fit_targets.json``: ReCAP rows only, never a HaReCAP number). Success falls as
the scale grows, so it brackets the target by doubling or halving the scale (``--step``: another
log2 step, e.g. 0.25 from a ``--start`` known to be near), then bisects the bracket in log scale,
``--steps`` runs in all or until success is within half an episode of the goal, and keeps the
scale whose success was nearest.
Each run is ``harecap run`` of the ReCAP preset with the simulated LLM at ``--seed`` on a fixed
sample (``--sample``: the first seeds of every Robotouille task, one ALFWorld game in four; 10:
the whole benchmark), without token counting unless ``--tokens`` (calls and success do not need
it, and it is most of a run's time; but the token budget trims the window, so a run without it
plays other prompts and draws other dice: its success is the same only up to sampling noise).
``--start`` starts the bracket at another log2 scale; ``--style NAME=VALUE`` (repeated) plays
knobs beside the scale (``inline_steps``, ``finish_left``, ``exact_leaf``, ``idfree_leaf``), each
set in a folder of its own. The search is deterministic: the same seed, sample, knobs and
targets give the same scales. It prints the lines of ``FITTED`` in ``harecap/sim/config.py`` to
paste.

``check`` plays the paper's protocol (``configs/experiments/paper.yaml``: ReCAP on the whole
benchmarks, a library pooled over the successful Robotouille trajectories as the paper learns
it, HaReCAP at ``--supports``) with the profile as written in ``FITTED``, with token counts, and
prints each ReCAP target next to what the simulator gives: the row the fit saw (success) and the
ones it did not (calls, tokens, grounding shares, library size). The HaReCAP rows, which neither
the fit nor the targets hold, are in the experiment report's "paper" table. Both write their runs
under ``--out`` and resume from it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from statistics import mean

ROOT = Path(__file__).resolve().parents[1]
TARGETS = ROOT / "benchmarks" / "sim_fit_targets.json"
PRESETS = {
    "robotouille/synchronous": "configs/recap-robotouille-sync.yaml",
    "robotouille/asynchronous": "configs/recap-robotouille-async.yaml",
    "alfworld": "configs/recap-alfworld.yaml",
}
SUITES = {
    "robotouille/synchronous": "robotouille/synchronous",
    "robotouille/asynchronous": "robotouille/asynchronous",
    "alfworld/eval_out_of_distribution": "alfworld",
}


@dataclass(frozen=True, slots=True)
class Measured:
    """What one run of the simulated ReCAP gives, in the paper's terms."""

    episodes: int
    success: float
    calls_won: float
    tokens_won: float
    calls_all: float
    tokens_all: float
    grounding_share: float


def targets(model: str) -> dict[str, dict[str, float]]:
    """Benchmark -> metric -> the paper's value (both-success rows: their mean over m)."""
    document = json.loads(TARGETS.read_text("utf-8"))
    rows = document["models"][model]
    found: dict[str, dict[str, list[float]]] = {}
    for row in rows:
        metric = row["metric"] + ("" if row["scope"] == "all" else "_won")
        if row["metric"] == "success_rate" or row["metric"] == "grounding_share":
            metric = row["metric"]
        found.setdefault(SUITES[row["suite"]], {}).setdefault(metric, []).append(row["value"])
    return {b: {m: mean(v) for m, v in ms.items()} for b, ms in found.items()}


def _harecap(command: str, target: str, out: Path, data: Path, args: Sequence[str]) -> None:
    """``harecap COMMAND TARGET`` with the simulated LLM into ``out``, reading ``data``."""
    env = dict(os.environ)
    env["HARECAP_DATA_DIR"] = str(data / "robotouille")
    env["ALFWORLD_DATA"] = str(data / "alfworld")
    argv = [sys.executable, "-m", "harecap", command, target, "--model", "sim", "-o", str(out)]
    argv += ["-q", "-w", "2", *args]
    done = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"harecap {command} failed ({done.returncode}):\n{done.stderr[-2000:]}")


def _run(out: Path, benchmark: str, data: Path, args: Sequence[str]) -> Measured:
    _harecap("run", PRESETS[benchmark], out, data, args)
    return measure(out)


def measure(run: Path) -> Measured:
    """The paper's ReCAP metrics of one run folder."""
    rows = [json.loads(line) for line in (run / "results.jsonl").read_text("utf-8").splitlines()]
    rows = [r for r in rows if r.get("status") == "done"]
    won = [r for r in rows if r["success"]]

    def total(r: dict[str, int]) -> int:
        return r["prompt_tokens"] + r["completion_tokens"]

    return Measured(
        episodes=len(rows),
        success=len(won) / len(rows),
        calls_won=mean(r["n_calls"] for r in won) if won else math.nan,
        tokens_won=mean(total(r) for r in won) if won else math.nan,
        calls_all=mean(r["n_calls"] for r in rows),
        tokens_all=mean(total(r) for r in rows),
        grounding_share=sum(r["n_grounding_calls"] for r in won) / sum(r["n_calls"] for r in won)
        if won
        else math.nan,
    )


def _sample(benchmark: str, seeds: int) -> list[str]:
    if benchmark == "alfworld":
        return [] if seeds >= 10 else ["--shard", "1/4"]
    return ["--limit", str(10 * seeds)]


def _rates(scale: float, style: dict[str, float]) -> list[str]:
    from harecap.sim.config import scaled_rates

    given = scaled_rates(scale, **style).model_dump(exclude_none=True)
    return [a for k, v in given.items() for a in ("--set", f"model.rates.{k}={v}")]


def style_of(given: Sequence[str]) -> dict[str, float]:
    """``--style NAME=VALUE`` pairs as style knobs (``inline_steps=99``, ``exact_leaf=0.7``).

    >>> style_of(["inline_steps=99", "exact_leaf=0.7"])
    {'inline_steps': 99, 'exact_leaf': 0.7}
    """
    style: dict[str, float] = {}
    for pair in given:
        name, sep, value = pair.partition("=")
        if name not in STYLE or not sep:
            known = ", ".join(STYLE)
            raise SystemExit(f"--style {pair!r}: give NAME=VALUE with NAME one of {known}")
        try:
            style[name] = STYLE[name](value)
        except ValueError:
            raise SystemExit(f"--style {pair!r}: {value!r} is not a number") from None
    return style


STYLE = {"exact_leaf": float, "idfree_leaf": float, "inline_steps": int, "finish_left": float}
"""The knobs a fit may set beside the scale: the wording model and the scope of a false finish
(never anything that reads the rules)."""


def fit(benchmark: str, goal: float, ns: argparse.Namespace) -> tuple[float, Measured]:
    """The scale whose sample success is nearest ``goal``, by bracketing and bisection."""
    tried: dict[float, Measured] = {}

    def above(log_scale: float) -> bool | None:
        """Whether success at ``2 ** log_scale`` is above the goal (``None``: close enough)."""
        scale = round(2.0**log_scale, 4)
        name = f"scale-{scale}" + (f"-n{ns.sample}-tokens" if ns.tokens else "")
        name += "".join(f"-{k}-{v}" for k, v in sorted(ns.style.items()))
        folder = ns.out / ns.model / benchmark.replace("/", "-") / name
        extra = [*_sample(benchmark, ns.sample), *_rates(scale, ns.style)]
        extra += ["--sim-seed", str(ns.seed)]
        if not ns.tokens:
            extra += ["--set", 'model.tokenizer="none"']
        got = tried[scale] = _run(folder, benchmark, ns.data, extra)
        print(f"  {benchmark} scale {scale:8.4f}: success {got.success:.3f}", flush=True)
        if abs(got.success - goal) <= 0.5 / got.episodes:  # as near as the sample can tell
            return None
        return got.success > goal

    side = above(ns.start)
    step = ns.step if side else -ns.step
    near, far = ns.start, None  # near: on the first run's side of the goal; far: past it
    while side is not None and far is None and len(tried) < ns.steps:
        here = above(near + step)
        if here is None or here != side:
            far, side = near + step, here if here is None else side
        else:
            near += step
    while side is not None and far is not None and len(tried) < ns.steps:
        middle = (near + far) / 2
        here = above(middle)
        if here is None:
            break
        near, far = (middle, far) if here == side else (near, middle)
    best = min(tried, key=lambda s: (abs(tried[s].success - goal), s))
    return best, tried[best]


FOLDERS = {
    "robotouille/synchronous": "robotouille-sync",
    "robotouille/asynchronous": "robotouille-async",
    "alfworld": "alfworld",
}
"""Each benchmark's folder in an experiment of ``configs/experiments/paper.yaml``."""
TARGET_NAMES = {
    "success": "success_rate",
    "calls_won": "avg_calls_won",
    "tokens_won": "avg_tokens_won",
    "calls_all": "avg_calls",
    "tokens_all": "avg_tokens",
    "grounding_share": "grounding_share",
}
"""Each :class:`Measured` figure's name in :func:`targets`."""


def check(ns: argparse.Namespace) -> Path:
    """The paper's protocol with the profile as written, on the whole benchmarks, with tokens."""
    folder: Path = ns.out / f"paper-{ns.model}"
    args = ["--set", f'baseline.model.profile="{ns.model}"']
    args += ["--set", f"baseline.model.seed={ns.seed}"]
    args += ["--set", f"grounder.supports={ns.supports}"]
    _harecap("experiment", "configs/experiments/paper.yaml", folder, ns.data, args)
    return folder


def _line(name: str, paper: float, ours: float) -> str:
    if name in ("success_rate", "grounding_share"):
        return f"    {name:16} {paper:12.4g} {ours:12.4g} {100 * (ours - paper):+8.1f} points"
    return f"    {name:16} {paper:12.4g} {ours:12.4g} {100 * (ours - paper) / paper:+8.1f} %"


def print_check(folder: Path, goals: dict[str, dict[str, float]], model: str) -> None:
    """Every ReCAP target beside the simulator's figure, then the library's size."""
    for benchmark, name in FOLDERS.items():
        if benchmark not in goals:
            continue
        got, goal = measure(folder / name / "recap"), goals[benchmark]
        print(f"  {benchmark}: ReCAP, {got.episodes} episodes      paper    simulated   error")
        for field, metric in TARGET_NAMES.items():
            if metric in goal:
                print(_line(metric, goal[metric], getattr(got, field)))
    library = folder / "robotouille-sync" / "rules" / "all.json"
    if model == "qwen3.5-27b" and library.is_file():
        stats = json.loads(library.read_text("utf-8"))["stats"]
        print(f"  library: {stats['rules']} rules from {stats['successful_episodes']} successful")
        print("  trajectories (paper: 329 from 121)")
    print(f"  HaReCAP rows (not fitted): the 'paper' table of {folder / 'report'}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("mode", choices=("fit", "check"))
    parser.add_argument("model", choices=("qwen3.5-27b", "qwen3.5-9b", "gemma4-26b"))
    shared = Path(os.environ.get("HARECAP_SHARED", "../shared")) / "data"
    parser.add_argument("--data", type=Path, default=shared, help="robotouille/ and alfworld/")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "fit-sim")
    parser.add_argument("--seed", type=int, default=0, help="the simulated LLM's seed")
    parser.add_argument("--sample", type=int, default=3, help="Robotouille seeds per task")
    parser.add_argument("--steps", type=int, default=6, help="runs per benchmark (fit)")
    parser.add_argument("--start", type=float, default=0.0, help="first log2 scale (fit)")
    parser.add_argument("--step", type=float, default=1.0, help="log2 bracket step (fit)")
    parser.add_argument("--tokens", action="store_true", help="count tokens in the fit's runs")
    parser.add_argument("--benchmark", action="append", choices=sorted(PRESETS))
    parser.add_argument("--supports", default="[2]", help="HaReCAP's m in the check (JSON)")
    parser.add_argument(
        "--style", action="append", default=[], metavar="NAME=VALUE",
        help=f"a knob the fit's runs set beside the scale (fit; one of {', '.join(STYLE)})",
    )  # fmt: skip
    ns = parser.parse_args()
    ns.style = style_of(ns.style)
    if ns.step <= 0:
        parser.error(f"--step must be a positive log2 step, not {ns.step}")
    goals = targets(ns.model)
    chosen = ns.benchmark or [b for b in PRESETS if "success_rate" in goals.get(b, {})]
    if ns.mode == "fit":
        for benchmark in chosen:
            scale, got = fit(benchmark, goals[benchmark]["success_rate"], ns)
            knobs = "".join(f", {k}={v}" for k, v in sorted(ns.style.items()))
            print(f'        "{benchmark}": scaled_rates({scale}{knobs}),  # success {got.success}')
        return 0
    print_check(check(ns), goals, ns.model)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
