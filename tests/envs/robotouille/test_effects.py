"""Special effects and their upstream timing quirks (spec 1.5-1.7)."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from typing import Any

from harecap.envs.robotouille import ROBOTOUILLE_IDS, State, apply, render, valid_actions
from harecap.envs.robotouille.effects import Effect, Scratch, split_name, tick

Kitchen = Callable[..., State]


def play(state: State, actions: Sequence[str]) -> list[State]:
    """The states after each action (the first entry is ``state`` itself)."""
    states = [state]
    for action in actions:
        states.append(apply(states[-1], action))
    return states


def true(state: State, *atom: str) -> bool:
    return tuple(atom) in state.atoms


COOK = [("board", 0, 1), ("stove", 1, 1), ("table", 2, 1), ("stove", 3, 1)]


def test_cook_shows_cooked_three_steps_after_the_cook_step(kitchen: Kitchen) -> None:
    state = kitchen(COOK, [("patty", 1, 1, ["iscookable"])], robot=(1, 0))
    states = play(state, ["Cook patty1 on stove1 using robot1"] + ["Do nothing"] * 3)
    assert true(states[1], "iscooking", "patty1")
    assert [true(s, "iscooked", "patty1") for s in states] == [False, False, False, False, True]
    assert not true(states[4], "iscooking", "patty1")
    assert [e.describe() for e in states[1].effects] == [
        "ConditionalEffect(i1, False, patty1){DelayedEffect(i1, False, 1, patty1)}"
    ]
    assert states[4].effects == ()


def test_timer_pauses_off_the_stove_and_resumes_on_the_same_stove(kitchen: Kitchen) -> None:
    state = kitchen(COOK, [("patty", 1, 1, ["iscookable"])], robot=(1, 0))
    states = play(
        state,
        [
            "Cook patty1 on stove1 using robot1",
            "Pick up patty1 from stove1 using robot1",
            "Do nothing",
            "Do nothing",
            "Place patty1 on stove1 using robot1",
            "Do nothing",
            "Do nothing",
        ],
    )
    progress = [s.effects[0].nested[0].progress if s.effects else None for s in states]
    assert progress == [None, 1, 1, 1, 1, 2, 3, None]
    # Off the stove the conditional forces its fx false: the item is not "cooking".
    assert [true(s, "iscooking", "patty1") for s in states[1:6]] == [
        True,
        False,
        False,
        False,
        True,
    ]
    assert [true(s, "iscooked", "patty1") for s in states] == [False] * 7 + [True]


def test_cooking_on_another_stove_starts_a_second_timer_and_keeps_the_first(
    kitchen: Kitchen,
) -> None:
    state = kitchen(COOK, [("patty", 1, 1, ["iscookable"])], robot=(1, 0))
    states = play(
        state,
        [
            "Cook patty1 on stove1 using robot1",
            "Pick up patty1 from stove1 using robot1",
            "Move robot1 from stove1 to stove2",
            "Place patty1 on stove2 using robot1",
            "Cook patty1 on stove2 using robot1",
            "Do nothing",
            "Do nothing",
            "Do nothing",
        ],
    )
    assert [e.describe() for e in states[5].effects] == [
        "ConditionalEffect(i1, False, patty1){DelayedEffect(i1, False, 1, patty1)}",
        "ConditionalEffect(i1, False, patty1){DelayedEffect(i1, False, 1, patty1)}",
    ]
    assert states[5].effects[1].conditions[0][0] == ("item_on", "patty1", "stove2")
    # The new timer finishes 3 steps after its cook; the old one waits for stove1 forever.
    assert [true(s, "iscooked", "patty1") for s in states[5:]] == [False, False, False, True]
    assert [e.describe() for e in states[8].effects] == [
        "ConditionalEffect(i1, False, patty1){DelayedEffect(i1, False, 1, patty1)}"
    ]


def test_cuts_accumulate_per_item_across_boards(kitchen: Kitchen) -> None:
    stations = [("board", 0, 1), ("board", 1, 1), ("table", 2, 1)]
    state = kitchen(stations, [("lettuce", 0, 1, ["iscuttable"])])
    states = play(
        state,
        [
            "Cut lettuce1 on board1 using robot1",
            "Cut lettuce1 on board1 using robot1",
            "Pick up lettuce1 from board1 using robot1",
            "Move robot1 from board1 to board2",
            "Place lettuce1 on board2 using robot1",
            "Cut lettuce1 on board2 using robot1",
        ],
    )
    assert [true(s, "iscut", "lettuce1") for s in states] == [False] * 6 + [True]
    assert states[5].effects[0].describe() == "RepetitiveEffect(i1, False, 2, lettuce1){}"
    # Lettuce is not fryable after cutting, so its conditional never completes.
    assert [e.describe() for e in states[6].effects] == ["ConditionalEffect(i1, False, lettuce1){}"]


def test_third_cut_makes_a_fryable_if_cut_item_fryable_in_the_same_step(kitchen: Kitchen) -> None:
    state = kitchen([("board", 0, 1)], [("onion", 0, 1, ["iscuttable", "isfryableifcut"])])
    states = play(state, ["Cut onion1 on board1 using robot1"] * 3 + ["Do nothing"])
    assert [true(s, "isfryable", "onion1") for s in states] == [False, False, False, True, True]
    assert "onion1 can be fried in a fryer" in render(states[3])
    # Completed in the activation of step 3 but right after the removed repetitive effect, the
    # conditional lingers (completed) for one step.
    assert [e.describe() for e in states[3].effects] == ["ConditionalEffect(i1, True, onion1){}"]
    assert states[4].effects == ()


def test_an_effect_after_a_removed_one_is_not_ticked_in_that_step(kitchen: Kitchen) -> None:
    items = [("onion", 0, 1, ["iscuttable", "isfryableifcut"]), ("patty", 1, 1, ["iscookable"])]
    state = kitchen(COOK, items)
    states = play(
        state,
        [
            "Cut onion1 on board1 using robot1",
            "Cut onion1 on board1 using robot1",
            "Move robot1 from board1 to stove1",
            "Cook patty1 on stove1 using robot1",  # step 4: timer 1
            "Move robot1 from stove1 to board1",  # timer 2
            "Cut onion1 on board1 using robot1",  # timer 3; the onion's effects complete
            "Do nothing",  # the lingering conditional is removed: the timer is skipped
            "Do nothing",  # timer 4: cooked one step later than usual
        ],
    )
    assert [e.describe() for e in states[6].effects] == [
        "ConditionalEffect(i1, True, onion1){}",
        "ConditionalEffect(i1, False, patty1){DelayedEffect(i1, False, 3, patty1)}",
    ]
    assert [e.describe() for e in states[7].effects] == [
        "ConditionalEffect(i1, False, patty1){DelayedEffect(i1, False, 3, patty1)}"
    ]
    assert not true(states[7], "iscooked", "patty1")
    assert true(states[8], "iscooked", "patty1")


def test_reissued_fry_continues_the_running_timer(kitchen: Kitchen) -> None:
    stations = [("fryer", 0, 1), ("table", 1, 1)]
    state = kitchen(stations, [("chicken", 0, 1, ["isfryable"])])
    fry = "Fry chicken1 on fryer1 using robot1"
    states = play(state, [fry, fry, fry, "Do nothing"])
    # Frying again finds the running effect (equal but for its counter) and does not restart
    # it: the chicken is fried 3 steps after the first Fry, as with waiting.
    assert [len(s.effects) for s in states] == [0, 1, 1, 1, 0]
    assert [s.effects[0].nested[0].progress for s in states[1:4]] == [1, 2, 3]
    assert [true(s, "isfried", "chicken1") for s in states] == [False] * 4 + [True]
    assert fry in valid_actions(states[3])


def test_fill_pot_creates_water1_then_water2_appended_last(kitchen: Kitchen) -> None:
    stations = [("sink", 0, 1), ("stove", 1, 1), ("sink", 2, 1)]
    state = kitchen(stations, containers=[("pot", 0, 1), ("pot", 2, 1)])
    states = play(
        state,
        [
            "Fill pot1 with water from sink1 using robot1",
            "Move robot1 from sink1 to sink2",
            "Fill pot2 with water from sink2 using robot1",
            "Do nothing",
            "Do nothing",
            "Do nothing",
            "Do nothing",
        ],
    )
    names = [[o.name for o in s.objects if o.type == "meal"] for s in states]
    # pot1's fill completes in step 4 and is removed, so pot2's (next in the list) skips that
    # tick: water2 appears in step 7, not 6.
    assert names == [[], [], [], [], ["water1"], ["water1"], ["water1"], ["water1", "water2"]]
    assert true(states[4], "in", "water1", "pot1")
    assert not true(states[4], "container_empty", "pot1")
    assert (
        render(states[7])
        .split("\n\nValid Actions:")[0]
        .endswith(
            "Meal water1:\nwater1 is water\nwater1 is inside of pot1\n\n"
            "Meal water2:\nwater2 is water\nwater2 is inside of pot2"
        )
    )
    assert "Boil pot1's contents on" not in "\n".join(valid_actions(states[4]))
    ids = {m.group(0) for m in re.finditer(ROBOTOUILLE_IDS.pattern, render(states[7]).lower())}
    assert ids == {o.name for o in states[7].objects}


def test_boil_water_three_steps_after_boil(kitchen: Kitchen) -> None:
    stations = [("sink", 0, 1), ("stove", 1, 1)]
    state = kitchen(stations, containers=[("pot", 0, 1)])
    states = play(
        state,
        ["Fill pot1 with water from sink1 using robot1"]
        + ["Do nothing"] * 3
        + [
            "Pick up pot1 from sink1 using robot1",
            "Move robot1 from sink1 to stove1",
            "Place pot1 on stove1 using robot1",
            "Boil pot1's contents on stove1 using robot1",
        ]
        + ["Do nothing"] * 3,
    )
    assert [true(s, "isboiling", "water1") for s in states[8:]] == [False, False, False, True]


def test_new_object_names_continue_after_the_highest_id() -> None:
    scratch = Scratch(frozenset(), ())
    assert scratch.create("water", "meal") == "water1"
    scratch.objects.append(scratch.objects[0]._replace(name="water7"))
    assert scratch.create("water", "meal") == "water8"
    assert [o.name for o in scratch.objects] == ["water1", "water7", "water8"]
    assert split_name("table10") == ("table", "10")
    assert split_name("robot") == ("robot", "")


def _delayed(arg: str, progress: int, **kw: Any) -> Effect:
    fx = ((("isfried", arg), True),)
    return Effect("delayed", "i1", arg, fx, duration=4, progress=progress, **kw)


def test_tick_skips_the_effect_after_each_removed_one() -> None:
    effects = [_delayed("a1", 3), _delayed("b1", 1), _delayed("c1", 0, completed=True),
               _delayed("d1", 2)]  # fmt: skip
    scratch = Scratch(frozenset(), ())
    tick(effects, scratch)
    # a1 fires and is removed: b1 slides into its slot and is not ticked. c1 (already
    # completed) is removed: d1 slides in and is not ticked either.
    assert [(e.arg, e.progress) for e in effects] == [("b1", 1), ("d1", 2)]
    assert ("isfried", "a1") in scratch.atoms


def test_lookup_ignores_counters_so_a_reissued_effect_is_not_duplicated() -> None:
    running = _delayed("a1", 2)
    fresh = _delayed("a1", 0)
    assert running != fresh
    assert running.key == fresh.key
