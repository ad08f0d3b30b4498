"""The plan tree of one episode in the terminal (rich), for a look over SSH.

Every text of a run (subtasks, ids, actions, reasons, paths) is written by a model or read from
a file, so it goes through :func:`shown` before it reaches the terminal: control characters
are removed (no escape sequence from a run reaches the terminal) and rich markup is escaped
(``[/x]`` in a node id prints as it is).
"""

from __future__ import annotations

from rich.markup import escape
from rich.text import Text
from rich.tree import Tree

from harecap.escape import terminal_line
from harecap.view.episode import PlanNode, plan_tree, summary
from harecap.view.load import Trace


def shown(text: object) -> str:
    r"""``text`` for a rich markup string: control characters removed, markup escaped.

    >>> shown("n[/x]\x1b[31m")
    'n\\[/x][31m'
    """
    return escape(terminal_line(text))


def _grounding(node: PlanNode) -> str:
    g = node.grounding
    if g is None or node.children:
        declined = f" [dim](declined: {shown('; '.join(g.abstained))})[/]" if g else ""
        return declined if g and g.abstained else ""
    if g.source == "rule":
        score = f" score {g.score:.2f}" if g.score is not None else ""
        label = f"[magenta]rule {shown(g.rule_id or '?')}{score}[/]"
    elif g.source == "model":
        label = f"[blue]model call #{g.call_id}[/]"
    elif g.source == "exact_shortcut":
        label = "[green]exact shortcut[/]"
    elif g.source == "none":
        label = f"[dim]no action ({shown(node.pop or 'open')})[/]"
    else:
        label = shown(g.source)
    action = f" -> {shown(g.action)}" if g.action and g.action != node.task else ""
    declined = f" [dim](declined: {shown('; '.join(g.abstained))})[/]" if g.abstained else ""
    return f"  {label}{action}{declined}"


def _plural(n: int, word: str) -> str:
    return f"{n:,} {word}" + ("" if n == 1 else "s")


def _label(node: PlanNode) -> str:
    cost = (
        f" [cyan]{_plural(len(node.calls), 'call')}, {node.tokens:,} tok[/]" if node.calls else ""
    )
    subtree = (
        f" [dim](subtree {_plural(node.subtree_calls, 'call')}, {node.subtree_tokens:,} tok)[/]"
        if node.children
        else ""
    )
    notes = "".join(f" [yellow]{shown(n.kind)}[/]" for n in node.notes)
    head = f"[dim]{shown(node.id)} d{node.depth}[/] {shown(node.task)}"
    return f"{head}{cost}{subtree}{_grounding(node)}{notes}"


def episode_tree(trace: Trace) -> Tree:
    """A rich tree: the episode as its root, then every plan node with its cost and grounding."""
    row = summary(trace, key=trace.path.stem, run="")
    verdict = "[green]success[/]" if row["success"] else "[red]no success[/]"
    title = Text.from_markup(
        f"[bold]{shown(row['task'])}[/] {verdict} ({shown(row['termination'])}): "
        f"{_plural(row['steps'], 'step')}, {_plural(row['calls'], 'call')}, "
        f"{_plural(row['tokens'], 'token')}, {_plural(row['fires'], 'rule fire')}, "
        f"{_plural(row['shortcuts'], 'shortcut')}"
    )
    root = Tree(title)
    nodes = plan_tree(trace.events)
    if not nodes:
        root.add("[dim]no plan tree (a flat agent, or no node was created)[/]")
    branches: dict[str, Tree] = {}
    for node in nodes:
        parent = branches.get(node.parent or "", root)
        branches[node.id] = parent.add(Text.from_markup(_label(node)))
    if row["problem"]:
        root.add(Text(f"problem: {terminal_line(row['problem'])}", style="red"))
    return root
