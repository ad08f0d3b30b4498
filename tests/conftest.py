"""Shared fixtures: where upstream data lives, and no network beyond 127.0.0.1."""

from __future__ import annotations

import importlib.util
import os
import socket
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]


def benchmark_script(name: str) -> ModuleType:
    """``benchmarks/<name>.py`` loaded as a module (the folder is not a package)."""
    spec = importlib.util.spec_from_file_location(name, REPO / "benchmarks" / f"{name}.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(name, module)
    spec.loader.exec_module(module)
    return module


SHARED = Path(os.environ.get("HARECAP_SHARED", REPO.parent / "shared"))
"""Upstream data and goldens (never committed here). CI has them at ``../shared``."""

HOW_TO_GET = {
    "data/robotouille": "fill it with `harecap data fetch robotouille --data-dir {path}`",
    "golden/robotouille": "the upstream captures come only with the project's shared folder",
    "data/alfworld": "copy ALFWorld's game files there (the json_2.1.1 folder that "
    "`alfworld-download` writes under ~/.cache/alfworld)",
}
"""How to make each folder exist, for the skip message (``{path}``: the folder)."""


def ascii_locale_env() -> dict[str, str]:
    """The environment of a process under a plain C locale, importing this harecap.

    Python's UTF-8 mode and locale coercion are off, so its locale encoding and stdout are ASCII.
    """
    import harecap  # imported when used, as the other helpers here import harecap

    env = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONCOERCECLOCALE": "0"}
    env.pop("PYTHONIOENCODING", None)
    source = str(Path(harecap.__file__).resolve().parents[1])  # this harecap, not another
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (source, os.environ.get("PYTHONPATH"))))
    return env


def shared_path(relative: str) -> Path:
    """A folder under the shared directory, or skip (fail in CI) saying how to get it.

    Tests reach it through the fixtures below, which mark them ``shared_data``.
    """
    path = SHARED / relative
    if path.exists():
        return path
    hint = HOW_TO_GET.get(relative, "").format(path=path)
    message = (
        f"{path} is missing ({hint + '; ' if hint else ''}or set HARECAP_SHARED to a folder "
        f"holding {relative}; default ../shared)"
    )
    if os.environ.get("HARECAP_REQUIRE_SHARED") == "1":
        pytest.fail(f"HARECAP_REQUIRE_SHARED=1 but {message}")
    pytest.skip(message)


@pytest.fixture(scope="session")
def robotouille_data() -> Path:
    return shared_path("data/robotouille")


@pytest.fixture(scope="session")
def robotouille_golden() -> Path:
    return shared_path("golden/robotouille")


@pytest.fixture(scope="session")
def alfworld_data() -> Path:
    return shared_path("data/alfworld")


@pytest.fixture(scope="session")
def alfworld_engine() -> None:
    """Skip (fail in CI) when the alfworld extra (the ALFWorld/TextWorld engine) is missing."""
    if importlib.util.find_spec("textworld") and importlib.util.find_spec("alfworld"):
        return
    message = "the ALFWorld engine is missing: pip install 'harecap[alfworld]'"
    if os.environ.get("HARECAP_REQUIRE_SHARED") == "1":
        pytest.fail(f"HARECAP_REQUIRE_SHARED=1 but {message}")
    pytest.skip(message)


MARKED_BY_FIXTURE = {
    "shared_data": {"robotouille_data", "robotouille_golden", "alfworld_data"},
    "alfworld": {"alfworld_data", "alfworld_engine"},
    "ray": {"ray_cluster"},
}
"""A test that uses one of these fixtures, even through another fixture, gets the marker, so
``-m "not shared_data"`` and ``-m "not alfworld"`` leave out exactly the tests that need them."""


@pytest.fixture
def no_matplotlib(monkeypatch: pytest.MonkeyPatch) -> None:
    """Importing matplotlib fails, as where the plots extra is not installed."""
    for name in ["matplotlib", *(m for m in sys.modules if m.startswith("matplotlib."))]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.delitem(sys.modules, "harecap.report.plots", raising=False)


_real_connect = socket.socket.connect


def _loopback_only(self: socket.socket, address: Any) -> Any:
    if self.family in (socket.AF_INET, socket.AF_INET6):
        host = address[0]
        if host not in ("127.0.0.1", "::1", "localhost"):
            raise OSError(f"tests may not touch the network: connect to {address!r} refused")
    return _real_connect(self, address)


@pytest.fixture(autouse=True)
def _no_network(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(socket.socket, "connect", _loopback_only)


SLOW_TEST_TIMEOUT_S = 600
"""The per-test timeout of tests marked ``slow`` (the others get pyproject's ``timeout``)."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark tests by the fixtures they use (:data:`MARKED_BY_FIXTURE`); give tests marked
    ``slow`` a longer timeout, unless they set one of their own."""
    for item in items:
        used = set(getattr(item, "fixturenames", ()))
        for marker, fixtures in MARKED_BY_FIXTURE.items():
            if used & fixtures and not item.get_closest_marker(marker):
                item.add_marker(marker)
        if item.get_closest_marker("slow") and not item.get_closest_marker("timeout"):
            item.add_marker(pytest.mark.timeout(SLOW_TEST_TIMEOUT_S))


@dataclass(frozen=True)
class Outcome:
    """What a ``harecap`` command line did: its exit code and output."""

    code: int
    out: str
    err: str

    @property
    def err_line(self) -> str:
        """Stderr as one line (rich may wrap a long error line)."""
        return " ".join(self.err.split())


def invoke_harecap(
    argv: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> Outcome:
    """Run the ``harecap`` entry point as the shell does: exit code, stdout, stderr."""
    from harecap.cli import main

    monkeypatch.setattr(sys, "argv", ["harecap", *argv])
    capsys.readouterr()
    try:
        main()
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    else:
        code = 0
    out = capsys.readouterr()
    return Outcome(code, out.out, out.err)


def run_harecap(
    argv: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> tuple[int, str, str]:
    """:func:`invoke_harecap` as exit code, stdout, stderr (its whitespace folded, since rich
    wraps long error lines)."""
    done = invoke_harecap(argv, monkeypatch, capsys)
    return done.code, done.out, done.err_line


HarecapCommand = Callable[..., Outcome]


@pytest.fixture
def harecap(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> HarecapCommand:
    """``harecap("run", ...)`` runs the real entry point (its error lines and exit codes)."""

    def run(*args: str | Path) -> Outcome:
        return invoke_harecap([str(a) for a in args], monkeypatch, capsys)

    return run


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` with its bytes (to check that a command changed nothing)."""
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }
