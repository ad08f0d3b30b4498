"""`harecap data fetch robotouille` against a local HTTP server on 127.0.0.1."""

from __future__ import annotations

import shutil
import threading
from collections.abc import Iterator
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from harecap.cli import app
from harecap.envs.robotouille import load_instance
from harecap.envs.robotouille.datafiles import BASE_URL_ENV, FILES
from harecap.envs.robotouille.fetch import FetchError, fetch_robotouille, verify_robotouille


class _QuietHandler(SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: Any) -> None:
        pass


@pytest.fixture
def served(robotouille_data: Path, tmp_path: Path) -> Iterator[tuple[str, Path]]:
    """A copy of the upstream files under tmp_path, served over HTTP on 127.0.0.1."""
    root = tmp_path / "served"
    for path in FILES:
        (root / path).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(robotouille_data / path, root / path)
    server = ThreadingHTTPServer(("127.0.0.1", 0), partial(_QuietHandler, directory=str(root)))
    thread = threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}", root
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


def test_fetch_downloads_verifies_and_then_keeps(served: tuple[str, Path], tmp_path: Path) -> None:
    url, _ = served
    target = tmp_path / "data"
    report = fetch_robotouille(target, url=url)
    assert sorted(report.downloaded) == sorted(FILES)
    assert report.kept == ()
    assert verify_robotouille(target) == []
    assert not list(target.rglob("*.part"))
    instance = load_instance("synchronous/0_cheese_sandwich", 42, target)
    assert instance.effective_seed == 42
    again = fetch_robotouille(target, url=url)
    assert again.downloaded == ()
    assert len(again.kept) == len(FILES)


def test_a_corrupted_local_file_is_replaced(served: tuple[str, Path], tmp_path: Path) -> None:
    url, _ = served
    target = tmp_path / "data"
    fetch_robotouille(target, url=url)
    (target / "LICENSE").write_text("changed", encoding="utf-8")
    assert verify_robotouille(target) == ["LICENSE"]
    report = fetch_robotouille(target, url=url)
    assert report.downloaded == ("LICENSE",)
    assert verify_robotouille(target) == []


def test_a_wrong_hash_is_refused_and_nothing_is_written(
    served: tuple[str, Path], tmp_path: Path
) -> None:
    url, root = served
    (root / "domain" / "robotouille.json").write_text("{}", encoding="utf-8")
    target = tmp_path / "data"
    with pytest.raises(FetchError, match="does not match the pinned"):
        fetch_robotouille(target, url=url)
    assert not (target / "domain" / "robotouille.json").exists()
    assert not list(target.rglob("*.part"))


def test_a_missing_file_is_an_http_error(served: tuple[str, Path], tmp_path: Path) -> None:
    url, root = served
    (root / "LICENSE").unlink()
    with pytest.raises(FetchError, match="HTTP 404"):
        fetch_robotouille(tmp_path / "data", url=url)


def test_cli_fetch_takes_the_base_url_from_the_environment(
    served: tuple[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    url, _ = served
    monkeypatch.setenv(BASE_URL_ENV, url)
    target = tmp_path / "via-cli"
    result = CliRunner().invoke(app, ["data", "fetch", "robotouille", "--data-dir", str(target)])
    assert result.exit_code == 0, result.output
    assert f"{len(FILES)} downloaded" in result.output
    assert verify_robotouille(target) == []


def test_cli_fetch_default_goes_to_the_user_cache(
    served: tuple[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    url, _ = served
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    result = CliRunner().invoke(app, ["data", "fetch", "robotouille", "--base-url", url])
    assert result.exit_code == 0, result.output
    assert verify_robotouille(tmp_path / "cache" / "harecap" / "robotouille") == []


def test_cli_fetch_alfworld_explains_how_to_get_it() -> None:
    result = CliRunner().invoke(app, ["data", "fetch", "alfworld"])
    assert result.exit_code == 0
    assert "alfworld-download" in result.output
