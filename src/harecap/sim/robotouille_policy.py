"""What the simulated LLM answers in the Robotouille kitchen, for ReCAP and the flat baselines.

Every answer is derived from the expert's plan for the state the conversation shows:

* the root's plan is the plan cut into a few mid-level subtasks (segments, or groups of them for
  long tasks), worded in natural language; a segment of at most ``inline_steps`` steps is
  listed as its actions instead (99: the whole plan, a tree of one level);
* a subtask's *scope* is the part of the plan it stands for: the plan up to the step its last
  clause names (``"cut lettuce1 and stack it on bread1"`` ends with stacking ``lettuce1``); its
  decomposition is that scope cut one level finer (units, then single actions);
* a subtask that one valid action carries out is a leaf: asked for it, the sim answers that
  exact action (the leaf grounding call);
* on return, the scope is computed again from the latest state: what is left of it is the
  refined list, ``[]`` when nothing is.

Mistakes come from :class:`~harecap.sim.errors.Dice`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from harecap.sim.errors import Dice
from harecap.sim.phrasing import (
    IDFREE_TEMPLATES,
    LEAF_TEMPLATES,
    PROCESS_VERB,
    UNIT_TEMPLATES,
    Clause,
    choose,
    clauses,
    favourite,
    fill,
    kind_of,
)
from harecap.sim.reading import Reading
from harecap.sim.replies import PlanAnswer, StepAnswer
from harecap.sim.robotouille import ROBOT, Segment, Step, Unit, View, segments_of, units_of

STUCK_AFTER = 12
"""Calls without an executed action after which the sim snaps out and names the next action."""
MAX_TOP_LEVEL = 5
"""A root plan lists at most this many segments; longer plans are grouped in pairs."""
UNIT_LEVEL_AFTER = 7
"""A single segment longer than this is decomposed into units before single actions."""

Annotated = list[tuple[Step, str | None]]


def _annotate(steps: Sequence[Step]) -> Annotated:
    """Each step with its focus: the subject of the unit it belongs to."""
    return [(s, u.subject) for u in units_of(steps) for s in u.steps]


class Kitchen:
    """The answers of one request, for one view of the kitchen."""

    def __init__(self, reading: Reading, view: View, dice: Dice) -> None:
        self.reading = reading
        self.view = view
        self.dice = dice
        self.plan: tuple[Step, ...] = view.plan or ()
        self.type_of: Mapping[str, str] = view.state.table.type_of
        self.base = {o.name: view.base(o.name) for o in view.state.objects}
        self.executed_count: dict[str, int] = {}
        for executed in reading.executed:
            self.executed_count[executed.action] = self.executed_count.get(executed.action, 0) + 1

    # -- ReCAP -------------------------------------------------------------------------

    def recap(self) -> PlanAnswer:
        """The ReCAP reply to the request's prompt."""
        r = self.reading
        if r.kind == "init":
            return self._root("init")
        if r.kind in ("down", "down_max_depth"):
            return self._down(r.task, max_depth=r.kind == "down_max_depth")
        if r.kind in ("leaf_up", "leaf_judge_done", "nonleaf_up", "nonleaf_judge_done", "fail"):
            if r.task == r.goal:
                return self._root(r.kind)
            return self._refine(r.task)
        return PlanAnswer("I cannot tell what this message asks for.", ())

    def _root(self, kind: str) -> PlanAnswer:
        goal = self.reading.goal
        if kind != "init" and self.reading.since_observation >= STUCK_AFTER and self.plan:
            think = "I keep re-planning without acting; the next step is a plain action."
            return PlanAnswer(think, (self.plan[0].text,))
        if self.view.done:
            return PlanAnswer(f"The goal is reached: {goal}. Nothing is left to do.", ())
        if not self.plan:
            return PlanAnswer(f"I do not see how to {_lower(goal)} from here, so I stop.", ())
        if kind != "init" and self.dice.slip("false_finish", self.finish_scope()):
            return PlanAnswer(f"Everything for {_lower(goal)} seems to be in place.", ())
        if len(self.plan) == 1:  # one item is a grounding attempt: write the exact action
            items = [self.plan[0].text]
        else:
            items = self._children(self.plan, exact_first=kind == "fail")
        think = (
            f"{_opener(self.dice, goal)} {self._situation()}. "
            f"My plan: {'; '.join(items[:3])}{' and so on' if len(items) > 3 else ''}."
        )
        return PlanAnswer(think, tuple(items))

    def finish_scope(self) -> int:
        """The scope of a root judgement, for ``false_finish``.

        It holds the steps done, as the context shows them, and the steps the plan has left,
        weighted by ``finish_left``.
        """
        left = self.dice.rates.finish_left * len(self.plan)
        return len(self.reading.executed) + round(left)

    def _down(self, task: str, *, max_depth: bool) -> PlanAnswer:
        valid = {s.text: s for s in self.view.valid}
        if task in valid:
            return self._ground(task, valid[task])
        if self.reading.since_observation >= STUCK_AFTER and self.plan:
            return self._ground(task, self.plan[0])
        leaf = self._leaf_action(task)
        if leaf is not None:
            return self._ground(task, leaf)
        scope = self._scope(task)
        if max_depth:
            first = scope[0] if scope else (self.plan[0] if self.plan else None)
            if first is None:
                return PlanAnswer(f"Nothing is left to do for {task}.", ())
            return self._ground(task, first)
        if not scope:
            return PlanAnswer(f"{_cap(task)} is already done, so nothing is left for it.", ())
        if len(scope) == 1:
            return self._ground(task, scope[0])
        items = self._children(scope, finer_than=len(scope))
        detour = self._detour(scope)
        if detour is not None:
            items = [detour, *items]
        think = f"To {_lower(task)}, {self._situation()}; first {items[0]}."
        return PlanAnswer(think, tuple(items))

    def _refine(self, task: str) -> PlanAnswer:
        r = self.reading
        scope = self._scope(task)
        done = r.done or r.failed or "the last subtask"
        if r.since_observation >= STUCK_AFTER and self.plan:
            think = "I keep re-planning without acting; the next step is a plain action."
            return PlanAnswer(think, (self.plan[0].text,))
        if not scope:
            return PlanAnswer(f"{_cap(task)} is complete now.", ())
        if r.kind != "fail" and self.dice.slip("early_done", len(scope)):
            return PlanAnswer(f"{_cap(done)} is done, and that completes {task}.", ())
        if len(scope) == 1:
            items = [self._leaf_text(scope[0], 0, exact=r.kind == "fail")]
        else:
            items = self._children(scope, exact_first=r.kind == "fail", finer_than=len(scope))
        if r.kind == "fail":
            think = f"{_cap(done)} is not a valid action; I copy the exact action this time."
        else:
            think = f"{_cap(done)} is finished. Next for {task}: {items[0]}."
        return PlanAnswer(think, tuple(items))

    def _ground(self, task: str, step: Step) -> PlanAnswer:
        """A leaf grounding answer: the exact action, or a slip."""
        action = step.text
        if self.dice.slip("ground_wrong", 1):
            action = self._wrong_action(step) or action
        elif self.dice.slip("ground_inexact", 1):
            action = self._inexact(task, step)
        think = f"{_cap(task)} can be done directly with the valid action {action}."
        return PlanAnswer(think, (action,))

    # -- scopes -------------------------------------------------------------------------

    def _scope(self, task: str) -> tuple[Step, ...]:
        """The leading part of the plan that ``task`` stands for (empty: nothing left)."""
        if not self.plan:
            return ()
        end = scope_end(clauses(task, self.type_of), _annotate(self.plan), self.type_of, self.base)
        return () if end is None else self.plan[: end + 1]

    def _leaf_action(self, task: str) -> Step | None:
        """The valid action a single-clause subtask names, if one does."""
        parts = clauses(task, self.type_of)
        if len(parts) != 1 or parts[0].verb in (None, "prepare"):
            return None
        candidates = [
            s for s in self.view.valid if matches_step(parts[0], s, None, self.type_of, self.base)
        ]
        if not candidates:
            return None
        planned = self.plan[0].text if self.plan else None
        for s in candidates:
            if s.text == planned:
                return s
        if len(candidates) == 1:
            return candidates[0]
        order = {s.text: i for i, s in enumerate(self.plan)}
        return min(candidates, key=lambda s: order.get(s.text, len(order)))

    # -- wording ------------------------------------------------------------------------

    def _children(
        self, steps: Sequence[Step], *, exact_first: bool = False, finer_than: int | None = None
    ) -> list[str]:
        """``steps`` decomposed one level: segments (grouped when many), units, or actions.

        With ``finer_than`` (the length of the node's own scope), a level is used only if its
        first child stands for fewer steps than that, so every descent makes progress.
        """
        segments = segments_of(units_of(steps))
        options: list[list[str]] = []
        if len(segments) > MAX_TOP_LEVEL:
            pairs = [segments[i : i + 2] for i in range(0, len(segments), 2)]
            options.append(self._listed(pairs, exact_first=exact_first))
        if len(segments) >= 2:
            singles = [[seg] for seg in segments]
            options.append(self._listed(singles, exact_first=exact_first))
        units = [u for seg in segments for u in seg.units]
        if len(units) >= 2 and len(steps) > UNIT_LEVEL_AFTER:
            options.append([self._unit_text(u) for u in units])
        for items in options:
            if finer_than is None or len(self._scope(items[0])) < finer_than:
                return items
        return self._leaves(steps, {}, exact_first=exact_first)

    def _leaves(
        self, steps: Sequence[Step], counts: dict[str, int], *, exact_first: bool = False
    ) -> list[str]:
        """One leaf subtask per step, each occurrence of an action worded on its own.

        ``counts`` (updated) numbers the occurrences already in the list.
        """
        out = []
        for i, step in enumerate(steps):
            n = counts.get(step.text, 0)
            counts[step.text] = n + 1
            out.append(self._leaf_text(step, n, exact=exact_first and i == 0))
        return out

    def _listed(self, groups: Sequence[Sequence[Segment]], *, exact_first: bool) -> list[str]:
        """One subtask per group of segments, or its actions for a short group.

        A group of at most ``inline_steps`` steps is listed as its actions, the first of them
        exact when ``exact_first`` and it heads the list.
        """
        inline = self.dice.rates.inline_steps
        out: list[str] = []
        counts: dict[str, int] = {}
        for group in groups:
            steps = [s for seg in group for s in seg.steps]
            if len(steps) <= inline:
                out.extend(self._leaves(steps, counts, exact_first=exact_first and not out))
            else:
                out.append(", then ".join(self._segment_text(seg) for seg in group))
                for step in steps:
                    counts[step.text] = counts.get(step.text, 0) + 1
        return out

    def _leaf_text(self, step: Step, later: int, *, exact: bool = False) -> str:
        """A leaf's wording, stable for the same action and occurrence within an episode."""
        occurrence = self.executed_count.get(step.text, 0) + later
        key = (step.text, occurrence)
        rates = self.dice.rates
        share = rates.exact_leaf / 2 if step.name == "wait" else rates.exact_leaf
        if exact or self.dice.chance(share, "exact", *key):
            return step.text
        draw = self.dice.stable("leaf", *key)
        if step.name == "wait" or self.dice.chance(rates.idfree_leaf, "idfree", *key):
            templates = IDFREE_TEMPLATES.get(step.name)
        else:
            templates = LEAF_TEMPLATES.get(step.name)
        if not templates:
            return step.text
        return fill(favourite(templates, draw), step.args, self.base)

    def _unit_text(self, unit: Unit) -> str:
        if len(unit.steps) == 1:
            return self._leaf_text(unit.steps[0], 0)
        templates = UNIT_TEMPLATES.get(unit.verb)
        if not templates or unit.subject is None:
            return self._leaf_text(unit.steps[-1], 0)
        draw = self.dice.stable("unit", unit.verb, unit.subject, unit.last.text)
        return fill(choose(templates, draw), {**unit.last.args, "X": unit.subject}, self.base)

    def _segment_text(self, segment: Segment) -> str:
        if len(segment.units) == 1:
            return self._unit_text(segment.units[0])
        x = segment.subject or "it"
        final = segment.units[-1]
        last = final.last
        process = next(
            (PROCESS_VERB[u.verb] for u in segment.units if u.verb in PROCESS_VERB), None
        )
        draw = self.dice.stable("segment", x, last.text)
        options: tuple[str, ...]
        if final.verb == "stack":
            target = last.arg("i2")
            options = (
                (
                    f"{process} {x} and stack it on {target}",
                    f"prepare {x} and put it on top of {target}",
                )
                if process
                else (f"bring {x} over and stack it on {target}", f"stack {x} on {target}")
            )
        elif final.verb in ("place-item", "place-container"):
            station = last.arg("s1")
            options = (
                (f"{process} {x} and put it on {station}",)
                if process
                else (f"bring {x} to {station}", f"carry {x} over to {station}")
            )
        elif final.verb in PROCESS_VERB:
            station = last.arg("s1")
            options = (f"bring {x} to {station} and {PROCESS_VERB[final.verb]} it",)
        elif final.verb == "wait" and process:
            options = (f"{process} {x} and wait for it",)
        elif final.verb == "add-to":
            prefix = f"{process} {x} and add it" if process else f"add {x}"
            options = (f"{prefix} to {last.arg('c1')}",)
        elif final.verb == "boil-water":
            options = (f"fill {x} with water and boil it",)
        elif final.verb == "fill-bowl":
            options = (f"serve the soup into {x}",)
        else:
            options = (f"prepare {x}",)
        return choose(options, draw)

    # -- mistakes -----------------------------------------------------------------------

    def _detour(self, scope: Sequence[Step]) -> str | None:
        """A needless first subtask (the error model's wrong decomposition), or ``None``."""
        if not self.dice.slip("detour", len(scope)):
            return None
        draw = self.dice.draw("detour")
        wanted = {scope[0].text}
        moves = [s for s in self.view.valid if s.name == "move" and s.text not in wanted]
        if not moves:
            return None
        return self._leaf_text(moves[draw.randrange(len(moves))], 0)

    def _wrong_action(self, step: Step) -> str | None:
        draw = self.dice.draw("wrong")
        same = [s for s in self.view.valid if s.name == step.name and s.text != step.text]
        others = [s for s in self.view.valid if s.name != "wait" and s.text != step.text]
        pool = same or others
        return pool[draw.randrange(len(pool))].text if pool else None

    def _inexact(self, task: str, step: Step) -> str:
        draw = self.dice.draw("inexact")
        text = step.text
        forms = [text.replace(f" using {ROBOT}", ""), text[:1].lower() + text[1:]]
        if task.strip() and task != text:
            forms.append(task)
        forms = [f for f in forms if f != text] or [text + "."]
        return forms[draw.randrange(len(forms))]

    def _situation(self) -> str:
        atoms = self.view.state.atoms
        where = next((a[2] for a in atoms if a[0] == "loc" and a[1] == ROBOT), "somewhere")
        held = next((a[2] for a in atoms if a[0] in ("has_item", "has_container")), "nothing")
        return f"{ROBOT} is at {where} holding {held}"

    # -- flat baselines ----------------------------------------------------------------

    def step(self) -> StepAnswer:
        """A flat baseline's step: the plan's next action, or a slip."""
        r = self.reading
        goal = r.goal
        if self.view.done or not self.plan:
            return StepAnswer(
                f"The goal is to {_lower(goal)}. Nothing useful is left.", "Do nothing"
            )
        scope = len(self.plan)
        if r.protocol == "cot":
            scope = int(scope * 1.5)
        first = self.plan[0]
        reasoning = (
            f"The goal is to {_lower(goal)}. {self._situation()}. "
            f"Next I should {self._leaf_text(first, 0)}."
        )
        done = r.actions_so_far if r.actions_so_far is not None else r.executed
        if self.dice.slip("false_finish", len(done)):
            return StepAnswer(f"The goal is to {_lower(goal)}. It looks complete.", "Finish")
        action = first.text
        if self.dice.slip("flat_drift", scope):
            action = self._wrong_action(first) or action
        elif self.dice.slip("ground_inexact", scope):
            action = self._inexact(self._leaf_text(first, 0), first)
        return StepAnswer(reasoning, action)


# -- scope resolution (pure) ---------------------------------------------------------------

_NAMES: Mapping[str, frozenset[str]] = {
    "move": frozenset({"move"}),
    "pick": frozenset({"pick-up-item", "pick-up-container"}),
    "put": frozenset({"place-item", "place-container", "stack"}),
    "stack": frozenset({"stack", "place-item", "place-container"}),
}


def _same(wanted: str, name: str | None, base: Mapping[str, str]) -> bool:
    if name is None:
        return False
    if wanted.startswith("~"):
        return base.get(name, "") == wanted[1:]
    return wanted == name


def matches_step(
    clause: Clause,
    step: Step,
    focus: str | None,
    type_of: Mapping[str, str],
    base: Mapping[str, str],
) -> bool:
    """Whether ``step`` is what ``clause`` asks for (verb class, subject, target)."""
    verb = clause.verb
    if verb is None or verb == "prepare":
        return False
    names = _NAMES.get(verb, frozenset({verb}))
    if step.name not in names:
        return False
    subject = step.subject if step.name != "wait" else focus
    if clause.subject is not None and not _same(clause.subject, subject, base):
        return False
    stations = [o for o in clause.others if kind_of(o, type_of) == "station"]
    items = [o for o in clause.others if kind_of(o, type_of) in ("item", "container")]
    if step.name == "move":
        return not stations or _same(stations[-1], step.arg("s2"), base)
    if verb in ("put", "stack"):
        if step.name == "stack":
            return not stations and (not items or _same(items[-1], step.arg("i2"), base))
        if items and not stations:
            return False
        return not stations or _same(stations[-1], step.arg("s1"), base)
    named = [o for o in clause.ids if o != subject]
    return all(o in step.ids for o in named)


def scope_end(
    parts: Sequence[Clause],
    plan: Annotated,
    type_of: Mapping[str, str],
    base: Mapping[str, str],
) -> int | None:
    """Index of the plan step that completes the subtask (its last clause that the plan has).

    A clause without a verb of its own (``prepare X``) covers the first run of steps about X;
    cutting and waiting clauses cover the whole run of cuts or waits they start.
    """
    for clause in reversed(parts):
        end = _clause_end(clause, plan, type_of, base)
        if end is not None:
            return end
    return None


def _clause_end(
    clause: Clause, plan: Annotated, type_of: Mapping[str, str], base: Mapping[str, str]
) -> int | None:
    if clause.verb in (None, "prepare"):
        if clause.subject is None:
            return None
        start = next((i for i, (_, f) in enumerate(plan) if _same(clause.subject, f, base)), None)
        if start is None:
            return None
        end = start
        while end + 1 < len(plan) and plan[end + 1][1] == plan[start][1]:
            end += 1
        return end
    for i, (step, focus) in enumerate(plan):
        if matches_step(clause, step, focus, type_of, base):
            end = i
            if step.name in ("cut", "wait"):
                while (
                    end + 1 < len(plan)
                    and plan[end + 1][0].name == step.name
                    and plan[end + 1][1] == focus
                ):
                    end += 1
            return end
    return None


def _lower(text: str) -> str:
    return text[:1].lower() + text[1:]


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def _opener(dice: Dice, goal: str) -> str:
    options = (f"The goal is to {_lower(goal)}.", f"I need to {_lower(goal)}.", f"Goal: {goal}.")
    return choose(options, dice.stable("opener"))
