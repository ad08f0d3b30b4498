"""Random and hostile run folders through ``harecap run`` (a resume) and ``harecap report``.

A few examples here; ``benchmarks/fuzz_runs.py -n 10000`` runs many more of the same.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.runs.fuzzing import Damage, check_one, damages, play_tiny


@pytest.fixture(scope="module")
def played(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fuzz") / "played"
    play_tiny(out)
    return out


def rows_of(run: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (run / "results.jsonl").read_text().splitlines()]


def test_hostile_run_folders_get_exit_0_to_3_one_line_and_no_write_outside(
    played: Path,
) -> None:
    @settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
    @given(change=st.data())
    def check(change: st.DataObject) -> None:
        drawn: Damage = change.draw(damages(rows_of(played)))
        with tempfile.TemporaryDirectory() as work:
            check_one(played, Path(work), drawn)

    check()
