"""A benchmark added from outside harecap: the boxworld package of tests/plugin_env.

The package is installed for the test only, as an installer would: its files and a
``.dist-info`` holding the entry points its ``pyproject.toml`` declares, in a temporary folder on
the ``PYTHONPATH`` of real ``harecap`` processes. ReCAP plays it against a served model, a rule
library is learned from that run, and HaReCAP replays it with a rule firing.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest

import harecap
from harecap.core import Completion, Message, Usage
from harecap.llm.testserver import OpenAICompatServer
from harecap.trajectory import Action, read_episodes

PLUGIN = Path(__file__).parent / "plugin_env"
CONFIG = PLUGIN / "recap-boxworld.yaml"
SRC = Path(harecap.__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def install(site: Path) -> None:
    """Put the plugin's package and its entry points (from its pyproject.toml) in ``site``."""
    project = tomllib.loads((PLUGIN / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    shutil.copytree(PLUGIN / "src" / "harecap_boxworld", site / "harecap_boxworld")
    info = site / f"harecap_boxworld-{project['version']}.dist-info"
    info.mkdir()
    metadata = f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n"
    (info / "METADATA").write_text(metadata, encoding="utf-8")
    groups = project["entry-points"]
    lines = [f"[{g}]\n" + "".join(f"{k} = {v}\n" for k, v in groups[g].items()) for g in groups]
    (info / "entry_points.txt").write_text("\n".join(lines), encoding="utf-8")


@pytest.fixture
def harecap_with_plugin(tmp_path: Path) -> Any:
    """``run(*args)``: the ``harecap`` command in a process that has the plugin installed."""
    site = tmp_path / "site"
    site.mkdir()
    install(site)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(SRC)])}
    env.update(HARECAP_NO_KEY="", XDG_CACHE_HOME=str(tmp_path / "cache"), COLUMNS="200")

    def run(*args: str | Path) -> subprocess.CompletedProcess[str]:
        argv = [sys.executable, "-c", "from harecap.cli import main; main()", *map(str, args)]
        return subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120)

    return run


def boxworld_policy(messages: list[Message], body: dict[str, Any]) -> Completion:
    """A model that knows boxworld: get the key (one DOWN step), then open the box."""
    del body
    asked = re.findall(r"Your current task: (.+)", messages[-1].content)
    if not asked:  # the server check before the run
        return Completion(text="ok", usage=Usage(prompt_tokens=1, completion_tokens=1), model="bw")
    task = asked[-1].strip()
    seen = next(m.content for m in reversed(messages) if "Valid Actions:" in m.content)
    valid = seen.split("Valid Actions:\n")[-1].split("\n\n")[0].splitlines()
    take = [a for a in valid if a.startswith("take ")]
    opening = [a for a in valid if a.startswith("open ")]
    if task.startswith("get "):
        subtasks = take[:1]
    elif take:
        key = take[0].split()[1]
        subtasks = [f"get {key}", f"{task} with {key}"]
    else:
        subtasks = opening[:1]
    reply = json.dumps({"think": f"Next for {task}.", "subtasks": subtasks})
    return Completion(text=reply, usage=Usage(prompt_tokens=10, completion_tokens=5), model="bw")


def test_a_plugin_env_is_played_by_recap_and_by_harecap_with_a_learned_rule(
    tmp_path: Path, harecap_with_plugin: Any
) -> None:
    recap, harecap_run, library = tmp_path / "recap", tmp_path / "harecap", tmp_path / "lib.json"
    with OpenAICompatServer(responder=boxworld_policy, model="bw") as server:
        url = ["--base-url", server.base_url, "-q"]
        done = harecap_with_plugin("run", CONFIG, "-o", recap, *url)
        assert done.returncode == 0, done.stderr
        episodes = read_episodes([recap])
        assert sorted(e.start.task_id for e in episodes) == ["all/box1", "all/box2", "all/box3"]
        assert all(e.success for e in episodes)
        assert {e.start.env for e in episodes} == {"boxworld"}

        learned = harecap_with_plugin("rules", "learn", recap, "-o", library)
        assert learned.returncode == 0, learned.stderr
        done = harecap_with_plugin(
            "run", CONFIG, "-o", harecap_run, *url,
            "--set", "grounder.kind=exact+rules", "--set", f"grounder.library={library}",
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
    replayed = read_episodes([harecap_run])
    assert all(e.success for e in replayed)
    fired = [a for e in replayed for a in e.of_kind(Action) if a.source == "rule"]
    assert {(a.node_task, a.action) for a in fired} == {
        ("get key1", "take key1 from shelf2"),
        ("get key2", "take key2 from shelf3"),
        ("get key3", "take key3 from shelf1"),
    }


def test_a_plugin_grounder_and_a_plugin_agent_play_the_plugin_env(
    tmp_path: Path, harecap_with_plugin: Any
) -> None:
    grounded, walked = tmp_path / "grounded", tmp_path / "walked"
    with OpenAICompatServer(responder=boxworld_policy, model="bw") as server:
        url = ["--base-url", server.base_url, "-q", "--limit", "1"]
        done = harecap_with_plugin(
            "run", CONFIG, "-o", grounded, *url,
            "--set", "grounder.kind=shelf", "--set", "env.shelves=4",
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        done = harecap_with_plugin("run", CONFIG, "-o", walked, *url, "--set", "agent.kind=walker")
        assert done.returncode == 0, done.stderr
    (episode,) = read_episodes([grounded])
    assert episode.success
    assert episode.start.method == "recap"
    assert "shelf1, shelf2, shelf3, shelf4." in episode.of_kind(Action)[0].observation
    fired = [(a.node_task, a.action) for a in episode.of_kind(Action) if a.source == "rule"]
    assert fired == [("get key1", "take key1 from shelf2")]
    (episode,) = read_episodes([walked])
    assert episode.success
    assert episode.start.method == "walker"
    assert [(a.action, a.source) for a in episode.of_kind(Action)] == [
        ("take key1 from shelf2", "agent"),
        ("open box1 with key1", "agent"),
    ]


def test_plugin_kinds_are_listed_and_the_sim_refuses_an_env_it_does_not_know(
    tmp_path: Path, harecap_with_plugin: Any
) -> None:
    unknown = harecap_with_plugin("run", CONFIG, "--set", "env.kind=lego", "-o", tmp_path / "a")
    assert unknown.returncode == 2
    assert "unknown env 'lego'; known: robotouille, alfworld, boxworld" in unknown.stderr
    sim = harecap_with_plugin("run", CONFIG, "--model", "sim", "-o", tmp_path / "b")
    assert sim.returncode == 2
    assert "does not know env.kind 'boxworld'" in " ".join(sim.stderr.split())
    typo = harecap_with_plugin("run", CONFIG, "--set", "env.shelvez=4", "-o", tmp_path / "c")
    assert typo.returncode == 2
    assert "did you mean env.shelves?" in " ".join(typo.stderr.split())
    assert "Traceback" not in unknown.stderr + sim.stderr + typo.stderr
