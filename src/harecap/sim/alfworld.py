"""ALFWorld knowledge and answers: search the room like a person, then carry out the task.

The sim knows only what the conversation shows: the receptacles of the room (the first
observation lists them), what each observation revealed (``On the desk 2, you see ...``, ``The
fridge 1 is closed``, ``You pick up ...``) and the valid actions. It reads the goal sentence into a
task type, an object class and a target, and plans one *phase* at a time:

* **find**: visit receptacles in a plausible order for the object class (common-sense priors:
  an apple is looked for in the fridge, on countertops and the dining table first), open closed
  ones, take the object as soon as it is seen; objects seen earlier are gone back to;
* **process**: go to the appliance (microwave, fridge, sink basin) and heat, cool or clean;
* **light**: go to a lamp (found like an object) and turn it on while holding the object;
* **place**: go to a receptacle of the target class, open it if closed, put the object in.

No expert plan is used: the order of the search is the priors' order, shuffled a little per
episode, so the sim does not walk straight to hidden objects.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Literal

from harecap.sim.alfworld_goal import (
    APPLIANCE,
    LAMPS,
    PRIORS,
    SMALL,
    read_goal,
)
from harecap.sim.alfworld_room import class_of, ids_in, room_of
from harecap.sim.errors import Dice
from harecap.sim.memo import unit
from harecap.sim.phrasing import Verbs, choose, favourite
from harecap.sim.reading import Reading
from harecap.sim.replies import PlanAnswer, StepAnswer

STUCK_AFTER = 12
"""Calls without an executed action after which the sim snaps out and names a valid action."""

Phase = Literal["find", "process", "light", "place", "drop", "tidy", "done"]

# -- the policy ----------------------------------------------------------------------------

_FIND = (
    "find a {o}",
    "look for a {o}",
    "find and take a {o}",
    "search the room for a {o}",
)
_FIND_AGAIN = ("find another {o}", "find a second {o}", "look for another {o}")
_PROCESS_WORDS = {
    "heat": ("heat the {o} with the microwave", "heat the {o} in the microwave"),
    "cool": ("cool the {o} with the fridge", "cool the {o} in the fridge"),
    "clean": ("clean the {o} in the sinkbasin", "wash the {o} at the sinkbasin"),
}
_PLACE = ("put the {o} in the {t}", "place the {o} in/on the {t}", "put the {o} on the {t}")
_PLACE_AGAIN = ("put the second {o} in the {t}", "place the other {o} in/on the {t}")
_LIGHT = ("turn on the {t} while holding the {o}", "examine the {o} under the {t}")

_LEAF_WORDS: Mapping[str, tuple[str, ...]] = {
    "go": ("go to the {r}", "check {r}", "search {r}", "head to {r}"),
    "open": ("open the {r}", "open {r} to look inside"),
    "close": ("close the {r}",),
    "take": ("take {o}", "pick up the {o}", "grab {o} from {r}"),
    "put": ("put {o} in {r}", "place the {o} on {r}", "put the {o} in/on {r}"),
    "heat": ("heat the {o} in {r}", "heat {o} using {r}"),
    "cool": ("cool the {o} in {r}", "cool {o} with the {r}"),
    "clean": ("clean the {o} in {r}", "wash {o} in {r}"),
    "use": ("turn on the {o}", "use the {o}", "switch on {o}"),
}
_VERBS = Verbs(
    ("use", r"\buse\b|\bturn on\b|\bswitch on\b|\bunder\b|\bexamine\b.*\bwith\b"),
    ("heat", r"\bheat"),
    ("cool", r"\bcool"),
    ("clean", r"\bclean|\bwash|\brinse"),
    ("open", r"\bopen\b"),
    ("close", r"\bclose\b"),
    ("take", r"\btake\b|\bpick up\b|\bgrab\b"),
    ("find", r"\bfind\b|\blook for\b|\bsearch the room\b"),
    ("put", r"\bput\b|\bplace\b|\bmove\b"),
    ("go", r"\bgo to\b|\bcheck\b|\bsearch\b|\bhead to\b|\bvisit\b"),
    ("examine", r"\bexamine\b"),
)


def verb_of(text: str) -> str | None:
    """The verb class of an ALFWorld subtask (``go``, ``take``, ``put``, ``find`` ...)."""
    return _VERBS.of(text.lower())


class Household:
    """The answers of one ALFWorld request."""

    def __init__(self, reading: Reading, dice: Dice) -> None:
        self.reading = reading
        self.dice = dice
        latest = reading.observation
        self.valid: tuple[str, ...] = latest.valid_actions if latest is not None else ()
        self.room = room_of(reading.observations, self.valid)
        self.goal = read_goal(reading.goal)

    # -- the state of the task --------------------------------------------------------------

    def _wanted(self, name: str) -> bool:
        return self.goal is not None and class_of(name) == self.goal.obj

    def _placed_count(self) -> int:
        if self.goal is None:
            return 0
        done = {
            o for o, r in self.room.placed if self._wanted(o) and class_of(r) == self.goal.target
        }
        return len(done)

    def _done_with(self, name: str) -> bool:
        return self.goal is not None and any(
            o == name and class_of(r) == self.goal.target for o, r in self.room.placed
        )

    def phase(self) -> Phase:
        """What the task needs next, from what is known."""
        goal, room = self.goal, self.room
        if goal is None:
            return "done"
        held = room.holding
        if held is not None and not self._wanted(held):
            return "drop"
        if held is not None:
            if goal.kind in APPLIANCE and held not in room.processed.get(goal.kind, set()):
                return "process"
            if goal.kind == "look":
                return "done" if room.lamp_on else "light"
            return "place"
        need = 2 if goal.kind == "two" else 1
        if goal.kind != "look" and self._placed_count() >= need:
            return "tidy" if room.opened else "done"
        return "find"

    def plan(self, phase: Phase | None = None) -> list[str]:
        """The next actions of ``phase`` (default: the current one), as far as they are known.

        A first step to a place that cannot be reached from here (two receptacles at one
        location) is left for later.
        """
        actions = self._plan(phase or self.phase())
        while len(actions) > 1 and self.valid and actions[0] not in self.valid:
            if not actions[0].startswith("go to "):
                break
            actions = actions[1:]
        return actions

    def _plan(self, phase: Phase) -> list[str]:
        goal, room = self.goal, self.room
        if goal is None or phase == "done":
            return []
        if phase == "find":
            return self._find(lambda o: self._wanted(o) and not self._done_with(o), goal.obj)
        held = room.holding or ""
        if phase == "tidy":
            steps: list[str] = []
            at = room.at
            for r in sorted(room.opened, key=lambda r: (r != at, r)):
                steps += ([] if r == at else [f"go to {r}"]) + [f"close {r}"]
                at = r
            return steps
        if phase == "drop":
            return self._put_in(held, room.at) if room.at else []
        if phase == "process":
            appliance = self._first_of(APPLIANCE[goal.kind])
            if appliance is None:
                return []
            act = f"{goal.kind} {held} with {appliance}"
            return [act] if room.at == appliance else [f"go to {appliance}", act]
        if phase == "light":
            return self._find(lambda o: class_of(o) in LAMPS, goal.target, use=True)
        target = self._target()
        if target is None:
            return []
        return self._put_in(held, target)

    def _first_of(self, cls: str) -> str | None:
        if self.room.at is not None and class_of(self.room.at) == cls:
            return self.room.at
        return next((r for r in self.room.receptacles if class_of(r) == cls), None)

    def _target(self) -> str | None:
        assert self.goal is not None
        return self._first_of(self.goal.target)

    def _put_in(self, held: str, target: str) -> list[str]:
        put = (
            f"move {held} to {target}"
            if self.room.dialect == "move"
            else f"put {held} in/on {target}"
        )
        steps = [] if self.room.at == target else [f"go to {target}"]
        if target in self.room.closed:
            steps.append(f"open {target}")
        return [*steps, put]

    def _find(self, want: Callable[[str], bool], cls: str, *, use: bool = False) -> list[str]:
        """Go to a known object and take (or use) it, else visit the next places to look."""
        room = self.room
        for r in ([room.at] if room.at else []) + list(room.contents):
            for o in room.contents.get(r, []):
                if want(o):
                    act = f"use {o}" if use else f"take {o} from {r}"
                    return [act] if room.at == r else [f"go to {r}", act]
        if room.at is not None and room.at in room.closed and room.at not in room.contents:
            return [f"open {room.at}"]
        order = self.search_order(cls)
        return [f"go to {r}" for r in order[:4]]

    def search_order(self, cls: str) -> list[str]:
        """Receptacles not yet looked into, most likely first (priors, a little shuffled)."""
        room = self.room
        priors = PRIORS.get(cls, SMALL)
        reachable = {a[len("go to ") :] for a in self.valid if a.startswith("go to ")}
        unseen = [
            r
            for r in room.receptacles
            if r not in room.contents
            and r != room.at
            and not (r in room.visited and r not in room.closed)
            and (not reachable or r in reachable)
        ]

        def key(r: str) -> tuple[float, str]:
            c = class_of(r)
            rank = priors.index(c) if c in priors else len(priors) + 2
            noise = unit(self.dice.seed, self.dice.episode, "search", r) * 1.5
            return (rank + noise, r)

        return sorted(unseen, key=key)

    # -- ReCAP --------------------------------------------------------------------------

    def recap(self) -> PlanAnswer:
        """The ReCAP reply to the request's prompt."""
        r = self.reading
        if self.goal is None:
            return PlanAnswer(f"I cannot make sense of the task {r.goal!r}.", ())
        if r.kind == "init" or (r.task == r.goal and r.kind != "down"):
            return self._root()
        if r.kind in ("down", "down_max_depth"):
            return self._down(r.task, max_depth=r.kind == "down_max_depth")
        if r.kind == "unknown":
            return PlanAnswer("I cannot tell what this message asks for.", ())
        return self._refine(r.task)

    def _phrases(self) -> list[tuple[Phase, str, int]]:
        """The phases still ahead, each with its wording and how many puts it completes."""
        goal = self.goal
        assert goal is not None
        o, t = goal.obj, goal.target
        draw = self.dice.stable("phases")
        phase = self.phase()
        order: list[tuple[Phase, str, int]] = []
        if goal.kind == "two":
            placed = self._placed_count()
            if placed == 0:
                if phase == "find":
                    order.append(("find", choose(_FIND, draw).format(o=o), 0))
                order.append(("place", choose(_PLACE, draw).format(o=o, t=t), 1))
            if placed <= 1:
                if placed == 0 or phase == "find":
                    order.append(("find", choose(_FIND_AGAIN, draw).format(o=o), 1))
                order.append(("place", choose(_PLACE_AGAIN, draw).format(o=o, t=t), 2))
            return order
        if phase == "find":
            order.append(("find", choose(_FIND, draw).format(o=o), 0))
        if goal.kind in APPLIANCE and phase in ("find", "process"):
            order.append(("process", choose(_PROCESS_WORDS[goal.kind], draw).format(o=o), 0))
        if goal.kind == "look":
            order.append(("light", choose(_LIGHT, draw).format(o=o, t=t), 0))
        else:
            order.append(("place", choose(_PLACE, draw).format(o=o, t=t), 1))
        return order

    def finish_scope(self) -> int:
        """The scope of a root judgement, for ``false_finish``: the steps the context shows."""
        return len(self.reading.executed)

    def _root(self) -> PlanAnswer:
        r = self.reading
        if r.kind != "init" and r.since_observation >= STUCK_AFTER:
            think = "I keep re-planning without acting; the next step is a plain action."
            return PlanAnswer(think, (self._unstuck(),))
        if self.phase() == "done":
            return PlanAnswer(f"The task is done: {r.goal}.", ())
        if self.phase() == "tidy":
            items = [self._leaf_text(a) for a in self.plan()]
            think = "The object is in place, but the task is not finished: I close what I opened."
            return PlanAnswer(think, tuple(items))
        if r.kind != "init" and self.dice.slip("false_finish", self.finish_scope()):
            return PlanAnswer(f"I think I have finished: {r.goal}.", ())
        items = [text for _, text, _ in self._phrases()]
        if len(items) == 1:
            actions = self.plan()
            exact = r.kind == "init" and len(actions) == 1  # one item: a grounding attempt
            items = [self._leaf_text(a, exact=exact) for a in actions] or items
        think = (
            f"The task is to {r.goal}. I will {items[0]}"
            + (f", then {items[1]}" if len(items) > 1 else "")
            + (" and finish the rest after that." if len(items) > 2 else ".")
        )
        return PlanAnswer(think, tuple(items))

    def _node_phase(self, task: str) -> tuple[Phase, int] | None:
        """The phase a mid-level subtask stands for, and the puts that complete it."""
        verb = verb_of(task)
        lowered = task.lower()
        again = any(w in lowered for w in ("another", "second", "other"))
        if verb == "find":
            return ("find", 1 if again else 0)
        if verb in APPLIANCE:
            return ("process", 0)
        if verb == "use":
            return ("light", 0)
        if verb == "put":
            return ("place", 2 if again else 1)
        return None

    def _phase_done(self, phase: Phase, puts: int) -> bool:
        goal = self.goal
        assert goal is not None
        current = self.phase()
        placed = self._placed_count()
        if current == "done":
            return True
        if phase == "find":
            return placed > puts or (current != "find" and placed >= puts)
        if phase == "process":
            return current in ("place", "done") or (self.room.holding is None and placed >= 1)
        if phase == "place":
            return placed >= puts
        if phase == "light":
            return bool(self.room.lamp_on)
        return False

    def _down(self, task: str, *, max_depth: bool) -> PlanAnswer:
        if task in self.valid:
            return self._ground(task, task)
        if self.reading.since_observation >= STUCK_AFTER:
            return self._ground(task, self._unstuck())
        action = self._leaf_action(task)
        if action is not None:
            return self._ground(task, action)
        node = self._node_phase(task)
        actions = [] if node is not None and self._phase_done(*node) else self.plan()
        if not actions:
            return PlanAnswer(f"Nothing is left to do for {task}.", ())
        if max_depth or len(actions) == 1 or self._leaf_text(actions[0]) == task:
            return self._ground(task, actions[0])
        items = [self._leaf_text(a) for a in actions]
        if self.dice.slip("detour", len(actions)):
            others = [a for a in self.valid if a.startswith("go to ") and a != actions[0]]
            if others:
                items.insert(0, self._leaf_text(choose(others, self.dice.draw("detour"))))
        think = f"To {task}, I will {items[0]} first."
        return PlanAnswer(think, tuple(items))

    def _unstuck(self) -> str:
        actions = [a for a in self.plan() if a in self.valid]
        if actions:
            return actions[0]
        moves = [a for a in self.valid if a.startswith("go to ")] or list(self.valid) or ["look"]
        return choose(moves, self.dice.draw("unstuck"))

    def _refine(self, task: str) -> PlanAnswer:
        r = self.reading
        if r.since_observation >= STUCK_AFTER:
            think = "I keep re-planning without acting; the next step is a plain action."
            return PlanAnswer(think, (self._unstuck(),))
        node = self._node_phase(task)
        done = r.done or r.failed or "the last subtask"
        if node is not None and self._phase_done(*node):
            return PlanAnswer(f"{task[:1].upper()}{task[1:]} is complete.", ())
        actions = self.plan()
        if not actions:
            return PlanAnswer(f"Nothing more can be done for {task}.", ())
        if r.kind != "fail" and self.dice.slip("early_done", len(actions)):
            return PlanAnswer(f"After {done}, {task} should be complete.", ())
        items = [
            self._leaf_text(a, exact=r.kind == "fail" and i == 0) for i, a in enumerate(actions)
        ]
        seen = self._seen_note()
        think = f"{done[:1].upper()}{done[1:]} is done.{seen} Next: {items[0]}."
        return PlanAnswer(think, tuple(items))

    def _ground(self, task: str, action: str) -> PlanAnswer:
        if action in self.valid and self.dice.slip("ground_wrong", 1):
            others = [a for a in self.valid if a.startswith("go to ") and a != action]
            if others:
                action = choose(others, self.dice.draw("wrong"))
        elif self.dice.slip("ground_inexact", 1):
            action = self._inexact(task, action)
        return PlanAnswer(f"The valid action for {task} is {action}.", (action,))

    def _inexact(self, task: str, action: str) -> str:
        forms = [action.replace(" in/on ", " in "), action.replace(" from ", " in "), task]
        forms = [f for f in forms if f != action] or [action + "."]
        return choose(forms, self.dice.draw("inexact"))

    def _leaf_action(self, task: str) -> str | None:
        """The valid action a leaf-like subtask names (same verb, its ids), if exactly one."""
        verb = verb_of(task)
        if verb in (None, "find") or (verb == "put" and not ids_in(task)):
            return None
        names = set(ids_in(task))
        if not names:
            return None
        prefix = {"go": "go to ", "use": "use ", "examine": "examine "}.get(verb, f"{verb} ")
        if verb == "put":
            prefix = "move " if self.room.dialect == "move" else "put "
        found = [a for a in self.valid if a.startswith(prefix) and names <= set(ids_in(a))]
        return found[0] if len(found) == 1 else None

    def _leaf_text(self, action: str, *, exact: bool = False) -> str:
        key = (action, sum(1 for e in self.reading.executed if e.action == action))
        if exact or self.dice.chance(self.dice.rates.exact_leaf, "exact", *key):
            return action
        verb = verb_of(action)
        ids = ids_in(action)
        words = _LEAF_WORDS.get(verb or "", ())
        if not words or not ids:
            return action
        if verb in ("go", "open", "close"):
            values = {"r": ids[0], "o": ids[0]}
        else:
            values = {"o": ids[0], "r": ids[-1]}
        return favourite(words, self.dice.stable("leaf", *key)).format(**values)

    def _seen_note(self) -> str:
        if self.goal is None or self.room.at is None:
            return ""
        here = self.room.contents.get(self.room.at)
        if here is None:
            return ""
        wanted = [o for o in here if self._wanted(o)]
        if wanted:
            return f" I see {wanted[0]} here."
        return f" No {self.goal.obj} on {self.room.at}."

    # -- flat baselines --------------------------------------------------------------------

    def _steps_done(self) -> int:
        r = self.reading
        return len(r.actions_so_far) if r.actions_so_far is not None else len(r.executed)

    def step(self) -> StepAnswer:
        """A flat baseline's step."""
        r = self.reading
        actions = self.plan()
        if self.goal is None or not actions:
            return StepAnswer(f"The task is to {r.goal}. I look around.", "look")
        remaining = len(actions) + {"find": 6, "process": 4, "light": 2, "place": 2}.get(
            self.phase(), 0
        )
        scope = int(remaining * 1.5) if r.protocol == "cot" else remaining
        reasoning = (
            f"The task is to {r.goal}.{self._seen_note()} Next I {self._leaf_text(actions[0])}."
        )
        action = actions[0]
        if self.dice.slip("false_finish", self._steps_done()):
            return StepAnswer(f"The task is to {r.goal}. It looks complete.", "Finish")
        if self.dice.slip("flat_drift", scope):
            others = [a for a in self.valid if a.startswith("go to ") and a != action]
            if others:
                action = choose(others, self.dice.draw("drift"))
        elif self.dice.slip("ground_inexact", scope):
            action = self._inexact(self._leaf_text(action), action)
        return StepAnswer(reasoning, action)
