"""Properties of the rule grounder over random libraries, tasks and valid-action sets."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harecap.core import GroundDecision, IdSyntax
from harecap.rules import Rule, RuleGrounder, RuleLibrary, canonical_leaf_text, rho
from harecap.rules.settings import GroundingSettings

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
ID = re.compile(RT.pattern)

ACTIONS = [
    "Pick up {item} from {station} using robot1",
    "Place {item} on {station} using robot1",
    "Stack {item} on top of {item2} using robot1",
    "Cut {item} on {station} using robot1",
    "Move robot1 from {station} to {station2}",
]
TASKS = [
    "pick up {item}",
    "place {item} on {station}",
    "stack {item} on {item2}",
    "cut {item}",
    "handle {item}",
    "go to {station}",
    "prepare lunch",
]
ITEMS = ["bread", "patty", "lettuce"]
STATIONS = ["table", "board"]


def key(template: str) -> str:
    text = template.format(item="bread1", item2="patty1", station="table1", station2="board1")
    return canonical_leaf_text(text, RT)


ACTION_KEYS = [key(a) for a in ACTIONS]
TASK_KEYS = [key(t) for t in TASKS]


@st.composite
def fill(draw: st.DrawFn, template: str) -> str:
    def n() -> int:
        return draw(st.integers(1, 2))

    return template.format(
        item=f"bread{n()}", item2=f"patty{n()}", station=f"table{n()}", station2=f"board{n()}"
    )


valid_sets = st.lists(
    st.sampled_from(ACTIONS).flatmap(lambda t: fill(t)), min_size=0, max_size=10
).map(lambda actions: [*dict.fromkeys(actions), "Do nothing"])
tasks = st.sampled_from(TASKS).flatmap(lambda t: fill(t))


@st.composite
def libraries(draw: st.DrawFn) -> RuleLibrary:
    """Rules over a few task keys, so that most tasks meet several rules."""
    keys = draw(st.lists(st.sampled_from(TASK_KEYS), min_size=1, max_size=3, unique=True))
    rules = st.builds(
        lambda t, a, n, b: Rule(task_key=t, action_key=a, support=n, binding=b),
        st.sampled_from(keys),
        st.sampled_from(ACTION_KEYS),
        st.integers(0, 12),
        st.one_of(st.none(), st.sampled_from([(0,), (0, 1), (1, 0), (0, 2)])),
    )
    return RuleLibrary(draw(st.lists(rules, min_size=1, max_size=10, unique_by=lambda r: r.id)))


@st.composite
def scenarios(draw: st.DrawFn) -> tuple[RuleLibrary, str, list[str]]:
    """A library, a task whose key the library usually knows, and valid actions."""
    library = draw(libraries())
    known = [t for t in TASKS if key(t) in library.task_keys]
    prefer_known = bool(known) and draw(st.integers(0, 4)) > 0
    template = draw(st.sampled_from(known if prefer_known else TASKS))
    return library, draw(fill(template)), draw(valid_sets)


grounder_settings = st.fixed_dictionaries(
    {
        "min_support": st.integers(1, 6),
        "margin": st.sampled_from([0.0, 0.5, 1.0, 2.0]),
        "order_aware": st.booleans(),
    }
)


@dataclass(frozen=True)
class Shape:
    fired: bool
    reason: str
    rule_id: str | None
    score: float | None
    index: int | None


def shape(decision: GroundDecision, valid: list[str]) -> Shape:
    index = valid.index(decision.action) if decision.action is not None else None
    return Shape(decision.fired, decision.reason, decision.rule_id, decision.score, index)


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])  # CI machines are shared
@given(scenarios(), grounder_settings)
def test_never_returns_an_action_outside_the_valid_set(
    scenario: tuple[RuleLibrary, str, list[str]], kw: dict[str, Any]
) -> None:
    library, task, valid = scenario
    decision = RuleGrounder(library, RT, GroundingSettings(**kw)).ground(task, valid)
    assert decision.action is None or decision.action in valid
    assert decision.fired == (decision.reason == "fired")


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])  # CI machines are shared
@given(scenarios(), grounder_settings, st.permutations(range(1, 10)), st.permutations(range(1, 10)))
def test_renaming_ids_consistently_keeps_the_decision_shape(
    scenario: tuple[RuleLibrary, str, list[str]],
    kw: dict[str, Any],
    perm_a: list[int],
    perm_b: list[int],
) -> None:
    library, task, valid = scenario

    def rename(text: str) -> str:
        def one(m: re.Match[str]) -> str:
            perm = perm_a if m.group(1) in ("bread", "table") else perm_b
            return f"{m.group(1)}{perm[int(m.group(2)) - 1]}"

        return ID.sub(one, text)

    g = RuleGrounder(library, RT, GroundingSettings(**kw))
    renamed_valid = [rename(a) for a in valid]
    assert shape(g.ground(task, valid), valid) == shape(
        g.ground(rename(task), renamed_valid), renamed_valid
    )


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])  # CI machines are shared
@given(tasks, st.integers(1, 12), st.data())
def test_a_rule_matching_several_valid_actions_abstains(
    task: str, support: int, data: st.DataObject
) -> None:
    g = RuleGrounder(
        RuleLibrary(
            [Rule(task_key=key("handle {item}"), action_key=key(ACTIONS[0]), support=support)]
        ),
        RT,
        GroundingSettings(min_support=1),
    )
    item = f"bread{data.draw(st.integers(1, 3))}"
    stations = data.draw(st.lists(st.integers(1, 5), min_size=2, max_size=4, unique=True))
    valid = [ACTIONS[0].format(item=item, station=f"table{s}") for s in stations]
    decision = g.ground(f"handle {item}", [*valid, "Do nothing"])
    assert (decision.action, decision.reason) == (None, "no_unique_match")


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])  # CI machines are shared
@given(st.integers(1, 30), st.integers(1, 30), st.sampled_from([0.5, 1.0, 1.5]))
def test_close_candidates_on_different_actions_abstain(a: int, b: int, margin: float) -> None:
    library = RuleLibrary(
        [
            Rule(task_key="handle bread#", action_key=key(ACTIONS[0]), support=a),
            Rule(task_key="handle bread#", action_key=key(ACTIONS[3]), support=b),
        ]
    )
    valid = ["Pick up bread1 from table1 using robot1", "Cut bread1 on table1 using robot1"]
    decision = RuleGrounder(library, RT, GroundingSettings(min_support=1, margin=margin)).ground(
        "handle bread1", valid
    )
    assert decision.fired == (abs(rho(a) - rho(b)) >= margin)
    if decision.fired:
        assert decision.action == valid[0 if a > b else 1]


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])  # CI machines are shared
@given(scenarios(), st.integers(1, 6), st.integers(0, 6), st.booleans())
def test_raising_m_never_adds_firings_without_the_margin_test(
    scenario: tuple[RuleLibrary, str, list[str]], m: int, extra: int, order_aware: bool
) -> None:
    library, task, valid = scenario
    low = RuleGrounder(
        library, RT, GroundingSettings(min_support=m, margin=0.0, order_aware=order_aware)
    )
    high = RuleGrounder(
        library, RT, GroundingSettings(min_support=m + extra, margin=0.0, order_aware=order_aware)
    )
    at_high = high.ground(task, valid)
    if at_high.fired:
        assert low.ground(task, valid).action == at_high.action


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])  # CI machines are shared
@given(scenarios(), st.integers(1, 6), st.integers(0, 6), grounder_settings)
def test_raising_m_never_changes_a_fired_action(
    scenario: tuple[RuleLibrary, str, list[str]], m: int, extra: int, kw: dict[str, Any]
) -> None:
    library, task, valid = scenario
    kw = {**kw, "min_support": m}
    low = RuleGrounder(library, RT, GroundingSettings(**kw)).ground(task, valid)
    kw["min_support"] = m + extra
    high = RuleGrounder(library, RT, GroundingSettings(**kw)).ground(task, valid)
    if low.fired and high.fired:
        assert low.action == high.action
    if high.fired and not low.fired:
        # the only way: a low-support rival within the margin is gone at the higher gate
        assert low.reason == "ambiguous_margin"


def test_raising_m_can_add_a_firing_through_the_margin_test() -> None:
    library = RuleLibrary(
        [
            Rule(task_key="handle bread#", action_key=key(ACTIONS[0]), support=5),
            Rule(task_key="handle bread#", action_key=key(ACTIONS[3]), support=1),
        ]
    )
    valid = ["Pick up bread1 from table1 using robot1", "Cut bread1 on table1 using robot1"]
    assert RuleGrounder(library, RT, GroundingSettings(min_support=1)).ground(
        "handle bread1", valid
    ).reason == ("ambiguous_margin")
    assert (
        RuleGrounder(library, RT, GroundingSettings(min_support=2))
        .ground("handle bread1", valid)
        .fired
    )
