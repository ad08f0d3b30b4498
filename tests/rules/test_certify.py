"""Certified reflexes: the Clopper-Pearson bound, calibration counts, the certified grounder."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harecap.core import IdSyntax
from harecap.errors import ConfigError
from harecap.rules import LibrarySettings, Rule, RuleGrounder, RuleLibrary, load_library
from harecap.rules.calibrate import calibrate, risk_coverage
from harecap.rules.certify import (
    binomial_cdf,
    certified,
    clopper_pearson_upper,
    error_bounds,
    pool_key,
)
from harecap.rules.settings import Certification, GroundingSettings
from harecap.trajectory import read_episodes
from tests.rules.conftest import WriteEpisode

RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
PICK = "pick up bread# from table# using robot#"
VALID = ["Pick up bread1 from table2 using robot1", "Move robot1 from table2 to table1"]

counts = st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n)))
levels = st.floats(0.5, 0.999)


@settings(deadline=None)
@given(counts, levels)
def test_bound_solves_the_binomial_tail_equation(kn: tuple[int, int], confidence: float) -> None:
    k, n = kn
    bound = clopper_pearson_upper(k, n, confidence)
    assert k / n <= bound <= 1.0
    if k < n:
        assert binomial_cdf(k, n, bound) == pytest.approx(1 - confidence, abs=1e-7)


@settings(deadline=None)
@given(counts, levels)
def test_bound_grows_with_disagreements_and_confidence_and_shrinks_with_checks(
    kn: tuple[int, int], confidence: float
) -> None:
    k, n = kn
    bound = clopper_pearson_upper(k, n, confidence)
    if k < n:
        assert clopper_pearson_upper(k + 1, n, confidence) >= bound
    assert clopper_pearson_upper(k, n + 1, confidence) <= bound + 1e-12
    assert clopper_pearson_upper(k, n, min(0.9999, confidence + 0.0005)) >= bound - 1e-12


def test_bound_known_values() -> None:
    # Zero failures: the closed form 1 - alpha^(1/n); one in 100 at 95 %: 4.66 % (tables).
    assert clopper_pearson_upper(0, 10, 0.95) == pytest.approx(1 - 0.05**0.1)
    assert clopper_pearson_upper(1, 100, 0.95) == pytest.approx(0.0466, abs=1e-4)
    assert clopper_pearson_upper(0, 0) == 1.0
    # n = 299 checks without a disagreement are needed for a 1 % bound at 95 %.
    assert not certified(298, 298, max_error=0.01, confidence=0.95)
    assert certified(299, 299, max_error=0.01, confidence=0.95)
    assert math.isclose(binomial_cdf(2, 2, 0.3), 1.0)
    with pytest.raises(ValueError, match="confidence"):
        clopper_pearson_upper(0, 5, 1.0)
    with pytest.raises(ValueError, match="disagree"):
        clopper_pearson_upper(6, 5)


def test_binomial_cdf_at_the_edges() -> None:
    # P(X <= k) for X ~ Binomial(n, p): nothing below 0, everything at n or more, and the
    # degenerate p = 0 and p = 1 (where the log-space sum cannot be taken).
    assert binomial_cdf(-1, 5, 0.3) == 0.0
    assert binomial_cdf(5, 5, 0.3) == 1.0
    assert binomial_cdf(7, 5, 0.3) == 1.0
    assert binomial_cdf(5, 5, 1.0) == 1.0
    assert binomial_cdf(0, 5, 0.0) == 1.0
    assert binomial_cdf(4, 5, 1.0) == 0.0
    # the log-space sum rounds to just above 1 here: a probability stays at most 1
    assert binomial_cdf(9, 10, 0.01) == 1.0


def test_a_confidence_of_zero_is_refused() -> None:
    with pytest.raises(ValueError, match="confidence"):
        clopper_pearson_upper(0, 5, 0.0)


def test_the_confidence_level_is_used() -> None:
    # 299 agreeing checks give a 1 % bound at 95 % but not at 99 % (that needs 459).
    assert certified(299, 299, max_error=0.01, confidence=0.95)
    assert not certified(299, 299, max_error=0.01, confidence=0.99)
    assert certified(459, 459, max_error=0.01, confidence=0.99)
    library = _library(299, 299)
    for confidence, fires in ((0.95, True), (0.99, False)):
        settings = GroundingSettings(certify=Certification(max_error=0.01, confidence=confidence))
        decision = RuleGrounder(library, RT, settings).ground("pick up bread1", VALID)
        assert decision.fired == fires
        assert decision.details["error_bound"] == pytest.approx(
            clopper_pearson_upper(0, 299, confidence)
        )


def test_error_bounds_are_per_rule_by_default() -> None:
    rules = list(_pair(200, 150))
    by_rule = error_bounds(rules, confidence=0.95)
    assert by_rule == error_bounds(rules, confidence=0.95, pool="rule")
    assert sorted(by_rule.values()) == pytest.approx([1 - 0.05 ** (1 / 200), 1 - 0.05 ** (1 / 150)])
    with pytest.raises(
        ValueError, match="unknown certify pool 'task'; choose rule, action_key, library"
    ):
        pool_key(rules[0], "task")  # type: ignore[arg-type]


def _library(checks: int, agree: int) -> RuleLibrary:
    rule = Rule(task_key="pick up bread#", action_key=PICK, support=3, checks=checks, agree=agree)
    return RuleLibrary([rule], settings=LibrarySettings(env="robotouille", id_pattern=RT.pattern))


def test_certified_grounder_fires_only_rules_with_a_small_bound() -> None:
    plain = RuleGrounder(_library(0, 0), RT)
    assert plain.ground("pick up bread1", VALID).fired  # without certify: the paper's grounder
    strict = RuleGrounder(
        _library(0, 0),
        RT,
        GroundingSettings(certify=Certification(max_error=0.05, confidence=0.95)),
    )
    decision = strict.ground("pick up bread1", VALID)
    assert decision.reason == "uncertified"
    assert decision.details["error_bound"] == 1.0
    sure = RuleGrounder(
        _library(100, 100),
        RT,
        GroundingSettings(certify=Certification(max_error=0.05, confidence=0.95)),
    )
    assert sure.ground("pick up bread1", VALID).action == VALID[0]
    shaky = RuleGrounder(
        _library(100, 97),
        RT,
        GroundingSettings(certify=Certification(max_error=0.05, confidence=0.95)),
    )
    assert shaky.ground("pick up bread1", VALID).reason == "uncertified"
    with pytest.raises(ConfigError, match="certify"):
        RuleGrounder(
            _library(0, 0),
            RT,
            GroundingSettings(certify=Certification(max_error=0.01, confidence=1.0)),
        )


def test_a_bound_of_exactly_max_error_is_certified() -> None:
    # "At most max_error": a rule whose bound equals it fires, one just above does not.
    bound = clopper_pearson_upper(3, 100, 0.95)
    assert certified(97, 100, max_error=bound, confidence=0.95)
    assert not certified(97, 100, max_error=math.nextafter(bound, 0.0), confidence=0.95)
    for max_error, fires in ((bound, True), (math.nextafter(bound, 0.0), False)):
        settings = GroundingSettings(certify=Certification(max_error=max_error, confidence=0.95))
        decision = RuleGrounder(_library(100, 97), RT, settings).ground("pick up bread1", VALID)
        assert decision.fired == fires, decision.reason


def test_calibration_counts_are_stored_and_validated(tmp_path: Path) -> None:
    path = tmp_path / "lib.json"
    _library(12, 11).save(path)
    text = path.read_text()
    assert '"agree": 11' in text
    assert '"checks": 12' in text
    rule = next(iter(load_library(path)))
    assert (rule.checks, rule.agree) == (12, 11)
    _library(0, 0).save(path)
    assert '"checks"' not in path.read_text()  # uncalibrated libraries keep their old form
    data = json.loads(path.read_text())
    data["rules"][0].update(checks=2, agree=3)
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="agree <= checks"):
        load_library(path)


def test_calibrate_then_trace_the_risk_coverage_curve(write_episode: WriteEpisode) -> None:
    agree = ("pick up bread1", VALID[0], "llm", VALID)
    disagree = ("pick up bread1", VALID[1], "llm", VALID)
    for i in range(30):
        write_episode(f"e{i}", episode_id=f"e{i}", success=True, leaves=[agree, agree])
    write_episode("bad", episode_id="bad", success=True, leaves=[disagree])
    episodes = read_episodes([write_episode("x", episode_id="x", success=True, leaves=[]).parent])
    calibrated = calibrate(_library(0, 0), episodes)
    rule = next(iter(calibrated))
    assert (rule.checks, rule.agree) == (61, 60)
    assert (
        calibrate(calibrated, episodes) == calibrated
        or next(iter(calibrate(calibrated, episodes))) == rule
    )  # idempotent: counts are replaced
    points = risk_coverage(calibrated, episodes, max_errors=(0.01, 0.1, 1.0))
    assert [p.fired for p in points] == [0, 61, 61]
    assert points[0].coverage == 0.0
    assert points[0].disagreement is None
    assert points[1].disagreement == pytest.approx(1 / 61)
    assert [p.certified_rules for p in points] == [0, 1, 1]


def test_cli_calibrates_and_sweeps(write_episode: WriteEpisode, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from harecap.cli import app

    agree = ("pick up bread1", VALID[0], "llm", VALID)
    for i in range(4):
        write_episode(f"e{i}", episode_id=f"e{i}", success=True, leaves=[agree])
    run = tmp_path / "run"
    lib, calibrated = tmp_path / "lib.json", tmp_path / "cal.json"
    _library(0, 0).save(lib)
    runner = CliRunner()
    result = runner.invoke(app, ["rules", "calibrate", str(lib), str(run), "-o", str(calibrated)])
    assert result.exit_code == 0, result.output
    assert "1 of 1 rules calibrated: 4 checks, 4 agreed" in result.output
    curve = tmp_path / "curve.json"
    args = ["rules", "risk", str(calibrated), str(run), "--max-error", "0.5", "--max-error", "0.9"]
    result = runner.invoke(app, [*args, "--json", str(curve)])
    assert result.exit_code == 0, result.output
    # 0 of 4 disagree: bound 1 - 0.05^(1/4) = 0.527, certified at 0.9 only.
    assert "| 0.5 | 0 | 4 | 0 | 0.0% | n/a |" in result.output
    assert "| 0.9 | 1 | 4 | 4 | 100.0% | 0.00% |" in result.output
    assert [p["fired"] for p in json.loads(curve.read_text())] == [0, 4]


def _pair(picks: int, grabs: int) -> RuleLibrary:
    """Two rules writing one action template, calibrated on ``picks`` and ``grabs`` checks."""
    rules = [
        Rule(task_key="pick up bread#", action_key=PICK, support=3, checks=picks, agree=picks),
        Rule(task_key="grab bread#", action_key=PICK, support=3, checks=grabs, agree=grabs),
    ]
    return RuleLibrary(rules, settings=LibrarySettings(env="robotouille", id_pattern=RT.pattern))


def test_a_pooled_bound_sums_the_rules_of_one_action_template() -> None:
    # 200 and 150 agreeing checks: neither reaches 299 alone, their pool of 350 does.
    per_rule = RuleGrounder(
        _pair(200, 150),
        RT,
        GroundingSettings(certify=Certification(max_error=0.01, confidence=0.95)),
    )
    assert per_rule.ground("grab bread1", VALID).reason == "uncertified"
    for pool in ("action_key", "library"):
        pooled = RuleGrounder(
            _pair(200, 150),
            RT,
            GroundingSettings(certify=Certification(max_error=0.01, confidence=0.95, pool=pool)),
        )
        decision = pooled.ground("grab bread1", VALID)
        assert decision.action == VALID[0]
        assert decision.details["error_bound"] == pytest.approx(1 - 0.05 ** (1 / 350))
    # A rule the calibration never saw does not fire on its pool's counts.
    unseen = RuleGrounder(
        _pair(400, 0),
        RT,
        GroundingSettings(
            certify=Certification(max_error=0.01, confidence=0.95, pool="action_key")
        ),
    )
    assert unseen.ground("pick up bread1", VALID).fired
    assert unseen.ground("grab bread1", VALID).reason == "uncertified"
    with pytest.raises(ConfigError, match="certify pool"):
        Certification(max_error=0.01, pool="task")  # type: ignore[arg-type]
    points = risk_coverage(
        _pair(200, 150),
        [],
        max_errors=(0.01,),
        settings=GroundingSettings(certify=Certification(max_error=1.0, pool="action_key")),
    )
    assert points[0].certified_rules == 2
    assert risk_coverage(_pair(200, 150), [], max_errors=(0.01,))[0].certified_rules == 0


def test_a_shadow_check_gives_a_verdict_only_against_a_valid_model_action(tmp_path: Path) -> None:
    from harecap.rules.calibrate import shadow_tally, shadow_verdicts
    from harecap.trajectory import Action, EpisodeStart, JsonlRecorder, ShadowCheck, read_episode

    path = tmp_path / "ep.jsonl"
    recorder = JsonlRecorder(path)
    recorder.record(
        EpisodeStart(
            episode_id="e", task_id="e", env="robotouille", suite="robotouille/test", goal="g",
            max_steps=9, method="harecap", model="m", id_pattern=RT.pattern, id_type_group=1,
        )
    )  # fmt: skip
    rule = _library(0, 0).rules[0].id
    replies = [VALID[1], "pick up bread1 from table2", VALID[0]]  # wrong, inexact, same
    for t, reply in enumerate(replies, start=1):
        recorder.record(
            ShadowCheck(
                node_id=f"n{t}", task="pick up bread1", rule_id=rule, rule_action=VALID[0],
                model_action=reply, agree=reply == VALID[0], call_id=t,
            )
        )  # fmt: skip
        recorder.record(
            Action(
                t=t, action=VALID[0], source="rule", node_id=f"n{t}", rule_id=rule,
                valid_actions=VALID, observation="ok",
            )
        )  # fmt: skip
    recorder.close()
    episode = read_episode(path)
    assert [valid for _, valid in shadow_verdicts(episode)] == [True, False, True]
    tally = shadow_tally([episode])
    assert (tally.checks, tally.verdicts, tally.agree) == (3, 2, 1)
    assert tally.disagreement == 0.5
    calibrated = next(iter(calibrate(_library(0, 0), [episode])))
    assert (calibrated.checks, calibrated.agree) == (2, 1)  # the inexact reply is no verdict


def test_cli_sweeps_a_pooled_bound_and_refuses_an_unknown_pool(
    write_episode: WriteEpisode, tmp_path: Path
) -> None:
    from typer.testing import CliRunner

    from harecap.cli import app

    pick = ("pick up bread1", VALID[0], "llm", VALID)
    grab = ("grab bread1", VALID[0], "llm", VALID)
    write_episode("e0", episode_id="e0", success=True, leaves=[pick, grab])
    run, calibrated = tmp_path / "run", tmp_path / "cal.json"
    _pair(200, 150).save(calibrated)
    runner = CliRunner()
    args = ["rules", "risk", str(calibrated), str(run), "--max-error", "0.01"]
    alone = runner.invoke(app, args)
    assert alone.exit_code == 0, alone.output
    assert "| 0.01 | 0 | 2 | 0 | 0.0% | n/a |" in alone.output
    pooled = runner.invoke(app, [*args, "--pool", "action_key"])
    assert pooled.exit_code == 0, pooled.output
    assert "counts pooled by action_key" in pooled.output
    assert "| 0.01 | 2 | 2 | 2 | 100.0% | 0.00% |" in pooled.output
    wrong = runner.invoke(app, [*args, "--pool", "task"])
    assert wrong.exit_code == 2
    assert "choose one of rule, action_key, library" in wrong.output
