"""harecap on a machine whose locale is not UTF-8: the work is done and the command says so."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.conftest import ascii_locale_env

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "recap-robotouille-sync.yaml"


def test_a_run_under_an_ascii_locale_prints_its_summary_and_exits_0(tmp_path: Path) -> None:
    out = tmp_path / "run"
    env = ascii_locale_env() | {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    env.pop("HARECAP_DATA_DIR", None)
    done = subprocess.run(
        [sys.executable, "-m", "harecap", "run", str(CONFIG), "--model", "sim",
         "--set", "suite.name=robotouille/tiny", "--set", "model.tokenizer=none",
         "--limit", "1", "-o", str(out)],
        env=env, capture_output=True, check=False,
    )  # fmt: skip
    stdout, stderr = done.stdout.decode("ascii"), done.stderr.decode("ascii")
    assert done.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert "report: harecap report" in stdout  # the summary's last line came out
    assert "\\xb7" in stdout  # the summary's middle dot, escaped rather than fatal
    assert (out / "results.jsonl").read_text(encoding="utf-8").count('"status":"done"') == 1
