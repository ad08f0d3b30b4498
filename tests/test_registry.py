"""The registry: built-in entries, entry points of installed distributions, one-line errors."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from harecap.errors import ConfigError
from harecap.registry import Registry

GROUP = "harecap.tests_registry"


def distribution(site: Path, name: str, points: dict[str, str], module: str = "") -> None:
    """An installed distribution in ``site``: a module, its metadata and its entry points."""
    if module:
        (site / f"{name}.py").write_text(module, encoding="utf-8")
    info = site / f"{name}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    lines = "".join(f"{k} = {v}\n" for k, v in points.items())
    (info / "entry_points.txt").write_text(f"[{GROUP}]\n{lines}", encoding="utf-8")


@pytest.fixture
def site(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_plugins_are_found_by_entry_point_and_loaded_only_when_used(site: Path) -> None:
    module = "WORD = 'plugged'\ndef make():\n    return 'made'\n"
    distribution(site, "wordplug", {"plain": "wordplug:WORD", "built": "wordplug:make"}, module)
    words = Registry("word", GROUP, str)
    words.add("own", "mine")
    assert words.names() == ("own", "built", "plain")
    assert "plain" in words
    assert "wordplug" not in sys.modules  # listed, not imported
    assert (words.get("own"), words.get("plain"), words.get("built")) == ("mine", "plugged", "made")


def test_an_unknown_kind_lists_the_known_ones(site: Path) -> None:
    distribution(site, "wordplug2", {"theirs": "wordplug2:X"}, "X = 'x'\n")
    words = Registry("word", GROUP, str)
    words.add("own", "mine")
    with pytest.raises(ConfigError, match=r"^unknown word 'nope'; known: own, theirs$"):
        words.get("nope")


@pytest.mark.parametrize(
    ("module", "value", "message"),
    [
        ("", "missing_module:X", "ModuleNotFoundError: No module named 'missing_module'"),
        ("raise RuntimeError('no data')\n", "brokenplug:X", "RuntimeError: no data"),
        ("X = 3\n", "brokenplug:X", "gives an object of type int, not str"),
    ],
)
def test_a_broken_plugin_names_what_failed_and_its_distribution(
    site: Path, module: str, value: str, message: str
) -> None:
    distribution(site, "brokenplug", {"bad": value}, module)
    words = Registry("word", GROUP, str)
    with pytest.raises(ConfigError) as failed:
        words.get("bad")
    line = str(failed.value)
    assert "\n" not in line
    assert f"word plugin 'bad' (entry point {GROUP} = {value} in brokenplug 0.1)" in line
    assert message in line
