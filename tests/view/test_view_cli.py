"""`harecap view` writes a site (data files, no network) and prints plan trees."""

from __future__ import annotations

import json
import socket
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harecap.cli import app, main
from harecap.trajectory import EpisodeStart, GroundFire, JsonlRecorder, read_episodes
from harecap.view.episode import detail
from harecap.view.load import read_trace
from harecap.view.site import MARKER

pytestmark = pytest.mark.slow
"""The simulated runs behind these tests take a minute or more to play on a busy machine."""

runner = CliRunner()


def data_of(path: Path) -> tuple[str, object]:
    """The name and JSON a data script hands to the page."""
    text = path.read_text()
    prefix, rest = text.split(", ", 1)
    assert prefix.startswith("harecap.put(")
    assert rest.endswith(");\n")
    return json.loads(prefix[len("harecap.put(") :]), json.loads(rest[: -len(");\n")])


def test_view_writes_a_site_without_network_references(
    sim_runs: tuple[Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "site"
    result = runner.invoke(app, ["view", *map(str, sim_runs), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert f"2 runs, 6 episodes, 3 pairs: {out / 'index.html'}" in result.stdout
    for name in ("index.html", "app.js", "style.css", MARKER):
        assert (out / name).is_file()
    for name in ("index.html", "app.js", "style.css"):
        text = (out / name).read_text()
        assert "http://" not in text, name
        assert "https://" not in text, name
    name, index = data_of(out / "data" / "index.js")
    assert name == "index"
    assert isinstance(index, dict)
    assert [r["label"] for r in index["runs"]] == ["harecap s=1", "recap"]
    episode = read_episodes([sim_runs[1]])[0]
    key = f"harecap/{episode.path.stem}"
    name, page = data_of(out / "data" / "ep" / f"{key}.js")
    assert name == f"ep/{key}"
    assert page == json.loads(json.dumps(detail(read_trace(episode.path), key=key, run="harecap")))
    again = runner.invoke(app, ["view", str(sim_runs[0]), "-o", str(out)])
    assert again.exit_code == 0, again.output
    assert not (out / "data" / "ep" / "harecap").exists()  # the old site was replaced


def test_view_refuses_a_folder_that_is_not_a_site(
    sim_runs: tuple[Path, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    precious = tmp_path / "mine"
    precious.mkdir()
    (precious / "notes.txt").write_text("keep me")
    monkeypatch.setattr(sys, "argv", ["harecap", "view", str(sim_runs[0]), "-o", str(precious)])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    assert "is not a harecap view site" in " ".join(capsys.readouterr().err.split())
    assert (precious / "notes.txt").read_text() == "keep me"


def test_view_of_nothing_is_an_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sys, "argv", ["harecap", "view", str(tmp_path / "nope")])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    assert "nope: no such file or directory" in " ".join(capsys.readouterr().err.split())


def test_view_links_the_report_found_in_the_run_folder(
    sim_runs: tuple[Path, Path], tmp_path: Path
) -> None:
    root = sim_runs[0].parent
    report = runner.invoke(
        app, ["report", *map(str, sim_runs), "-o", str(root / "report"), "--no-plots"]
    )
    assert report.exit_code == 0, report.output
    out = tmp_path / "v"
    assert runner.invoke(app, ["view", str(root), "-o", str(out)]).exit_code == 0
    _, index = data_of(out / "data" / "index.js")
    assert isinstance(index, dict)
    assert Path(index["report"]).resolve() == (root / "report" / "report.md").resolve()
    assert (out / "report" / "report.md").read_text() == (root / "report" / "report.md").read_text()
    name, page = data_of(out / "data" / "report.js")
    assert name == "report"
    assert isinstance(page, dict)
    assert page["blocks"][0] == {"type": "h", "level": 1, "text": [{"text": "harecap report"}]}


def test_tree_prints_nodes_rules_and_costs(sim_runs: tuple[Path, Path]) -> None:
    episode = max(read_episodes([sim_runs[1]]), key=lambda e: len(e.of_kind(GroundFire)))
    result = runner.invoke(app, ["view", "--tree", str(episode.path)], terminal_width=200)
    assert result.exit_code == 0, result.output
    text = result.stdout
    assert episode.start.task_id in text
    assert "calls" in text
    for fire in episode.of_kind(GroundFire):
        assert (fire.rule_id or "exact shortcut") in text
    assert episode.start.goal in text


def test_serve_on_a_busy_port_is_an_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    rec = JsonlRecorder(tmp_path / "run" / "episodes" / "t.jsonl")
    rec.record(EpisodeStart(episode_id="t", task_id="t", env="e", suite="s", goal="g",
                            max_steps=3, method="recap", model="m"))  # fmt: skip
    rec.close()
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        argv = ["harecap", "view", str(tmp_path / "run"), "-o", str(tmp_path / "site"),
                "--serve", "--port", str(port)]  # fmt: skip
        monkeypatch.setattr(sys, "argv", argv)
        with pytest.raises(SystemExit) as exit_info:
            main()
    assert exit_info.value.code == 2
    assert f"--port {port}: cannot serve on 127.0.0.1" in " ".join(capsys.readouterr().err.split())
    assert (tmp_path / "site" / "index.html").is_file()
