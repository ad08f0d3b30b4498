"""`harecap rules`: learn, show, try and audit leaf-reflex rule libraries.

Each command parses its options, calls one function of :mod:`harecap.rules` and prints.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from itertools import chain
from pathlib import Path
from typing import Annotated

import typer

from harecap.cli import plans as plan_text
from harecap.cli.common import echo_text, listed
from harecap.core import IdSyntax
from harecap.envs import ENVS, id_syntax
from harecap.errors import ConfigError
from harecap.files import JSONTextError, loads_json, write_atomic
from harecap.rules import (
    DEFAULT_SOURCES,
    AuditReport,
    LeafEvent,
    RuleGrounder,
    RuleLibrary,
    audit_library,
    leaf_events,
    learn_from_leaves,
    learn_library,
    load_library,
    read_leaf_events,
)
from harecap.rules.learn import with_plans
from harecap.rules.library import FORMAT as LIBRARY_FORMAT
from harecap.rules.plan_audit import audit_plans
from harecap.rules.settings import GroundingSettings, LearningSettings
from harecap.runs.outputs import check_output_file, json_with_key
from harecap.trajectory import read_episodes

app = typer.Typer(
    no_args_is_help=True,
    help="Learn, show, try and audit leaf-reflex rule libraries (HaReCAP).",
    epilog="Example: harecap rules learn runs/recap-sync -o rules/sync.json; "
    "harecap rules show rules/sync.json",
)

EnvOption = Annotated[
    str | None,
    typer.Option(
        "--env",
        help="robotouille, alfworld or a plugin's env: use that env's id syntax "
        "(default: the one recorded).",
    ),
]
MinSupport = Annotated[int, typer.Option("--min-support", "-m", help="Support gate m.", min=1)]
Margin = Annotated[float, typer.Option("--margin", help="Score margin lambda.", min=0.0)]
Force = Annotated[
    bool, typer.Option("--force", help="Replace an existing file of another kind at -o.")
]
OrderAware = Annotated[
    bool, typer.Option("--order-aware", help="Resolve id order by the rules' bindings.")
]


def env_ids(env: str | None) -> IdSyntax | None:
    """The id syntax of a named env, or ``None`` when no env is named."""
    if env is None:
        return None
    if env not in ENVS:
        raise ConfigError(f"--env {env!r}: expected one of {', '.join(sorted(ENVS.names()))}")
    return id_syntax(env)


def _named_env(leaves: Sequence[LeafEvent]) -> str | None:
    """The env every leaf event names, when it is one whose id syntax harecap knows."""
    named = {leaf.env for leaf in leaves}
    only = next(iter(named)) if len(named) == 1 else None
    return only if only in ENVS else None


ALL_SOURCES = ",".join(DEFAULT_SOURCES)
"""The action sources ``rules learn`` reads by default."""
LibraryOut = Annotated[Path, typer.Option("-o", "--out", help="Library file to write.")]
LearnRuns = Annotated[
    list[Path] | None,
    typer.Argument(help="Run directories or episode files.", metavar="RUN_DIR"),
]
LeafEventFiles = Annotated[
    list[Path] | None,
    typer.Option("--leaf-events", help="Leaf-events JSONL file (repeatable)."),
]
Sources = Annotated[
    str, typer.Option("--sources", help="Action sources to learn from, comma-separated.")
]
MinEpisodes = Annotated[
    int, typer.Option("--min-episodes", help="Drop rules seen in fewer episodes.", min=1)
]
MaxExamples = Annotated[
    int, typer.Option("--max-examples", help="Raw examples kept per rule.", min=0)
]
UntypedIds = Annotated[
    bool,
    typer.Option(
        "--untyped-ids", help="Keys drop the ids' types (bare #): rules transfer across types."
    ),
]
TypeWords = Annotated[
    bool,
    typer.Option(
        "--type-words",
        help="Also learn id-free leaves that name an object by its type (grab the cheese).",
    ),
]


@app.command("learn")
def learn(
    out: LibraryOut,
    runs: LearnRuns = None,
    leaf_events_files: LeafEventFiles = None,
    sources: Sources = ALL_SOURCES,
    env: EnvOption = None,
    min_episodes: MinEpisodes = 1,
    max_examples: MaxExamples = 3,
    untyped_ids: UntypedIds = False,
    type_words: TypeWords = False,
    force: Force = False,
) -> None:
    """Learn a rule library from the successful episodes of RUNS (and leaf-event files).

    -o may replace an earlier rule library, never a file of another kind
    (unless --force) and never a file inside a run directory.

    Example: harecap rules learn runs/recap-robotouille -o rules/robotouille.json
    """
    check_output_file(
        out, what="rule library", same_kind=json_with_key("format", LIBRARY_FORMAT), force=force
    )
    runs = runs or []
    files = leaf_events_files or []
    if not runs and not files:
        raise ConfigError("give at least one run directory or --leaf-events file")
    settings = LearningSettings(
        sources=tuple(s.strip() for s in sources.split(",") if s.strip()),
        min_episodes=min_episodes,
        max_examples=max_examples,
        typed_ids=not untyped_ids,
        type_words=type_words,
    )
    library = _learned(runs, files, settings, env)
    library.save(out)
    echo_text(_learn_summary(library, out))


def _learned(
    runs: list[Path], files: list[Path], settings: LearningSettings, env: str | None
) -> RuleLibrary:
    """The library of ``runs``' episodes and the leaf-event ``files``."""
    from_files = [leaf for f in files for leaf in read_leaf_events(f)]
    ids = env_ids(env or _named_env(from_files))
    origin = [str(p) for p in [*runs, *files]]
    episodes = read_episodes(runs)
    if not files:
        return learn_library(episodes, settings, ids=ids, source_runs=origin)
    leaves = chain(leaf_events(episodes), from_files)
    library = learn_from_leaves(leaves, settings, ids=ids, source_runs=origin)
    return with_plans(library, episodes, ids=ids) if episodes else library


def _learn_summary(library: RuleLibrary, out: Path) -> str:
    """What ``rules learn`` prints: the rules, the episodes read and what was not learned."""
    stats = library.stats
    lines = [
        f"{len(library)} rules ({len(library.task_keys)} task keys) -> {out}\n"
        f"episodes: {stats.get('episodes', 0)} ({stats.get('successful_episodes', 0)} successful)"
        f"; leaf events kept: {stats.get('kept_events', 0)} of {stats.get('leaf_events', 0)}"
    ]
    skipped = [
        f"{k}={v}"
        for k, v in sorted(stats.items())
        if k.startswith(("rejected_", "skipped_")) and v
    ]
    if skipped:
        lines.append("not learned from: " + ", ".join(skipped))
    if "plan_down_calls" in stats:
        lines.append(plan_text.learn_line(stats))
    return "\n".join(lines)


@app.command("show")
def show(
    library_file: Annotated[Path, typer.Argument(help="Library file.", metavar="LIBRARY")],
    top: Annotated[int, typer.Option("--top", "-n", help="Rules to list, by support.")] = 20,
) -> None:
    """Print a library's size, build settings, support profile, its top rules and plans.

    Example: harecap rules show rules/robotouille.json --top 10
    """
    echo_text("\n".join(_describe(load_library(library_file), top)))


def _describe(library: RuleLibrary, top: int) -> list[str]:
    s = library.settings
    lines = [
        f"library: {len(library)} rules, {len(library.task_keys)} task keys",
        f"env: {s.env or '?'}; id pattern: {s.id_pattern or '?'} (type group {s.id_type_group})",
        f"sources: {', '.join(s.sources)}; min episodes: {s.min_episodes}; "
        f"harecap {s.harecap_version or '?'}",
    ]
    if s.source_runs:
        lines.append(f"learned from: {', '.join(s.source_runs)}")
    if library.stats:
        lines.append("stats: " + ", ".join(f"{k}={v}" for k, v in sorted(library.stats.items())))
    gates = []
    for m in (1, 2, 4):
        rules = [r for r in library if r.support >= m]
        gates.append(f"m={m}: {len(rules)} rules / {len({r.task_key for r in rules})} task keys")
    lines.append("support gate: " + "; ".join(gates))
    lines.append(_idle_rules(library))
    if top > 0 and len(library):
        lines.append(f"top {min(top, len(library))} rules by support:")
        lines.append("  support  id            task key  ->  action key")
        lines.extend(
            f"  {r.support:>7}  {r.id}  {r.task_key}  ->  {r.action_key}" for r in library.top(top)
        )
    lines.extend(plan_text.show_lines(library, top))
    return lines


def _idle_rules(library: RuleLibrary) -> str:
    """Why some rules would not fire, with counts per abstention reason.

    A rule whose task key is its action key repeats the exact shortcut: under ``exact+rules``
    the shortcut answers those leaves first. Rules below a support gate abstain with
    ``below_support`` at that gate.
    """
    repeats = sum(r.task_key == r.action_key for r in library)
    gates = ", ".join(f"{sum(r.support < m for r in library)} at m={m}" for m in (2, 4))
    line = f"rules that would not fire: below_support {gates}"
    if repeats:
        line += (
            f"; {repeats} repeat the exact shortcut (task key = action key), which answers "
            "those leaves first under exact+rules, so they never fire there"
        )
    return line


def _read_valid_actions(path: Path) -> list[str]:
    """Valid actions: a JSON list of strings, or one action per line."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such valid-actions file") from None
    if text.lstrip().startswith("["):
        try:
            data = loads_json(text)
        except JSONTextError as e:
            raise ConfigError(f"{path}: not a valid JSON list ({e.msg})") from None
        if not isinstance(data, list) or not all(isinstance(a, str) for a in data):
            raise ConfigError(f"{path}: a JSON valid-actions file must be a list of strings")
        return data
    return [line.strip() for line in text.splitlines() if line.strip()]


@app.command("ground")
def ground(
    library_file: Annotated[Path, typer.Option("--library", "-l", help="Library file.")],
    task: Annotated[str, typer.Option("--task", "-t", help="The leaf task text.")],
    valid_actions: Annotated[
        Path,
        typer.Option("--valid-actions", help="File of valid actions: one per line, or JSON list."),
    ],
    min_support: MinSupport = 2,
    margin: Margin = 1.0,
    order_aware: OrderAware = False,
    env: EnvOption = None,
    details: Annotated[
        bool, typer.Option("--details", help="Also print the decision's audit details (JSON).")
    ] = False,
) -> None:
    """Ground one leaf task: print the chosen action, or ABSTAIN: <reason>.

    Example: harecap rules ground -l rules.json -t "pick up bread1" --valid-actions valid.txt
    """
    library = load_library(library_file)
    library.check_env(env or "", source=library_file, where="--env")
    ids = env_ids(env) or library.settings.id_syntax
    if ids is None:
        raise ConfigError(f"{library_file}: the library records no id syntax; pass --env")
    settings = GroundingSettings(min_support=min_support, margin=margin, order_aware=order_aware)
    grounder = RuleGrounder(library, ids, settings)
    decision = grounder.ground(task, _read_valid_actions(valid_actions))
    echo_text(decision.action if decision.action is not None else f"ABSTAIN: {decision.reason}")
    if details:
        echo_text(json.dumps(dict(decision.details), indent=2, sort_keys=True))


HeldOutRuns = Annotated[
    list[Path],
    typer.Argument(help="Held-out run directories or episode files.", metavar="RUN_DIR"),
]
HeldOutOnly = Annotated[
    bool, typer.Option("--held-out-only", help="Skip episodes the library was learned from.")
]
Disagreements = Annotated[int, typer.Option("--disagreements", help="Disagreements to list.")]
AuditJson = Annotated[
    Path | None, typer.Option("--json", help="Also write the full report as JSON.")
]


@app.command("audit")
def audit(
    library_file: Annotated[Path, typer.Argument(help="Library file.", metavar="LIBRARY")],
    runs: HeldOutRuns,
    min_support: MinSupport = 2,
    margin: Margin = 1.0,
    order_aware: OrderAware = False,
    env: EnvOption = None,
    held_out_only: HeldOutOnly = False,
    show_disagreements: Disagreements = 20,
    json_out: AuditJson = None,
    force: Force = False,
) -> None:
    """Replay the leaf grounding calls of RUNS: firing rate, precision, disagreements.

    A library with plans also replays the non-root DOWN calls: plan coverage and
    agreement with the model's own decomposition (exact and canonical).

    Example: harecap rules audit rules/robotouille.json runs/recap-robotouille-test
    """
    if json_out is not None:
        check_output_file(
            json_out, what="audit report", same_kind=json_with_key("n_leaf_calls"), force=force
        )
    library = load_library(library_file)
    library.check_env(env or "", source=library_file, where="--env")
    episodes = read_episodes(runs)
    for played in sorted({e.start.env for e in episodes}):
        folders = ", ".join(str(r) for r in runs)
        library.check_env(played, source=library_file, where=f"the env of {folders}")
    settings = GroundingSettings(min_support=min_support, margin=margin, order_aware=order_aware)
    report = audit_library(
        library, episodes, ids=env_ids(env), settings=settings, held_out_only=held_out_only
    )
    lines = list(format_report(report, show_disagreements))
    data = report.to_dict()
    if library.plans:
        plans = audit_plans(library, episodes, ids=env_ids(env), min_support=min_support,
                            held_out_only=held_out_only)  # fmt: skip
        lines += plan_text.audit_lines(plans, show_disagreements)
        data["plans"] = plans.to_dict()
    echo_text("\n".join(lines))
    if json_out is not None:
        write_atomic(json_out, json.dumps(data, indent=2) + "\n")


def format_report(report: AuditReport, n_disagreements: int = 20) -> Sequence[str]:
    """The audit as text lines."""
    rate = _ratio(report.n_fired, report.n_leaf_calls)
    precision = _ratio(report.n_agree, report.n_fired)
    ci = report.precision_ci
    interval = f" (95% CI {ci[0]:.3f}-{ci[1]:.3f})" if ci else ""
    lines = [
        f"library size: {report.library_size} rules "
        f"(m={report.min_support}, margin={report.margin:g}"
        f"{', order-aware' if report.order_aware else ''})",
        f"episodes audited: {report.n_episodes} ({report.n_overlap_episodes} were learned from)",
        f"leaf grounding calls: {report.n_leaf_calls}"
        + (
            f" (+{report.n_unmatched_calls} without an executed action)"
            if report.n_unmatched_calls
            else ""
        ),
        f"firing rate: {rate} ({report.n_fired}/{report.n_leaf_calls})",
        f"precision: {precision} ({report.n_agree}/{report.n_fired}){interval}",
    ]
    if report.abstentions:
        lines.append("abstentions: " + ", ".join(f"{k}={v}" for k, v in report.abstentions.items()))
    if report.n_observed_rule_fires or report.n_shadow_checks:
        lines.append(
            f"in the trajectories: {report.n_observed_rule_fires} rule firings, "
            f"{report.n_shadow_checks} shadow checks ({report.n_shadow_agree} agreed)"
        )
    lines += listed(
        "per rule (fired / agreed):",
        (
            f"{r.fired:>5} / {r.agreed:<5} {r.rule_id}  {r.task_key}  ->  {r.action_key}"
            for r in report.per_rule
        ),
    )
    lines += listed(
        f"disagreements ({len(report.disagreements)}):",
        (
            f"{d.episode_id} call {d.call_id}: {d.task!r}: model {d.model_action!r}, "
            f"rule {d.rule_action!r} ({d.rule_id})"
            for d in report.disagreements[: max(n_disagreements, 0)]
        ),
    )
    return lines


def _ratio(numerator: int, denominator: int) -> str:
    return f"{numerator / denominator:.3f}" if denominator else "n/a"
