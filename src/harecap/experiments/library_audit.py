"""Coverage and precision of an experiment's libraries on the baseline's own leaf calls.

For every HaReCAP stage of an experiment, its library is replayed (:func:`harecap.rules.
audit_library`) on the ReCAP baseline's episodes of the tasks that stage played, with the stage's
support threshold. Stages that share a label (the two held-out folds) pool their counts. So the
in-sample library, the other-fold libraries and a library learned on training tasks are measured
on the same leaf grounding calls: *coverage* = fired / leaf grounding calls, *precision* = firings
that chose the model's action / firings (95% Wilson interval).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from harecap import rules
from harecap.escape import markdown_text
from harecap.experiments.experiment import Experiment
from harecap.stats import Firings, wilson_interval
from harecap.trajectory import read_episodes


@dataclass(frozen=True, slots=True, kw_only=True)
class LibraryAudit(Firings):
    """One stage label's pooled counts."""

    label: str
    min_support: int
    rules: int
    """Rules in the (largest) library of the label."""
    episodes: int


def audit_experiment(done: Experiment) -> list[LibraryAudit]:
    """Audit each HaReCAP stage's library on the baseline episodes of its tasks, per label."""
    baseline = next(s for s in done.stages if s.label == "recap")
    episodes = [e for e in read_episodes([baseline.run_dir]) if e.finished]
    pooled: dict[str, LibraryAudit] = {}
    for stage in done.stages:
        if stage.library is None or stage.min_support is None:
            continue
        tasks = {r.task_id for r in stage.results}
        library = rules.load_library(stage.library)
        report = rules.audit_library(
            library,
            [e for e in episodes if e.start.task_id in tasks],
            settings=rules.GroundingSettings(min_support=stage.min_support),
        )
        before = pooled.get(stage.label)
        pooled[stage.label] = LibraryAudit(
            label=stage.label,
            min_support=stage.min_support,
            rules=max(len(library), before.rules if before else 0),
            episodes=report.n_episodes + (before.episodes if before else 0),
            leaf_calls=report.n_leaf_calls + (before.leaf_calls if before else 0),
            fired=report.n_fired + (before.fired if before else 0),
            agree=report.n_agree + (before.agree if before else 0),
        )
    return list(pooled.values())


def audit_markdown(audits: Sequence[LibraryAudit]) -> str:
    """The audits as a Markdown table.

    >>> print(audit_markdown([LibraryAudit(label="harecap s=2", min_support=2, rules=9,
    ...     episodes=4, leaf_calls=40, fired=30, agree=29)]))  # doctest: +NORMALIZE_WHITESPACE
    ### Libraries on the baseline's leaf grounding calls
    <BLANKLINE>
    | Stage | m | Rules | Episodes | Leaf calls | Fired | Coverage | Precision (95% CI) |
    | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |
    | harecap s=2 | 2 | 9 | 4 | 40 | 30 | 75.0% | 96.7% (83.3-99.4) |
    """
    lines = [
        "### Libraries on the baseline's leaf grounding calls",
        "",
        "| Stage | m | Rules | Episodes | Leaf calls | Fired | Coverage | Precision (95% CI) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for a in audits:
        coverage = "n/a" if a.coverage is None else f"{a.coverage:.1%}"
        precision = "n/a"
        ci = wilson_interval(a.agree, a.fired)
        if a.precision is not None and ci is not None:
            precision = f"{a.precision:.1%} ({100 * ci[0]:.1f}-{100 * ci[1]:.1f})"
        lines.append(
            f"| {markdown_text(a.label)} | {a.min_support} | {a.rules} | {a.episodes} | "
            f"{a.leaf_calls} | {a.fired} | {coverage} | {precision} |"
        )
    return "\n".join(lines) + "\n"
