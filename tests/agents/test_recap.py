"""RecapAgent with scripted replies on a tiny env: every branch, the hook, the caps."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from typing import Any

import pytest

from harecap.agents import EpisodeParts, RecapAgent, RecapConfig
from harecap.agents.config import PackName
from harecap.core import (
    Act,
    Completion,
    Finish,
    GroundDecision,
    Grounder,
    Message,
    Observation,
    Task,
    Usage,
)
from harecap.errors import BudgetExceeded, HarecapError, ReplyParseError
from harecap.llm import ScriptedModel
from harecap.rules.exact import ChainGrounder, ExactGrounder, NoGrounder
from harecap.trajectory import (
    Deviation,
    GroundAbstain,
    GroundFire,
    LLMCall,
    NodePop,
    NodePush,
    Recorder,
    ShadowCheck,
    WindowTrim,
)

PICK = "Pick up bread1 from table1 using robot1"
PLACE = "Place bread1 on board1 using robot1"
WAIT = "Do nothing"
ACTIONS = (PICK, PLACE, WAIT)


def plan(*subtasks: str, think: str = "t") -> str:
    return json.dumps({"think": think, "subtasks": list(subtasks)})


def make(
    replies: Sequence[str | Completion],
    grounder: Grounder | None = None,
    *,
    pack: PackName = "robotouille_sync",
    demo: Sequence[Message] | None = None,
    count_tokens: Callable[[Sequence[Message]], int] | None = None,
    **config: Any,
) -> tuple[RecapAgent, ScriptedModel, Recorder]:
    model = ScriptedModel(replies)
    recorder = Recorder()
    agent = RecapAgent(
        RecapConfig(prompt_pack=pack, **config),
        EpisodeParts(
            model=model,
            grounder=grounder or ExactGrounder(),
            recorder=recorder,
            demo=demo,
            count_tokens=count_tokens,
            episode_id="ep-1",
            sample_index=2,
        ),
    )
    return agent, model, recorder


def events(recorder: Recorder, kind: type[Any]) -> list[Any]:
    return [e for e in recorder.events if isinstance(e, kind)]


def calls(recorder: Recorder) -> list[LLMCall]:
    return events(recorder, LLMCall)


def deviations(recorder: Recorder) -> list[str]:
    return [e.name for e in events(recorder, Deviation)]


def test_episode_with_llm_leaf_and_exact_shortcut(tiny: Any, drive: Any) -> None:
    agent, model, recorder = make(
        [
            plan("get the bread", PLACE, think="root"),
            plan(PICK),  # DOWN for "get the bread": a grounding call
            plan(PLACE),  # LEAF_UP: one item while returning -> child -> shortcut
        ]
    )
    played = drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    assert played.success
    assert [a.action for a in played.acts] == [PICK, PLACE]
    first, second = played.acts
    assert (first.source, first.node_id, first.depth, first.call_id) == ("llm", "n1", 1, 1)
    assert first.node_task == "get the bread"
    assert (second.source, second.node_id, second.call_id) == ("exact_shortcut", "n2", None)
    assert model.remaining == 0
    recorded = calls(recorder)
    assert [c.prompt_kind for c in recorded] == ["init", "down", "leaf_up"]
    assert [c.grounding for c in recorded] == [False, True, False]
    assert [c.down for c in recorded] == [True, True, False]
    assert [c.node_id for c in recorded] == ["n0", "n1", "n0"]
    assert [p.node_id for p in events(recorder, NodePush)] == ["n0", "n1", "n2"]
    assert [p.call_id for p in events(recorder, NodePush)] == [None, 0, 2]
    assert [(p.node_id, p.reason) for p in events(recorder, NodePop)] == [("n1", "executed")]
    abstain = events(recorder, GroundAbstain)
    assert [(a.node_id, a.reason) for a in abstain] == [("n1", "not_a_valid_action")]
    fire = events(recorder, GroundFire)
    assert [(f.node_id, f.action, f.grounder) for f in fire] == [("n2", PLACE, "exact_shortcut")]
    # The synthetic DOWN/assistant pair is in the history after the last call.
    assert agent.history[-2].role == "user"
    assert agent.history[-2].content.startswith("OK.\n\nYour current task: " + PLACE)
    synthetic = json.loads(agent.history[-1].content)
    assert synthetic["subtasks"] == [PLACE]
    assert PLACE in synthetic["think"]
    assert deviations(recorder) == []


def test_call_context_and_usage_are_passed_through(tiny: Any, drive: Any) -> None:
    reply = Completion(
        text=plan(WAIT),
        usage=Usage(prompt_tokens=120, completion_tokens=9, cached_tokens=100),
        model="m-1",
        latency_s=0.25,
        retries=1,
        local_prompt_tokens=118,
        token_counter="qwen3",
        reasoning="hmm",
    )
    agent, model, recorder = make([reply])
    played = drive(agent, tiny(ACTIONS))
    assert played.acts[0].source == "llm"
    assert played.finish == Finish("root_executed_action")
    context = model.contexts[0]
    assert context is not None
    assert (context.episode_id, context.sample_index, context.call_index) == ("ep-1", 2, 0)
    assert context.prompt_kind == "init"
    (call,) = calls(recorder)
    assert call.usage.prompt_tokens == 120
    assert call.usage.cached_tokens == 100
    assert (call.model, call.latency_s, call.retries, call.reasoning) == ("m-1", 0.25, 1, "hmm")
    assert (call.local_prompt_tokens, call.token_counter) == (118, "qwen3")
    assert call.grounding  # init answered with one valid action
    assert call.parsed == {"think": "t", "subtasks": [WAIT]}
    assert [(p.node_id, p.reason) for p in events(recorder, NodePop)] == [("n0", "executed")]
    # The messages of the call are in the recorder's store, in order.
    stored = {e.hash: e for e in recorder.events if e.kind == "message"}
    assert [stored[h].content for h in call.messages] == [m.content for m in model.calls[0]]


def test_root_empty_reply_finishes(tiny: Any, drive: Any) -> None:
    agent, _, recorder = make([plan()])
    played = drive(agent, tiny(ACTIONS))
    assert played.finish == Finish("root_declared_done")
    assert played.acts == []
    assert [(p.node_id, p.reason) for p in events(recorder, NodePop)] == [("n0", "root_done")]
    # Asking again after the end gives the same answer without a model call.
    assert agent.act(played.observations[-1]) == Finish("root_declared_done")


def test_nested_fail_then_recovery(tiny: Any, drive: Any) -> None:
    agent, model, recorder = make(
        [
            plan("get bread", "place bread", think="root"),
            plan("pick up bread1"),  # one invalid item while descending: FAIL at the parent
            plan("Pick up bread1 from table1", "place bread", think="fixed"),  # C: new child
            plan(PICK),  # its DOWN call
            plan(),  # LEAF_UP at root: done (the env is not finished, the agent is)
        ],
        grounder=NoGrounder(),
    )
    played = drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    assert played.finish == Finish("root_declared_done")
    assert [a.action for a in played.acts] == [PICK]
    kinds = [c.prompt_kind for c in calls(recorder)]
    assert kinds == ["init", "down", "fail", "down", "leaf_up"]
    fail_prompt = model.calls[2][-1].content
    assert fail_prompt.startswith("The subtask you produced is not a valid action: pick up bread1")
    assert "Your current task: make a snack" in fail_prompt
    assert "Your current subtasks:\nget bread\nplace bread\n" in fail_prompt
    assert "Here is the current environment observation:" in fail_prompt
    pops = [(p.node_id, p.reason) for p in events(recorder, NodePop)]
    assert pops == [("n1", "failed_grounding"), ("n2", "executed"), ("n0", "root_done")]
    assert events(recorder, GroundAbstain) == []  # the "none" grounder is not logged


def test_root_fail_robotouille_targets_root_without_deviation(tiny: Any, drive: Any) -> None:
    agent, model, recorder = make([plan("bake bread"), plan()], grounder=NoGrounder())
    played = drive(agent, tiny(ACTIONS))
    assert played.finish == Finish("root_declared_done")
    assert [c.prompt_kind for c in calls(recorder)] == ["init", "fail"]
    assert "Your current task: make a snack" in model.calls[1][-1].content
    assert deviations(recorder) == []


def test_root_fail_alfworld_is_a_logged_deviation(tiny: Any, drive: Any) -> None:
    env = tiny(("go to desk 1", "look"), style="alfworld")
    agent, _, recorder = make([plan("find the mug"), plan()], NoGrounder(), pack="alfworld")
    played = drive(agent, env)
    assert played.finish == Finish("root_declared_done")
    assert deviations(recorder) == ["root_fail_target_root"]


def test_root_fail_finish(tiny: Any, drive: Any) -> None:
    env = tiny(("go to desk 1", "look"), style="alfworld")
    agent, _, recorder = make([plan("find the mug")], pack="alfworld", root_fail="finish")
    played = drive(agent, env)
    assert played.finish == Finish("root_failed_grounding")
    assert deviations(recorder) == ["root_fail_finish"]
    assert [(p.node_id, p.reason) for p in events(recorder, NodePop)] == [
        ("n0", "failed_grounding")
    ]


def test_alfworld_root_task_comes_from_the_observation(tiny: Any, drive: Any) -> None:
    env = tiny(("go to desk 1", "look"), style="alfworld")
    agent, model, _ = make([plan()], pack="alfworld")
    drive(agent, env, Task(id="a", env="alfworld", suite="s", goal="put a mug in desk."))
    assert model.calls[0][-1].content.endswith("Your current task: put a mug in desk")
    assert agent.tree.root.task == "put a mug in desk"


def test_json_retry_resends_the_same_prompt(tiny: Any, drive: Any) -> None:
    agent, model, recorder = make(["not json at all", f"```json\n{plan(WAIT)}\n```"])
    played = drive(agent, tiny(ACTIONS))
    assert [a.action for a in played.acts] == [WAIT]
    first, second = model.calls
    assert second[:-3] == first  # the history grew by the bad reply, the error, the prompt
    assert [m.role for m in second[-3:]] == ["assistant", "user", "user"]
    assert second[-3].content == "not json at all"
    assert second[-2].content.startswith("Your reply could not be parsed as JSON")
    assert second[-1] == first[-1]  # the same INIT prompt again
    recorded = calls(recorder)
    assert [c.prompt_kind for c in recorded] == ["init", "retry"]
    assert recorded[0].parse_error is not None
    assert recorded[0].parsed is None
    assert recorded[1].grounding  # a retried init answered with one valid action
    assert deviations(recorder) == []


@pytest.mark.parametrize(
    "hostile",
    ["[" * 5000 + "]" * 5000, '{"think": ' + "9" * 5001 + "}", "{" * 100_000],
    ids=["deep_nesting", "huge_integer", "deep_unclosed"],
)
def test_a_reply_json_rejects_in_any_way_is_answered_with_the_json_error(
    tiny: Any, drive: Any, hostile: str
) -> None:
    agent, model, recorder = make([hostile, plan(WAIT)])
    played = drive(agent, tiny(ACTIONS))
    assert [a.action for a in played.acts] == [WAIT]
    assert model.calls[1][-2].content.startswith("Your reply could not be parsed as JSON")
    assert model.calls[1][-1] == model.calls[0][-1]  # the same prompt again
    assert calls(recorder)[0].parse_error is not None


def test_schema_error_is_a_deviation_with_a_clear_message(tiny: Any, drive: Any) -> None:
    agent, model, recorder = make(['{"subtasks": ["Do nothing"]}', plan(WAIT)])
    drive(agent, tiny(ACTIONS))
    assert 'lacks the key "think"' in model.calls[1][-2].content
    assert deviations(recorder) == ["reply_schema"]


def test_json_retry_cap(tiny: Any, drive: Any) -> None:
    agent, model, recorder = make(["{", "[1]", "nope"], max_json_retries=2)
    with pytest.raises(ReplyParseError, match="max_json_retries=2"):
        drive(agent, tiny(ACTIONS))
    assert len(model.calls) == 3
    assert deviations(recorder) == ["reply_schema", "json_retry_cap"]


def test_retry_counter_is_per_prompt(tiny: Any, drive: Any) -> None:
    agent, _, _ = make(
        ["x", plan("get", "put"), "y", plan(PICK), plan()], NoGrounder(), max_json_retries=1
    )
    played = drive(agent, tiny(ACTIONS))
    assert played.finish == Finish("root_declared_done")


def test_call_cap(tiny: Any, drive: Any) -> None:
    agent, _, recorder = make(
        [plan("a", "b"), plan("c", "d"), plan("e", "f"), plan("g", "h")], max_calls=3
    )
    with pytest.raises(BudgetExceeded) as info:
        drive(agent, tiny(ACTIONS))
    assert info.value.limit == "max_calls"
    assert len(calls(recorder)) == 3
    assert deviations(recorder) == ["call_cap"]


def test_window_deletes_two_oldest_unpinned(tiny: Any, drive: Any) -> None:
    demo = [Message("user", "demo task"), Message("assistant", plan("demo"))]
    replies = [plan(WAIT, PICK)] + [plan(WAIT, WAIT) for _ in range(4)]
    agent, model, recorder = make(replies, NoGrounder(), demo=demo, ctx_len=6)
    with pytest.raises(AssertionError, match="script exhausted"):
        drive(agent, tiny(ACTIONS))
    sizes = [len(c) for c in model.calls]
    # [demo], then +2 per call; over 6 messages, two are deleted before the prompt is added,
    # so a request never holds more than ctx_len messages here.
    assert sizes == [2, 4, 6, 6, 6]
    trims = events(recorder, WindowTrim)
    assert [(t.reason, t.n_dropped, t.n_messages) for t in trims] == [("ctx_len", 2, 6)] * 3
    for request in model.calls:
        assert request[0].content.startswith("Here is a demonstration")
        assert request[1].content == model.calls[0][1].content  # INIT stays pinned
    # The first deletion removes the root's first reply and the first DOWN prompt.
    assert model.calls[3][2] == model.calls[2][4]


def test_token_budget_drops_oldest_unpinned(tiny: Any, drive: Any) -> None:
    def count(messages: Sequence[Message]) -> int:
        return 100 * len(messages)

    replies = [plan(WAIT, PICK)] + [plan(WAIT, WAIT) for _ in range(3)]
    agent, model, recorder = make(
        replies,
        NoGrounder(),
        demo=[Message("user", "demo")],
        count_tokens=count,
        max_context_tokens=700,
        max_generation_tokens=200,
    )
    with pytest.raises(AssertionError, match="script exhausted"):
        drive(agent, tiny(ACTIONS))
    assert [len(c) for c in model.calls] == [2, 4, 5, 5]
    trims = [(t.reason, t.n_dropped, t.n_messages) for t in events(recorder, WindowTrim)]
    # The fifth request is trimmed too, before the exhausted script fails it.
    assert trims == [("token_budget", 1, 5), ("token_budget", 2, 5), ("token_budget", 2, 5)]
    assert deviations(recorder) == ["token_budget_trim"] * 3
    for request in model.calls[1:]:
        assert request[0].content.startswith("Here is a demonstration")
        assert request[1] == model.calls[0][1]


def test_token_budget_too_small_for_pinned(tiny: Any, drive: Any) -> None:
    agent, _, _ = make(
        [plan(WAIT)], count_tokens=lambda m: 1000, max_context_tokens=500, max_generation_tokens=0
    )
    with pytest.raises(BudgetExceeded) as info:
        drive(agent, tiny(ACTIONS))
    assert info.value.limit == "max_tokens"


def test_default_token_estimate_is_used(tiny: Any, drive: Any) -> None:
    agent, _, _ = make([plan(WAIT)], max_context_tokens=50)
    with pytest.raises(BudgetExceeded, match="max_context_tokens=50"):
        drive(agent, tiny(ACTIONS))


def test_rule_reminder_every_ten_iterations(tiny: Any, drive: Any) -> None:
    # Each level answers with two items, so every call descends: 11 calls, 11 iterations.
    replies = [plan(f"step {i}", "later") for i in range(11)]
    agent, model, recorder = make(replies, NoGrounder())
    with pytest.raises(AssertionError, match="script exhausted"):
        drive(agent, tiny(ACTIONS))
    prompts = [c[-1].content for c in model.calls]
    reminded = [i for i, p in enumerate(prompts) if p.startswith("We have exchanged many")]
    assert reminded == [9]
    assert prompts[9].endswith(
        "Your current task: step 8\n\nGive the list of subtasks for the current task."
    )
    assert "END OF RULES.\n\nOK.\n\nYour current task: step 8" in prompts[9]
    assert [c.prompt_kind for c in calls(recorder)][9] == "down"


def test_rule_reminder_on_a_shortcut_iteration_is_lost(tiny: Any, drive: Any) -> None:
    # Iterations: 1-8 real descents, 9 a descent into a valid action, 10 its shortcut.
    replies = [plan(f"step {i}", "later") for i in range(8)]
    replies += [plan(WAIT, "later"), plan("x", "y"), plan("x", "y")]
    agent, model, _ = make(replies)
    played = drive(agent, tiny(ACTIONS), max_steps=1)
    assert played.acts[0].source == "exact_shortcut"
    with pytest.raises(AssertionError, match="script exhausted"):
        agent.act(played.observations[-1])  # leaf_up (iteration 11), then more descents
    assert len(model.calls) == 11
    assert not any(c[-1].content.startswith("We have exchanged") for c in model.calls)


def test_no_rule_reminder_in_alfworld(tiny: Any, drive: Any) -> None:
    env = tiny(("go to desk 1", "look"), style="alfworld")
    replies = [plan(f"step {i}", "later") for i in range(11)]
    agent, model, _ = make(replies, NoGrounder(), pack="alfworld")
    with pytest.raises(AssertionError, match="script exhausted"):
        drive(agent, env)
    assert not any(c[-1].content.startswith("We have exchanged") for c in model.calls)


def test_rule_reminder_can_be_disabled(tiny: Any, drive: Any) -> None:
    replies = [plan(f"step {i}", "later") for i in range(11)]
    agent, model, _ = make(replies, NoGrounder(), rule_reminder_every=0)
    with pytest.raises(AssertionError, match="script exhausted"):
        drive(agent, tiny(ACTIONS))
    assert not any(c[-1].content.startswith("We have exchanged") for c in model.calls)


class FixedGrounder:
    """Maps one subtask to one action; optional shadow flag and audit details."""

    def __init__(
        self, task: str, action: str, *, shadow: bool = False, details: dict[str, Any] | None = None
    ) -> None:
        self.task, self.action, self.shadow = task, action, shadow
        self.details = details or {}
        self.asked: list[tuple[str, tuple[str, ...]]] = []

    @property
    def name(self) -> str:
        return "rules"

    def ground(self, subtask: str, valid_actions: Sequence[str]) -> GroundDecision:
        self.asked.append((subtask, tuple(valid_actions)))
        if subtask != self.task:
            return GroundDecision(action=None, grounder="rules", reason="no_rule")
        return GroundDecision(
            action=self.action,
            grounder="rules",
            reason="fired",
            rule_id="r1",
            score=2.0,
            details=self.details,
            shadow=self.shadow,
        )


def test_rule_grounder_fires_before_the_down_call(tiny: Any, drive: Any) -> None:
    rules = FixedGrounder("pick up the bread", PICK)
    agent, model, recorder = make(
        [plan("pick up the bread", "x"), plan()], ChainGrounder([ExactGrounder(), rules])
    )
    played = drive(agent, tiny(ACTIONS, (PICK,)))
    (act,) = played.acts
    assert (act.action, act.source, act.rule_id, act.call_id) == (PICK, "rule", "r1", None)
    assert rules.asked == [("pick up the bread", ACTIONS)]
    (fire,) = events(recorder, GroundFire)
    assert (fire.grounder, fire.rule_id, fire.score) == ("rules", "r1", 2.0)
    assert len(model.calls) == 1
    assert "pick up the bread" in agent.history[-1].content  # synthetic think names the task


def test_chain_abstention_is_logged_with_reason(tiny: Any, drive: Any) -> None:
    rules = FixedGrounder("something else", PICK)
    agent, _, recorder = make(
        [plan("pick up the bread", "x"), plan(PICK), plan()],
        ChainGrounder([ExactGrounder(), rules]),
    )
    drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    (abstain,) = events(recorder, GroundAbstain)
    assert (abstain.grounder, abstain.reason) == ("rules", "no_rule")
    assert [a["grounder"] for a in abstain.details["abstained"]] == ["exact_shortcut", "rules"]


def test_synthetic_turn_off_is_a_deviation(tiny: Any, drive: Any) -> None:
    agent, _, recorder = make([plan(PLACE, "x")], synthetic_turn=False)
    played = drive(agent, tiny(ACTIONS, (PLACE,)))
    assert played.acts[0].source == "exact_shortcut"
    assert [m.role for m in agent.history] == ["user", "assistant"]  # no synthetic pair
    assert deviations(recorder) == ["no_synthetic_turn"]


def test_shadow_mode_asks_the_model_without_touching_history(tiny: Any, drive: Any) -> None:
    rules = FixedGrounder("pick up the bread", PICK, shadow=True)
    agent, model, recorder = make([plan("pick up the bread", "x"), plan(PLACE), plan()], rules)
    played = drive(agent, tiny(ACTIONS, (PICK, PLACE)))
    assert played.acts[0].action == PICK
    assert played.acts[0].source == "rule"
    recorded = calls(recorder)
    assert [c.prompt_kind for c in recorded] == ["init", "shadow", "leaf_up"]
    shadow_request = model.calls[1]
    assert shadow_request[-1].content.startswith("OK.\n\nYour current task: pick up the bread")
    (check,) = events(recorder, ShadowCheck)
    assert (check.rule_action, check.model_action, check.agree, check.call_id) == (
        PICK,
        PLACE,
        False,
        1,
    )
    # The shadow reply is not in the shared history: the next request holds the synthetic pair.
    leaf_up_request = model.calls[2]
    assert PLACE not in [m.content for m in leaf_up_request if m.role == "assistant"][-1]
    assert json.loads(leaf_up_request[-2].content)["subtasks"] == [PICK]


def test_shadow_check_follows_the_decision_not_its_audit_details(tiny: Any, drive: Any) -> None:
    # The audit details are data for the trajectory: a "shadow" entry there asks for nothing.
    rules = FixedGrounder("pick up the bread", PICK, details={"shadow": True})
    agent, _, recorder = make([plan("pick up the bread", "x"), plan()], rules)
    drive(agent, tiny(ACTIONS, (PICK,)))
    assert [c.prompt_kind for c in calls(recorder)] == ["init"]
    assert events(recorder, ShadowCheck) == []
    (fire,) = events(recorder, GroundFire)
    assert fire.details == {"shadow": True}


def test_grounder_returning_an_invalid_action_is_an_error(tiny: Any, drive: Any) -> None:
    agent, _, _ = make([plan("pick up the bread", "x")], FixedGrounder("pick up the bread", "fly"))
    with pytest.raises(HarecapError, match="not a valid action"):
        drive(agent, tiny(ACTIONS))


def test_exact_match_deviation_and_substring_option(tiny: Any, drive: Any) -> None:
    near = "Move robot1 from table2 to table1"
    far = "Move robot1 from table2 to table10"
    env_actions = (near, far, WAIT)
    agent, _, recorder = make([plan(far)])
    played = drive(agent, tiny(env_actions))
    assert played.acts[0].action == far
    assert deviations(recorder) == ["exact_action_match"]
    agent, _, recorder = make([plan(far)], action_match="first_substring")
    played = drive(agent, tiny(env_actions))
    assert played.acts[0].action == near
    assert deviations(recorder) == []


def test_act_before_reset_is_an_error() -> None:
    agent, _, _ = make([])
    with pytest.raises(HarecapError, match="reset"):
        agent.act(Observation(text="x"))


def test_reset_starts_a_fresh_episode(tiny: Any, drive: Any) -> None:
    agent, model, _ = make([plan(), plan()], demo=[Message("user", "d")])
    drive(agent, tiny(ACTIONS))
    drive(agent, tiny(ACTIONS))
    assert len(model.calls[1]) == 2
    assert agent.n_calls == 1
    assert isinstance(model.calls[1][0], Message)


def test_act_returns_act_instances(tiny: Any, drive: Any) -> None:
    agent, _, _ = make([plan(WAIT)])
    played = drive(agent, tiny(ACTIONS))
    assert all(isinstance(a, Act) for a in played.acts)
