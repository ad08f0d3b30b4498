"""Robotouille knowledge: the kitchen's state as the conversation shows it, and the expert's plan.

The state is read from the observations the conversation holds. The observation text shows no
timer progress (frying, filling, boiling), so where the conversation still shows the episode from
its first observation, the executed actions are replayed on the engine from there, which gives
the exact state with its timers; where messages were trimmed, the latest observation is used as
it stands (timers unknown, like a model that forgot).

What to do comes from the engine's expert (:func:`harecap.envs.robotouille.search_plan`). Plans
are *anchored*: the plan searched at the episode's start is followed while the executed actions
follow it, and a new plan is searched from the first state that left it. So the plan at each
call is a pure function of the conversation, and one search serves many calls.

A plan is cut into *units* (the steps that end with an item placed, stacked, added, cooked or cut)
and *segments* (consecutive units about the same item); ``phrasing`` words them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from harecap.envs.robotouille import (
    Domain,
    Goal,
    Grounding,
    State,
    apply,
    compile_goal,
    groundings,
    is_goal,
    load_domain,
    load_problem,
    parse_observation,
    resolve_robotouille_dir,
)
from harecap.envs.robotouille.datafiles import EXAMPLES_DIR, domain_path
from harecap.envs.robotouille.effects import Atom, Entity, split_name
from harecap.envs.robotouille.problem import Problem
from harecap.envs.robotouille.state import apply_grounding, make_state
from harecap.envs.robotouille.suites import instruction
from harecap.envs.robotouille.tiny import tiny_data_dir
from harecap.errors import DataNotFoundError, HarecapError
from harecap.sim.memo import Memo, digest
from harecap.sim.planning import plan_state
from harecap.sim.reading import VALID_ACTIONS, Reading, SeenObservation

ROBOT = "robot1"

END_NAMES = frozenset(
    {
        "place-item",
        "place-container",
        "stack",
        "add-to",
        "fill-bowl",
        "cook",
        "fry",
        "fill-pot",
        "boil-water",
    }
)
"""Actions that end a unit (the others run on: moves, pick-ups, unstacking, cutting, waiting)."""

PROCESS_NAMES = ("cut", "cook", "fry")


@dataclass(frozen=True, slots=True)
class Step:
    """One action of a plan, with what the engine knows about it."""

    text: str
    name: str
    """The domain's action name (``move``, ``pick-up-item``, ``stack``, ``wait``...)."""
    args: Mapping[str, str]
    """Parameter -> object (``{"p1": "robot1", "i1": "bread1", "s1": "table2"}``)."""
    types: Mapping[str, str]
    """Parameter -> object type."""

    @property
    def subject(self) -> str | None:
        """The item the action is about (else its container); ``None`` for moves and waits."""
        for wanted in ("item", "container"):
            for param, type_ in self.types.items():
                if type_ == wanted:
                    return self.args[param]
        return None

    @property
    def ids(self) -> tuple[str, ...]:
        """The objects it names, without the robot."""
        return tuple(v for v in self.args.values() if v != ROBOT)

    def arg(self, param: str) -> str:
        """The object bound to ``param`` (``""`` when the action has no such parameter)."""
        return self.args.get(param, "")


@dataclass(frozen=True, slots=True)
class Unit:
    """Consecutive steps ending with one effect on one item, e.g. fetch and cut ``lettuce1``."""

    subject: str | None
    verb: str
    """The action name of the unit's last step (``wait`` for a run of waits)."""
    steps: tuple[Step, ...]

    @property
    def last(self) -> Step:
        """The final step."""
        return self.steps[-1]


@dataclass(frozen=True, slots=True)
class Segment:
    """Consecutive units about the same item: what a person calls one part of the recipe."""

    subject: str | None
    units: tuple[Unit, ...]

    @property
    def steps(self) -> tuple[Step, ...]:
        """All steps of the segment."""
        return tuple(s for u in self.units for s in u.steps)


@dataclass(frozen=True, slots=True)
class View:
    """What the sim knows in one Robotouille call: the state, its plan, its valid actions."""

    state: State
    plan: tuple[Step, ...] | None
    """The expert's steps from this state; ``None`` when no plan could be found."""
    valid: tuple[Step, ...]
    """The valid actions of the state, as steps."""
    exact_timers: bool
    """True when the state was replayed from the episode's start (timers are known)."""

    @property
    def done(self) -> bool:
        """Whether the goal holds."""
        return is_goal(self.state)

    def base(self, name: str) -> str:
        """The type name of an object id (``bread`` for ``bread12``)."""
        return split_name(name)[0]


# -- plans into units and segments ---------------------------------------------------------


def units_of(steps: Sequence[Step]) -> list[Unit]:
    """Cut steps into units: each ends with an ending action, a run of cuts or a run of waits."""
    out: list[Unit] = []
    current: list[Step] = []
    previous_subject: str | None = None
    for i, step in enumerate(steps):
        current.append(step)
        following = steps[i + 1] if i + 1 < len(steps) else None
        run_ends = step.name in ("cut", "wait") and (
            following is None or following.name != step.name
        )
        if step.name in END_NAMES or run_ends or following is None:
            subject = step.subject if step.name != "wait" else previous_subject
            if subject is None:
                subject = next((s.subject for s in current if s.subject), previous_subject)
            out.append(Unit(subject, step.name, tuple(current)))
            previous_subject = subject or previous_subject
            current = []
    return out


def segments_of(units: Sequence[Unit]) -> list[Segment]:
    """Group consecutive units with the same subject."""
    out: list[Segment] = []
    for u in units:
        if out and out[-1].subject == u.subject:
            out[-1] = Segment(u.subject, (*out[-1].units, u))
        else:
            out.append(Segment(u.subject, (u,)))
    return out


# -- the knowledge base --------------------------------------------------------------------


class RobotouilleKnowledge:
    """Domain, goals and the expert, with memo tables; shared by all calls of one sim model.

    Args:
        data_dir: The Robotouille data folder (``None``: found as the env finds it).
    """

    def __init__(self, data_dir: Path | None = None) -> None:
        self.data_dir = data_dir
        self._root: Path | None = None
        self._domain: Domain | None = None
        self._problems: dict[str, Problem] | None = None
        self._parsed: Memo[str, State] = Memo(4096)
        self._goals: Memo[tuple[str, tuple[str, ...]], Goal] = Memo(512)
        self._plans: Memo[tuple[str, State], tuple[str, ...]] = Memo(4096)
        self._replays: Memo[str, _Replayed] = Memo(8192)
        self._courses: Memo[str, _Course] = Memo(256)

    @property
    def domain(self) -> Domain:
        """The domain, loaded on first use."""
        if self._domain is None:
            self._domain = load_domain(domain_path(self._data_root()))
        return self._domain

    def _data_root(self) -> Path:
        """The upstream data folder, else (none given and none found) the tiny tasks' folder."""
        if self._root is None:
            try:
                self._root = resolve_robotouille_dir(self.data_dir)
            except DataNotFoundError:
                if self.data_dir is not None:
                    raise
                self._root = tiny_data_dir()
        return self._root

    def problem_for(self, goal_text: str) -> Problem | None:
        """The task file whose goal sentence the prompt states (ReCAP drops its period).

        The data folder's tasks, and the project's own tiny tasks when no folder is given.
        """
        if self._problems is None:
            problems: dict[str, Problem] = {}
            roots = [self._data_root()]
            if self.data_dir is None and roots[0] != tiny_data_dir():
                roots.append(tiny_data_dir())
            for path in sorted(p for root in roots for p in (root / EXAMPLES_DIR).glob("*/*.json")):
                name = f"{path.parent.name}/{path.stem}"
                problem = load_problem(path, name=name)
                problems.setdefault(instruction(problem.goal_description), problem)
            self._problems = problems
        return self._problems.get(instruction(goal_text))

    def goal(self, goal_text: str, state: State) -> Goal | None:
        """The compiled goal of the task the prompt names, over the state's objects."""
        problem = self.problem_for(goal_text)
        if problem is None:
            return None
        key = (goal_text, tuple(o.name for o in state.objects))
        return self._goals.get_or(
            key,
            lambda: compile_goal(
                problem.goal, state.objects, self.domain, problem.goal_description
            ),
        )

    def parse(self, seen: SeenObservation, goal: Goal | None) -> State:
        """The state an observation shows (no timers), with ``goal`` attached."""
        text = seen.text + "\n\n" + VALID_ACTIONS + "\n".join(seen.valid_actions)
        placeholder = goal or _NO_GOAL
        parsed = self._parsed.get_or(text, lambda: self._parse(text))
        return make_state(self.domain, placeholder, parsed.objects, parsed.atoms)

    def _parse(self, text: str) -> State:
        obs = parse_observation(text, self.domain)
        return make_state(self.domain, _NO_GOAL, obs.objects, obs.atoms)

    def view(self, reading: Reading) -> View | None:
        """The state, plan and valid actions of a request; ``None`` if it shows no observation.

        Raises:
            HarecapError: the goal sentence is not one of the data folder's tasks.
        """
        latest = reading.observation
        if latest is None:
            return None
        first = reading.initial or latest
        bare = self.parse(first, None)
        goal = self.goal(reading.goal, bare)
        if goal is None:
            raise HarecapError(
                f"the simulated LLM knows no Robotouille task with the goal {reading.goal!r} "
                f"(it reads the goals of the task files in {self._data_root() / EXAMPLES_DIR})"
            )
        replayed = self._replay(reading, goal)
        shown = self.parse(latest, goal)
        if not _same(replayed.state, shown):
            replayed = self._place(shown, self._course(reading, goal), exact=False)
        state, exact = replayed.state, replayed.exact
        plan = None if replayed.plan is None else replayed.plan[replayed.offset :]
        return View(
            state=state,
            plan=None if plan is None else self.steps(state, plan),
            valid=tuple(self._step(g) for g in groundings(state)),
            exact_timers=exact,
        )

    def plan(self, state: State) -> tuple[str, ...] | None:
        """The expert's plan from ``state`` (memoized); ``None`` if none can be found."""
        key = (state.goal.description, state)
        found = self._plans.get(key)
        if found is not None:
            return found or None
        actions = plan_state(state)
        self._plans.put(key, actions or ())
        return actions

    def steps(self, state: State, actions: Sequence[str]) -> tuple[Step, ...]:
        """The plan's actions as steps (walking the engine along it)."""
        out: list[Step] = []
        current = state
        for text in actions:
            match = next((g for g in groundings(current) if g.text == text), None)
            if match is None:
                break
            out.append(self._step(match))
            current = apply_grounding(current, match)
        return tuple(out)

    @staticmethod
    def _step(g: Grounding) -> Step:
        action = g.action
        args = dict(zip(action.params, g.args, strict=True))
        types = dict(zip(action.params, action.param_types, strict=True))
        return Step(text=g.text, name=action.name, args=args, types=types)

    def _course(self, reading: Reading, goal: Goal) -> _Course | None:
        """The plan of the episode's first state and the states along it (memoized)."""
        first = reading.initial
        if first is None:
            return None
        key = digest("course", goal.description, first.text, first.valid_actions)
        course = self._courses.get(key)
        if course is None:
            course = _course_from(self.parse(first, goal), self.plan(self.parse(first, goal)))
            self._courses.put(key, course)
        return course

    def _replay(self, reading: Reading, goal: Goal) -> _Replayed:
        """Replay the executed actions the conversation shows, keeping the plan anchor.

        The chain starts at the episode's first state (pinned in ReCAP's history). An action
        that does not follow from the state before it (messages were trimmed) restarts the chain
        at the observation shown after it, placed on the first state's course if it lies there.
        """
        course = self._course(reading, goal)
        if course is None:
            latest = reading.observation
            assert latest is not None
            return self._place(self.parse(latest, goal), None, exact=False)
        first = reading.initial
        assert first is not None
        key = digest("start", goal.description, first.text, first.valid_actions)
        result = _Replayed(course.states[0], True, course.plan, 0)
        for executed in reading.executed:
            key = digest(key, executed.action, executed.after.text, executed.after.valid_actions)
            found = self._replays.get(key)
            if found is None:
                found = self._advance(result, executed.action, executed.after, goal, course)
                self._replays.put(key, found)
            result = found
        return result

    def _advance(
        self,
        previous: _Replayed,
        action: str,
        after: SeenObservation,
        goal: Goal,
        course: _Course,
    ) -> _Replayed:
        state = previous.state
        match = next((g for g in groundings(state) if g.text == action), None)
        shown = self.parse(after, goal)
        new = None if match is None else apply_grounding(state, match)
        if new is None or not _same(new, shown):
            return self._place(shown, course, exact=False)
        plan, offset = previous.plan, previous.offset
        if plan is not None and offset < len(plan) and plan[offset] == action:
            return _Replayed(new, previous.exact, plan, offset + 1)
        return self._place(new, course, exact=previous.exact)

    def _place(self, state: State, course: _Course | None, *, exact: bool) -> _Replayed:
        """Anchor a state: on the first state's course if it is there, else a new plan.

        A state on the course takes the course's timers and the rest of its plan. A state that
        differs from one on the course only by where the robot stands goes back there first (a
        detour repaired). Any other state gets a plan of its own.
        """
        if course is not None:
            at = course.index.get((state.atoms, state.objects))
            if at is not None:
                return _Replayed(course.states[at], exact, course.plan, at)
            near = course.near.get((_without_robot(state.atoms), state.objects))
            if near is not None:
                timed = make_state(
                    state.domain,
                    state.goal,
                    state.objects,
                    state.atoms,
                    course.states[near].effects,
                )
                repaired = self._repair(timed, course, near)
                if repaired is not None:
                    return _Replayed(timed, False, repaired, 0)
        plan = self.plan(state)
        return _Replayed(state, exact, plan, 0)

    def _repair(self, state: State, course: _Course, at: int) -> tuple[str, ...] | None:
        """The course's plan from ``at``, first moving to where the course has the robot."""
        assert course.plan is not None
        tail = course.plan[at:]
        target = _robot_at(course.states[at].atoms)
        moves = {
            g.args[g.action.params.index("s2")]: g.text
            for g in groundings(state)
            if g.action.name == "move"
        }
        if target is None or target not in moves:
            return None
        first = self.steps(course.states[at], tail[:1])
        if first and first[0].name == "move":
            destination = first[0].arg("s2")
            if destination == _robot_at(state.atoms):
                plan = tail[1:]
            elif destination in moves:
                plan = (moves[destination], *tail[1:])
            else:
                return None
        else:
            plan = (moves[target], *tail)
        return plan if len(self.steps(state, plan)) == len(plan) else None


@dataclass(frozen=True, slots=True)
class _Course:
    """A plan and the exact states along it, indexed by what an observation shows of them."""

    plan: tuple[str, ...] | None
    states: tuple[State, ...]
    index: Mapping[tuple[frozenset[Atom], tuple[Entity, ...]], int]
    near: Mapping[tuple[frozenset[Atom], tuple[Entity, ...]], int]


def _course_from(start: State, plan: tuple[str, ...] | None) -> _Course:
    states = [start]
    for text in plan or ():
        states.append(apply(states[-1], text))
    index: dict[tuple[frozenset[Atom], tuple[Entity, ...]], int] = {}
    near: dict[tuple[frozenset[Atom], tuple[Entity, ...]], int] = {}
    for i, state in enumerate(states):
        index.setdefault((state.atoms, state.objects), i)
        near.setdefault((_without_robot(state.atoms), state.objects), i)
    return _Course(plan, tuple(states), index, near)


def _same(a: State, b: State) -> bool:
    return a.atoms == b.atoms and a.objects == b.objects


def _without_robot(atoms: frozenset[Atom]) -> frozenset[Atom]:
    """The atoms without where the robot stands (``loc`` and ``vacant``)."""
    return frozenset(a for a in atoms if a[0] not in ("loc", "vacant"))


def _robot_at(atoms: frozenset[Atom]) -> str | None:
    return next((a[2] for a in atoms if a[0] == "loc"), None)


# -- planning -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Replayed:
    state: State
    exact: bool
    """True when the state's timers are known (replayed from the first state)."""
    plan: tuple[str, ...] | None
    """The anchor plan (``None``: none could be found)."""
    offset: int
    """How far along the anchor plan the state is."""


def _no_goal() -> Goal:
    return Goal(
        description="",
        literals=(),
        domains=(),
        groups=(),
        group_names=(),
        labels=(),
        feasible=True,
        n_conjunctions=1,
    )


_NO_GOAL = _no_goal()
