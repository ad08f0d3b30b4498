import json
from pathlib import Path

import pytest

from harecap.core import Message, Usage
from harecap.errors import TrajectoryError
from harecap.trajectory import (
    UPGRADES,
    Action,
    EpisodeEnd,
    EpisodeStart,
    JsonlRecorder,
    LLMCall,
    UsageRecord,
    episode_files,
    read_episode,
    read_episodes,
    totals,
)


def _start() -> EpisodeStart:
    return EpisodeStart(
        episode_id="e1",
        task_id="t",
        env="robotouille",
        suite="s",
        goal="g",
        max_steps=10,
        method="recap",
        model="m",
    )


def _write_episode(path: Path) -> None:
    rec = JsonlRecorder(path)
    rec.record(_start())
    msgs = [Message("user", "demo"), Message("user", "init")]
    refs = rec.message_refs(msgs)
    rec.record(
        LLMCall(
            call_id=1,
            prompt_kind="init",
            messages=refs,
            raw="{}",
            usage=UsageRecord.of(Usage(prompt_tokens=5, completion_tokens=2)),
        )
    )
    refs2 = rec.message_refs([*msgs, Message("assistant", "{}")])
    rec.record(
        LLMCall(call_id=2, prompt_kind="down", messages=refs2, raw="{}", usage=UsageRecord())
    )
    rec.record(
        Action(
            t=1, action="Do nothing", source="llm", valid_actions=["Do nothing"], observation="o"
        )
    )
    rec.record(EpisodeEnd(success=True, steps=1, termination="goal"))
    rec.close()


def test_round_trip_restores_requests_from_deduplicated_store(tmp_path: Path) -> None:
    path = tmp_path / "ep.jsonl"
    _write_episode(path)
    episode = read_episode(path)
    assert episode.finished
    assert episode.success
    calls = episode.of_kind(LLMCall)
    assert [m.content for m in episode.request(calls[1])] == ["demo", "init", "{}"]
    # each distinct message is stored once
    kinds = [json.loads(line)["kind"] for line in path.read_text().splitlines()]
    assert kinds.count("message") == 3


def test_torn_last_line_is_skipped_and_episode_is_unfinished(tmp_path: Path) -> None:
    path = tmp_path / "ep.jsonl"
    _write_episode(path)
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][:10])
    episode = read_episode(path)
    assert not episode.finished
    assert not episode.success


def test_unknown_version_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "ep.jsonl"
    path.write_text(json.dumps({**_start().model_dump(), "v": 9}) + "\n")
    with pytest.raises(TrajectoryError, match="version 9"):
        read_episode(path)


def test_corrupt_middle_line_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "ep.jsonl"
    _write_episode(path)
    lines = path.read_text().splitlines(keepends=True)
    lines.insert(1, "{not json\n")
    path.write_text("".join(lines))
    with pytest.raises(TrajectoryError, match=":2: not valid JSON"):
        read_episode(path)


def test_registered_upgrade_is_applied(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def v0_to_v1(data: dict[str, object]) -> dict[str, object]:
        out = dict(data, v=1)
        out["episode_id"] = out.pop("id")
        return out

    monkeypatch.setitem(UPGRADES, 0, v0_to_v1)
    old = _start().model_dump()
    old["v"] = 0
    old["id"] = old.pop("episode_id")
    path = tmp_path / "ep.jsonl"
    path.write_text(json.dumps(old) + "\n")
    assert read_episode(path).start.episode_id == "e1"


def test_read_episodes_expands_run_directories(tmp_path: Path) -> None:
    _write_episode(tmp_path / "run" / "episodes" / "a.jsonl")
    _write_episode(tmp_path / "run" / "episodes" / "b.jsonl")
    assert len(read_episodes([tmp_path / "run"])) == 2


def test_second_episode_start_in_one_file_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "ep.jsonl"
    _write_episode(path)
    _write_episode(path)  # appended: two episodes in one file
    with pytest.raises(TrajectoryError, match="second 'episode_start'"):
        read_episode(path)


def test_episode_files_skip_results_and_moved_aside_files(tmp_path: Path) -> None:
    run = tmp_path / "exp" / "recap"
    _write_episode(run / "episodes" / "a.jsonl")
    _write_episode(run / "interrupted" / "a.jsonl")
    (run / "results.jsonl").write_text("{}\n")
    _write_episode(tmp_path / "exp" / "harecap" / "episodes" / "b.jsonl")
    names = [p.relative_to(tmp_path).as_posix() for p in episode_files([tmp_path / "exp"])]
    assert names == ["exp/harecap/episodes/b.jsonl", "exp/recap/episodes/a.jsonl"]


def test_totals_add_up_calls_usage_and_action_sources() -> None:
    call = LLMCall(
        call_id=1,
        prompt_kind="down",
        messages=[],
        raw="",
        grounding=True,
        usage=UsageRecord(prompt_tokens=10, completion_tokens=2, cached_tokens=4),
    )
    plain = LLMCall(
        call_id=2,
        prompt_kind="leaf_up",
        messages=[],
        raw="",
        usage=UsageRecord(prompt_tokens=5, completion_tokens=1),
    )
    rule = Action(t=1, action="a", source="rule", valid_actions=["a"], observation="")
    out = totals([call, plain, rule])
    assert (out.n_calls, out.n_grounding_calls, out.n_rule_fires) == (2, 1, 1)
    assert out.usage.total_tokens == 18
    assert out.usage.cached_tokens == 4
    assert out.calls_reporting_cache == 1


def test_the_episode_counters_are_declared_once_and_written_in_place() -> None:
    from harecap.runs.results import EpisodeResult
    from harecap.trajectory import EpisodeCounts, Totals

    counters = list(EpisodeCounts.model_fields)
    assert counters == ["n_calls", "n_failed_calls", "n_grounding_calls", "n_rule_fires",
                        "n_shortcuts", "n_plan_reflexes"]  # fmt: skip
    for holder in (EpisodeEnd, EpisodeResult, Totals):
        assert issubclass(holder, EpisodeCounts)
    end = EpisodeEnd(success=True, steps=3, termination="goal", n_calls=4, n_plan_reflexes=1)
    keys = list(json.loads(end.model_dump_json()))
    assert keys[keys.index("termination") + 1 : keys.index("usage")] == counters
    row = EpisodeResult.of(_start(), end, episode_file="e.jsonl")
    assert row.counts() == end.counts() == {**dict.fromkeys(counters, 0), "n_calls": 4,
                                            "n_plan_reflexes": 1}  # fmt: skip
    keys = list(json.loads(row.model_dump_json()))
    assert keys[keys.index("steps") + 1 : keys.index("prompt_tokens")] == counters
