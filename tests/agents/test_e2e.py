"""ReCAP end to end: real envs, the OpenAI-compatible client and a local test server.

The server replays a script derived from an expert plan; the runner plays the episode and writes
the trajectory file, which is then read back and checked, together with the requests the
server received (the message layout of the spec's section 2).
"""

from __future__ import annotations

import json
from collections import deque
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

from harecap.agents import EpisodeParts, RecapAgent, RecapConfig
from harecap.agents.config import PackName
from harecap.core import Message, Task, TextEnv
from harecap.demos import load_demo
from harecap.llm import ModelConfig, OpenAICompatModel, get_counter
from harecap.llm.testserver import OpenAICompatServer, Step
from harecap.rules.exact import ExactGrounder, NoGrounder
from harecap.runs.episode import RunHeader, run_episode
from harecap.trajectory import Action, Episode, JsonlRecorder, LLMCall, read_episode


def plan(*subtasks: str, think: str = "step") -> Step:
    return Step(
        content=json.dumps({"think": think, "subtasks": list(subtasks)}), count_with="qwen3"
    )


@pytest.fixture
def server_for() -> Iterator[list[OpenAICompatServer]]:
    servers: list[OpenAICompatServer] = []
    yield servers
    for server in servers:
        server.close()


def play(
    tmp_path: Path,
    servers: list[OpenAICompatServer],
    script: Sequence[Step],
    env: TextEnv,
    task: Task,
    *,
    pack: PackName,
    exact: bool,
) -> tuple[Episode, OpenAICompatServer]:
    server = OpenAICompatServer(script).start()
    servers.append(server)
    model = OpenAICompatModel(
        ModelConfig(
            base_url=server.base_url,
            model="test-model",
            api_key_env="HARECAP_TEST_API_KEY",
            tokenizer="qwen3",
        )
    )
    path = tmp_path / "episode.jsonl"
    recorder = JsonlRecorder(path)
    try:
        agent = RecapAgent(
            RecapConfig(prompt_pack=pack),
            EpisodeParts(
                model=model,
                grounder=ExactGrounder() if exact else NoGrounder(),
                recorder=recorder,
                demo=load_demo(pack, str(task.meta.get("task_type", ""))),
                count_tokens=get_counter("qwen3").count_prompt,
                episode_id=task.id,
            ),
        )
        run_episode(
            env, agent, task, recorder=recorder, header=RunHeader(method="recap", model="m")
        )
    finally:
        recorder.close()
        model.close()
    return read_episode(path), server


def check_calls(episode: Episode, server: OpenAICompatServer) -> list[LLMCall]:
    calls = episode.of_kind(LLMCall)
    assert len(calls) == len(server.requests)
    for call, request in zip(calls, server.requests, strict=True):
        assert call.usage_source == "server"
        assert call.usage.prompt_tokens > 0
        assert call.usage.completion_tokens > 0
        assert call.local_prompt_tokens == call.usage.prompt_tokens  # same tokenizer both sides
        sent = [Message(m["role"], m["content"]) for m in request.body["messages"]]
        assert episode.request(call) == sent
        assert [m.role for m in sent[:2]] == ["user", "user"]
        assert all(m.role != "system" for m in sent)
        assert sent[0].content.endswith("END OF DEMONSTRATION.") or sent[0].content.endswith(
            "END OF EXAMPLE."
        )
    return calls


def bfs_plan(task_name: str, seed: int, data: Path) -> list[str]:
    """A shortest plan on the pure Robotouille engine."""
    from harecap.envs.robotouille import apply, is_goal, load_instance, valid_actions

    start = load_instance(task_name, seed, data).state
    queue = deque([(start, list[str]())])
    seen = {start}
    while queue:
        state, path = queue.popleft()
        if is_goal(state):
            return path
        for action in valid_actions(state):
            following = apply(state, action)
            if following not in seen:
                seen.add(following)
                queue.append((following, [*path, action]))
    raise AssertionError(f"{task_name}/{seed} has no plan")


@pytest.mark.slow
def test_recap_solves_a_robotouille_instance(
    tmp_path: Path, server_for: list[OpenAICompatServer], robotouille_data: Path
) -> None:
    from harecap.envs.robotouille import RobotouilleEnv, load_suite

    task = next(
        t
        for t in load_suite("robotouille/synchronous", robotouille_data)
        if t.id == "synchronous/0_cheese_sandwich/42"
    )
    p = bfs_plan("synchronous/0_cheese_sandwich", 42, robotouille_data)
    assert len(p) >= 5
    first, second = p[1:3], p[3:]
    script = [
        plan("put the cheese on the bread", "finish the sandwich", think="root"),
        plan("get the cheese", *first),  # DOWN: an NL head, then exact actions
        plan(p[0]),  # DOWN "get the cheese": a strict grounding call
        *[plan(*first[i:]) for i in range(len(first))],  # LEAF_UPs: shortcuts run the rest
        plan(),  # LEAF_JUDGE_DONE: the first part is complete
        plan("finish the sandwich"),  # NONLEAF_UP at the root: descend
        plan(*second),  # DOWN: all exact actions
        *[plan(*second[i:]) for i in range(1, len(second))],
    ]
    env = RobotouilleEnv(robotouille_data, goal_line=False)
    episode, server = play(
        tmp_path, server_for, script, env, task, pack="robotouille_sync", exact=True
    )
    assert episode.end is not None
    assert episode.end.success
    assert episode.end.termination == "goal"
    actions = episode.of_kind(Action)
    assert [a.action for a in actions] == p
    assert [a.source for a in actions] == ["llm"] + ["exact_shortcut"] * (len(p) - 1)
    assert [a.node_task for a in actions][:2] == ["get the cheese", p[1]]
    calls = check_calls(episode, server)
    assert len(calls) == len(script)
    assert sum(c.grounding for c in calls) == 1
    assert episode.end.n_calls == len(script)
    assert episode.end.usage.prompt_tokens == sum(c.usage.prompt_tokens for c in calls)
    init = server.requests[0].body["messages"][1]["content"]
    assert "Here is the current environment observation:\n" in init
    assert "Your current task: Prepare a cheese sandwich on a table" in init


@pytest.mark.slow
@pytest.mark.alfworld
def test_recap_solves_an_alfworld_game(
    tmp_path: Path, server_for: list[OpenAICompatServer], alfworld_data: Path
) -> None:
    from harecap.envs.alfworld import AlfworldEnv, load_suite, walkthrough

    tasks = load_suite("alfworld/eval_out_of_distribution", alfworld_data)
    task = next(t for t in tasks if t.meta.get("task_type") == "look_at_obj_in_light")
    commands = walkthrough(task, alfworld_data)
    assert len(commands) >= 2
    script = [plan(*commands, think="root")]
    for i, command in enumerate(commands):
        script.append(plan(command))  # DOWN: the child is the exact command; no shortcut here
        if i + 1 < len(commands):
            script.append(plan(*commands[i + 1 :]))  # LEAF_UP at the root
    env = AlfworldEnv(alfworld_data)
    try:
        episode, server = play(
            tmp_path, server_for, script, env, task, pack="alfworld", exact=False
        )
    finally:
        env.close()
    assert episode.end is not None
    assert episode.end.success
    actions = episode.of_kind(Action)
    assert [a.action for a in actions] == commands
    assert {a.source for a in actions} == {"llm"}
    calls = check_calls(episode, server)
    assert len(calls) == len(script)
    kinds = [c.prompt_kind for c in calls]
    assert kinds == ["init"] + ["down", "leaf_up"] * (len(commands) - 1) + ["down"]
    assert sum(c.grounding for c in calls) == len(commands)
    init = server.requests[0].body["messages"][1]["content"]
    assert "\n\nValid Actions:\n" in init
    assert init.rstrip().endswith("Your current task: " + task.goal.removesuffix("."))
