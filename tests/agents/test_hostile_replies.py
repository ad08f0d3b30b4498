"""Hostile model replies through every agent: the episode goes on or ends with a named reason.

A reply is whatever a server sends: any text, JSON that ``json.loads`` rejects in odd ways
(nesting too deep, integers past Python's digit limit), valid JSON of the wrong shape, plans
whose subtasks carry control characters or markup. No reply may raise out of an agent except
the errors the runner turns into a named termination (``parse_error``, ``invalid_action``,
``max_calls``).
"""

from __future__ import annotations

import json
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harecap.agents import AgentConfig, CotConfig, ReactConfig, RecapConfig, make_agent
from harecap.core import Finish, Task
from harecap.errors import BudgetExceeded, InvalidActionError, ReplyParseError
from harecap.llm import ScriptedModel
from harecap.rules.exact import ExactGrounder
from harecap.trajectory import Recorder, to_line
from tests.agents.conftest import TinyEnv

ACTIONS = ("Pick up bread1 from table1 using robot1", "Do nothing", "go to desk 1")
NAMED = (BudgetExceeded, InvalidActionError, ReplyParseError)
"""What the runner records as parse_error, invalid_action or a cap: an ending with a name."""

LARGE = {
    "<deep list>": "[" * 5000 + "]" * 5000,
    "<huge int>": '{"think": ' + "9" * 5001 + ', "subtasks": []}',
    "<deep unclosed>": "{" * 100_000,
    "<deep subtask>": '{"think": "t", "subtasks": [' + "[" * 3000 + "]" * 3000 + "]}",
    "<long action>": "Action: " + "x" * 20_000,
}
"""Replies too large to show in a failure report: drawn by name, expanded in the test."""
HOSTILE = st.sampled_from([
    *LARGE,
    '{"think": "\\u0000\\u001b[31m", "subtasks": ["\\u001b]0;title\\u0007Do nothing"]}',
    '{"think": "<script>alert(1)</script>", "subtasks": ["<img src=x onerror=alert(1)>"]}',
    '{"think": null, "subtasks": {"a": 1}}',
    "\x00\x01\x02\ud7ff",
    "",
])  # fmt: skip
JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=30),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                max_size=4),
    max_leaves=12,
)  # fmt: skip
PLAN = st.builds(
    lambda think, subtasks: json.dumps({"think": think, "subtasks": subtasks}),
    st.text(max_size=40),
    st.lists(st.text(max_size=60) | st.sampled_from(ACTIONS), max_size=4),
)
REPLY = st.one_of(HOSTILE, st.text(max_size=200), JSON.map(json.dumps), PLAN)

AGENTS: dict[str, AgentConfig] = {
    "recap_robotouille": RecapConfig(prompt_pack="robotouille_sync", max_calls=12),
    "recap_alfworld": RecapConfig(prompt_pack="alfworld", max_calls=12),
    "react": ReactConfig(prompt_pack="alfworld", max_calls=12),
    "cot": CotConfig(prompt_pack="robotouille_sync", max_calls=12),
}


REPLIES = st.lists(REPLY, min_size=12, max_size=12)


@pytest.mark.parametrize("name", list(AGENTS))
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(replies=REPLIES)
def test_no_reply_raises_out_of_an_agent(name: str, replies: list[str]) -> None:
    agent_case(name, replies)


def agent_case(name: str, replies: list[str]) -> None:
    """Play twelve ``replies`` with agent ``name`` on a tiny env; asserts the invariant."""
    config = AGENTS[name]
    style = "alfworld" if getattr(config, "prompt_pack", "") == "alfworld" else "robotouille"
    env = TinyEnv(ACTIONS, ("Do nothing",), style=style)  # type: ignore[arg-type]
    task = Task(id="tiny/0", env="alfworld" if style == "alfworld" else "robotouille",
                suite="tiny", goal="make a snack")  # fmt: skip
    recorder = Recorder()
    script = [LARGE.get(reply, reply) for reply in replies]
    agent = make_agent(config, ScriptedModel(script), ExactGrounder(), recorder=recorder, demo=None)
    observation = env.reset(task).observation
    ended: Any = None
    try:
        agent.reset(task, observation)
        for _ in range(12):
            decision = agent.act(observation)
            if isinstance(decision, Finish):
                ended = decision
                break
            assert decision.action in ACTIONS  # only a valid action reaches the env
            observation = env.step(decision.action).observation
    except NAMED as e:
        ended = e
    except AssertionError as e:
        if "ScriptedModel" not in str(e) and "script" not in str(e):
            raise
        ended = e  # the twelve scripted replies ran out: not a crash
    for event in recorder.events:  # every event is writable as one JSON line
        line = to_line(event)
        assert line.endswith("\n")
        assert "\n" not in line[:-1]
    del ended
