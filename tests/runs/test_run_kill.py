"""A run killed with SIGKILL mid-way and resumed equals an uninterrupted run (real processes)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from harecap.runs.layout import RunDir

SCRIPT = r"""
import sys, threading
from pathlib import Path
from harecap.config import config_from_data
from harecap.testing import WALK_IDS, StepAgent, WalkEnv, WalkModel, walk_tasks
from harecap.runs.layout import RunDir
from harecap.runs.episode import RunHeader, episode_id
from harecap.runs.components import Components
from harecap.runs.runner import run_suite

out, block = sys.argv[1], sys.argv[2]


class BlockingModel(WalkModel):
    # Tells the parent it is inside episode `block`, then waits to be killed.
    def complete(self, messages, *, context=None):
        if context is not None and context.episode_id == block and context.call_index == 2:
            print("BLOCKED", flush=True)
            threading.Event().wait()
        return super().complete(messages, context=context)


cfg = config_from_data({
    "method": "recap", "env": {"kind": "robotouille"}, "suite": {"name": "robotouille/walk"},
    "model": {"kind": "scripted"}, "agent": {"kind": "recap", "prompt_pack": "robotouille_sync"},
    "grounder": {"kind": "exact"},
})
tasks = walk_tasks(8)
components = Components(
    tasks=tasks,
    model=BlockingModel(),
    make_env=WalkEnv,
    make_agent=lambda m, r, t, k: StepAgent(m, r, episode_id=episode_id(t.id, k), sample_index=k),
    header=RunHeader(method="recap", model="walk-model", id_syntax=WALK_IDS),
)
run_suite(cfg, RunDir(Path(out)), components=components, workers=2)
print("DONE", flush=True)
"""


def start(out: Path, block: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(out), block],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )


def finish(out: Path) -> None:
    proc = start(out, "none")
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0
    assert stdout.strip() == "DONE"


def table(run_dir: RunDir) -> list[tuple[object, ...]]:
    return sorted(
        (r.task_id, r.status, r.success, r.termination, r.steps, r.n_calls, r.total_tokens,
         r.cached_tokens, r.episode_file)
        for r in run_dir.read_results().values()
    )  # fmt: skip


@pytest.mark.slow
def test_killed_run_resumes_to_the_same_results_and_keeps_finished_episodes(
    tmp_path: Path,
) -> None:
    reference, killed = RunDir(tmp_path / "reference"), RunDir(tmp_path / "killed")
    finish(reference.root)

    proc = start(killed.root, "walk/5")
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "BLOCKED"  # inside walk/5, after one call
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL

    before = killed.read_results()
    assert 4 <= len(before) < 8  # walk/0..3 at least were finished when walk/5 started
    kept = {key: (killed.root / r.episode_file).read_bytes() for key, r in before.items()}
    partial = killed.episode_path("walk/5").read_bytes()

    finish(killed.root)

    assert table(killed) == table(reference)
    for key, content in kept.items():  # finished episodes were neither lost nor played again
        assert (killed.root / before[key].episode_file).read_bytes() == content
    assert (killed.root / "interrupted" / "walk__5.1.jsonl").read_bytes() == partial
    assert len(killed.results_path.read_text().splitlines()) == 8
