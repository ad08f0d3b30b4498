"""The keys below a dotted path of a settings model, for the did-you-mean of a misspelt key."""

from __future__ import annotations

from harecap.config import RunConfig
from harecap.experiments.plan import ExperimentPlan
from harecap.schema import covers, dotted, hint, unknown_key


def test_every_key_of_a_path_the_schema_has_is_known() -> None:
    assert unknown_key(RunConfig, ("agent", "max_calls")) is None
    assert unknown_key(ExperimentPlan, ("libraries", 0, "size")) is None
    assert unknown_key(RunConfig, ()) is None


def test_the_first_unknown_part_and_the_keys_at_its_place() -> None:
    found = unknown_key(ExperimentPlan, ("libraries", 3, "sise"))
    assert found is not None
    depth, keys = found
    assert depth == 2
    assert {"source", "size"} <= set(keys)
    assert hint(("libraries", 3, "sise"), depth, keys) == "; did you mean libraries[3].size?"
    found = unknown_key(RunConfig, ("agnt", "max_calls"))
    assert found is not None
    assert found[0] == 0
    assert hint(("agnt", "max_calls"), *found) == "; did you mean agent?"


def test_a_union_of_models_offers_every_members_keys() -> None:
    """``agent`` is one of several agents' settings: a key of any of them is known."""
    assert unknown_key(RunConfig, ("agent", "max_depth")) is None  # ReCAP's
    found = unknown_key(RunConfig, ("agent", "max_dpth"))
    assert found is not None
    assert hint(("agent", "max_dpth"), *found) == "; did you mean agent.max_depth?"


def test_below_a_free_mapping_any_key_goes() -> None:
    assert unknown_key(RunConfig, ("model", "extra_body", "anything", "at_all")) is None
    assert unknown_key(ExperimentPlan, ("baseline", "agent", "nonsense")) is None


def test_no_hint_for_a_key_near_none() -> None:
    found = unknown_key(RunConfig, ("zzzzzz",))
    assert found is not None
    assert hint(("zzzzzz",), *found) == ""


def test_dotted_paths_and_what_a_set_covers() -> None:
    assert dotted(("libraries", 0, "source")) == "libraries[0].source"
    assert dotted(()) == ""
    assert covers("grounder", "grounder.supports")
    assert covers("libraries", "libraries[1].size")
    assert covers("grounder", "grounder")
    assert not covers("grounder", "grounders")
