"""Why HaReCAP stages lose tasks ReCAP solved: first divergence, and the sim's false-finish odds.

Run: ``.venv/bin/python benchmarks/success_divergence.py EXPERIMENT_DIR`` (a folder written by
``harecap experiment``: ``recap/`` and ``harecap-s*/`` run directories, or one folder of them per
baseline, as a plan with several baselines writes).

For each HaReCAP stage it pairs episodes with the baseline's by task and sample and prints, per
task the baseline solved and the stage did not, where the two first part
(:mod:`harecap.report.divergence`). For runs of the simulated LLM it also replays the root
decisions of every episode through the sim itself (``SimModel.false_finish_odds``): the
``false_finish`` rate of each root decision (``base x skill x (1 + scope / horizon)``, with the
scope the reply used) summed over the stage is the number of false finishes the stage should
expect, beside the number that were drawn. Equal
expectations with different draws mean the lost tasks are the sim's sampling noise: its draws
are keyed on the request text, which a rule firing changes. ``expected success`` is the solved
count with the drawn false finishes replaced by their expectation (``solved + drawn -
expected``): it has the solved count's mean, and leaves out the noise of the false-finish draws
(not that of the rest of the trajectories).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from harecap.errors import HarecapError
from harecap.report.divergence import lost_tasks
from harecap.sim import SimModel
from harecap.sim.config import SimConfig
from harecap.trajectory import Episode, LLMCall, read_episodes


def false_finish_odds(episodes: list[Episode]) -> tuple[float, int, int]:
    """(expected false finishes, drawn false finishes, root decisions) of sim episodes."""
    expected, drawn, decisions = 0.0, 0, 0
    sims: dict[SimConfig, SimModel] = {}
    for episode in episodes:
        model = episode.start.settings.get("model", {})
        if model.get("kind") != "sim":
            continue
        config = SimConfig.model_validate({k: v for k, v in model.items() if k != "json_mode"})
        env = episode.start.settings.get("env", {})
        if env.get("kind") == "robotouille":  # as the run gave the sim its data
            data_dir = env.get("data_dir")
            config = config.reading_from(Path(data_dir) if data_dir else None)
        if config not in sims:
            sims[config] = SimModel(config)
        sim = sims[config]
        for call in episode.of_kind(LLMCall):
            if call.depth != 0 or call.prompt_kind == "init":
                continue
            odds = sim.false_finish_odds(episode.request(call))
            if odds is None:
                continue
            decisions += 1
            expected += odds[0]
            drawn += odds[1]
    return expected, drawn, decisions


def expected_success(solved: int, drawn: int, expected: float) -> float:
    """Episodes solved had every false finish come out at its odds: ``solved + drawn - expected``.

    >>> expected_success(40, 55, 50.5)
    44.5
    """
    return solved + drawn - expected


def _odds(episodes: list[Episode]) -> str:
    expected, drawn, decisions = false_finish_odds(episodes)
    solved = expected_success(sum(e.success for e in episodes), drawn, expected)
    return (
        f"root decisions {decisions}, false finishes expected {expected:.2f}, drawn {drawn}; "
        f"expected success {solved:.1f}/{len(episodes)}"
    )


def _is_dir(path: Path) -> bool:
    return path.is_dir() and not path.is_symlink()


def baselines_in(root: Path) -> list[Path]:
    """The folders under ``root`` that hold a ``recap/`` run and its ``harecap-s*/`` stages.

    Raises:
        HarecapError: ``root`` is neither such a folder nor a folder of them.
    """
    if _is_dir(root / "recap"):
        return [root]
    found: list[Path] = []
    if _is_dir(root):
        found = sorted(p for p in root.iterdir() if _is_dir(p) and _is_dir(p / "recap"))
    if not found:
        raise HarecapError(
            f"{root}: not an experiment folder; give the folder `harecap experiment -o` wrote "
            "(it holds recap/ and harecap-s*/, or one folder of them per baseline)"
        )
    return found


def report(root: Path, kinds: Counter[str]) -> None:
    """Print the baseline's and every stage's odds under ``root``, and each lost task."""
    baseline = list(read_episodes([root / "recap"]))
    print(f"recap: {sum(e.success for e in baseline)}/{len(baseline)} solved; {_odds(baseline)}")
    for stage in sorted(p for p in root.iterdir() if p.name.startswith("harecap-s")):
        episodes = list(read_episodes([stage]))
        keys = {(e.start.task_id, e.start.sample_index) for e in episodes}
        paired = [e for e in baseline if (e.start.task_id, e.start.sample_index) in keys]
        lost = lost_tasks(paired, episodes)
        gained = len(lost_tasks(episodes, paired))
        print(
            f"\n{stage.name}: {sum(e.success for e in episodes)}/{len(episodes)} solved "
            f"(baseline {sum(e.success for e in paired)}); lost {len(lost)}, gained {gained}; "
            f"{_odds(episodes)}"
        )
        for task, where in lost:
            kinds[where.kind] += 1
            detail = "" if where.kind == "same_actions" else (
                f": {where.source} chose {where.action!r} for {where.node_task!r}, "
                f"baseline {where.baseline_action!r}"
            )  # fmt: skip
            print(f"  {task}: {where.kind} after {where.step} actions, {where.termination}{detail}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("experiment", type=Path)
    args = parser.parse_args(argv)
    kinds: Counter[str] = Counter()
    try:
        roots = baselines_in(args.experiment)
        for i, root in enumerate(roots):
            if len(roots) > 1:
                print(("\n" if i else "") + f"== {root.name}")
            report(root, kinds)
    except HarecapError as e:  # not an experiment, an unreadable run: one line
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"\nlost tasks by first divergence: {dict(kinds)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
