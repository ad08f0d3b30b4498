"""Random and hostile episode files through `harecap view`: exit 0 or 2, one line, no traceback.

``benchmarks/fuzz_view.py`` runs the same property with as many examples as asked.
"""

from __future__ import annotations

from hypothesis import HealthCheck, example, given, settings

from tests.view.fuzz import hostile_example, runs_of_files, view_problem


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(runs_of_files())
@example(hostile_example())
def test_view_survives_random_and_hostile_files(files: list[bytes]) -> None:
    assert view_problem(files) is None
