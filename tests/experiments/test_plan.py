"""Experiment plans: the presets, the dry run, one-line errors, a folder's report of every stage."""

from __future__ import annotations

from pathlib import Path

import pytest

from harecap.experiments.plan import load_plan
from tests.conftest import HarecapCommand

PLANS = Path(__file__).resolve().parents[2] / "configs" / "experiments"

EXPECTED = {
    "default.yaml": [
        "recap", "harecap-s1", "harecap-s2", "harecap-s4",
        "harecap-s2-heldout-1", "harecap-s2-heldout-2",
    ],
    "away.yaml": [
        "recap", "harecap-s2-plans", "harecap-s2-heldout-1-plans", "harecap-s2-heldout-2-plans",
        "recap-seeds", "harecap-s2-seeds-plans",
    ],
    "paper.yaml": [
        f"{suite}/{stage}"
        for suite in ("robotouille-sync", "robotouille-async", "alfworld")
        for stage in ("recap", "harecap-s1", "harecap-s2", "harecap-s4")
    ],
}  # fmt: skip
"""The stage folders today's ``harecap experiment`` flags make for each preset's design."""


@pytest.fixture
def data(robotouille_data: Path, alfworld_data: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARECAP_DATA_DIR", str(robotouille_data))
    monkeypatch.setenv("ALFWORLD_DATA", str(alfworld_data))


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_preset_loads_and_its_dry_run_lists_the_stage_folders(
    name: str, data: None, harecap: HarecapCommand, tmp_path: Path
) -> None:
    plan, _ = load_plan(PLANS / name)
    assert plan.named_baselines()
    out = tmp_path / "exp"
    done = harecap("experiment", PLANS / name, "--model", "sim", "--limit", "2", "--dry-run",
                   "-o", out)  # fmt: skip
    assert done.code == 0, done.err
    played = [line.split()[1] for line in done.out.splitlines() if line.startswith("play ")]
    assert played == [str(out / stage) for stage in EXPECTED[name]]
    assert all(line.endswith(" episodes") for line in done.out.splitlines()[:-1] if "play" in line)
    assert not out.exists()  # nothing played


def test_a_dry_run_counts_each_stage_s_episodes(
    data: None, harecap: HarecapCommand, tmp_path: Path
) -> None:
    done = harecap("experiment", PLANS / "default.yaml", "--model", "sim", "--dry-run",
                   "--tasks", "synchronous/0_*", "--limit", "3", "-o", tmp_path)  # fmt: skip
    counts = {line.split()[1].rsplit("/", 1)[1]: line.split()[-2] for line in
              done.out.splitlines() if line.startswith("play ")}  # fmt: skip
    assert counts["recap"] == counts["harecap-s1"] == "3"
    assert (counts["harecap-s2-heldout-1"], counts["harecap-s2-heldout-2"]) == ("2", "1")
    assert done.out.splitlines()[-1].endswith("(15 episodes in the plan's stages)")


def test_a_dry_run_names_the_pooled_runs_a_library_learns_from(
    data: None, harecap: HarecapCommand, tmp_path: Path
) -> None:
    done = harecap("experiment", PLANS / "paper.yaml", "--model", "sim", "--dry-run",
                   "--limit", "2", "-o", tmp_path)  # fmt: skip
    assert done.code == 0, done.err
    learned = {line.split()[1]: line.split(" from ")[1] for line in done.out.splitlines()
               if line.startswith("learn ")}  # fmt: skip
    sync, async_ = tmp_path / "robotouille-sync", tmp_path / "robotouille-async"
    both = f"{sync / 'recap'} + {async_ / 'recap'}"
    assert learned[str(sync / "rules" / "all.json")] == both
    assert learned[str(async_ / "rules" / "all.json")] == f"{async_ / 'recap'} + {sync / 'recap'}"
    assert learned[str(tmp_path / "alfworld" / "rules" / "all.json")] == str(
        tmp_path / "alfworld" / "recap"
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("baseline: x.yaml\nlibraries: [{source: seedz}]\n",
         "libraries[0].source: Input should be"),
        ("baseline: x.yaml\nlibraries: [{source: seeds, sise: 4}]\n",
         "libraries[0].sise: Extra inputs are not permitted; did you mean libraries[0].size?"),
        ("baseline: x.yaml\ngrounder: {supports: [0]}\n", "support thresholds must be >= 1"),
        ("libraries: []\n", "give baseline (one run config) or baselines"),
        ("baseline: x.yaml\nlibraries: [{source: seeds}, {source: seeds}]\n", "listed twice"),
        ("baseline: x.yaml\ncalibration: {max_error: 0.1, library: nope}\n",
         "calibration.library 'nope' is none of the plan's libraries"),
        ("- just a list\n", "an experiment plan is a mapping of fields"),
        ("baseline: [unclosed\n", "not valid YAML"),
    ],
)  # fmt: skip
def test_a_bad_plan_is_one_line_naming_the_field(
    text: str, message: str, harecap: HarecapCommand, tmp_path: Path
) -> None:
    plan = tmp_path / "plan.yaml"
    plan.write_text(text, encoding="utf-8")
    done = harecap("experiment", plan, "--dry-run", "-o", tmp_path / "exp")
    assert done.code == 2
    assert message in done.err_line
    assert len(done.err.strip().splitlines()) == 1


def test_paths_in_a_plan_are_beside_it_and_set_paths_beside_the_caller(tmp_path: Path) -> None:
    plan = tmp_path / "plans" / "p.yaml"
    plan.parent.mkdir()
    plan.write_text("baseline: ../configs/b.yaml\n", encoding="utf-8")
    loaded, runs = load_plan(plan, ["baseline.suite.limit=2", "grounder.supports=[2]"])
    assert loaded.baseline == tmp_path / "configs" / "b.yaml"
    assert (loaded.grounder.supports, runs) == ((2,), ["suite.limit=2"])
    moved, _ = load_plan(plan, ["baseline=other.yaml"])
    assert moved.baseline == Path("other.yaml")


TINY = (
    "baseline:\n"
    "  env: {kind: robotouille}\n"
    "  suite: {name: robotouille/tiny, seeds: [42, 84]}\n"
    "  model: {kind: sim, profile: default, seed: 0}\n"
    "  agent: {kind: recap, prompt_pack: robotouille_sync}\n"
    "  grounder: {kind: exact}\n"
)


@pytest.mark.slow
def test_a_second_plan_into_the_same_folder_keeps_every_stage_in_the_report(
    harecap: HarecapCommand, tmp_path: Path
) -> None:
    first, second, out = tmp_path / "first.yaml", tmp_path / "second.yaml", tmp_path / "exp"
    first.write_text(TINY + "grounder: {supports: [1]}\n", encoding="utf-8")
    second.write_text(TINY + "libraries: [{source: in_sample}]\ngrounder: {supports: [2]}\n",
                      encoding="utf-8")  # fmt: skip
    for plan in (first, second):
        done = harecap("experiment", plan, "--limit", "4", "-q", "-o", out)
        assert done.code == 0, done.err
    report = (out / "report" / "report.md").read_text(encoding="utf-8")
    libraries = (out / "report" / "libraries.md").read_text(encoding="utf-8")
    for label in ("| harecap s=1 |", "| harecap s=2 |", "| harecap s=2 held-out |"):
        assert label in report, label
        assert label in libraries, label
    assert "| fold1 |" in report  # the library table lists the held-out folds' libraries too


def test_shadow_checks_and_a_given_library_get_stages_of_their_own(tmp_path: Path) -> None:
    from harecap.experiments.experiment import plan_steps
    from harecap.experiments.plan import Design, GrounderSettings, Library
    from harecap.experiments.stages import Play
    from tests.experiments.test_run_experiment import BASE, Builder

    given = tmp_path / "mine.json"
    design = Design(
        libraries=(Library(source="in_sample"), Library(source="file", path=given)),
        grounder=GrounderSettings(supports=(2,), shadow_rate=0.25),
    )
    plays = [s for s in plan_steps(BASE, tmp_path, design, build=Builder()) if isinstance(s, Play)]
    assert [(p.name, p.label) for p in plays] == [
        ("recap", "recap"),
        ("harecap-s2-shadow", "harecap s=2 +shadow"),
        ("harecap-s2-mine-shadow", "harecap s=2 mine-library +shadow"),
    ]
    assert [p.config.grounder.shadow_rate for p in plays] == [0.0, 0.25, 0.25]
    assert plays[2].config.grounder.library == given
