"""Named parts (environments, prompt packs, agents, grounders) that other packages can add.

A :class:`Registry` maps a kind, the word a run config writes (``env: {kind: robotouille}``), to
an entry that says how to build that part. harecap adds its own entries when the area's module
is imported; another distribution adds its entries through Python entry points of the
registry's group, declared in its ``pyproject.toml``::

    [project.entry-points."harecap.envs"]
    boxworld = "harecap_boxworld:ENV"

The entry point's name is the kind and its object the entry (or a function of no arguments that
returns it). Entry points are read the first time a kind is asked for that harecap does not
register itself, and a plugin's module is imported only when its kind is used. An unknown kind
and a plugin that fails to load are :class:`~harecap.errors.ConfigError` with one line that
names the known kinds, or what failed and in which distribution.

>>> colours = Registry("colour", "harecap.colours", str)
>>> colours.add("red", "#f00")
>>> colours.get("red"), colours.names(), colours.loadable()
('#f00', ('red',), ['#f00'])
>>> colours.get("blue")
Traceback (most recent call last):
...
harecap.errors.ConfigError: unknown colour 'blue'; known: red
"""

from __future__ import annotations

from importlib.metadata import EntryPoint, entry_points
from typing import Generic, TypeVar

from harecap.errors import ConfigError

T = TypeVar("T")

GROUPS = ("harecap.envs", "harecap.packs", "harecap.agents", "harecap.grounders")
"""The entry point groups harecap reads: environments, prompt packs, agents and grounders."""


class Registry(Generic[T]):
    """The entries of one part (``what``), built in or found in entry point group ``group``."""

    def __init__(self, what: str, group: str, entry_type: type[T]) -> None:
        self.what = what
        self.group = group
        self._type = entry_type
        self._builtin: dict[str, T] = {}
        self._loaded: dict[str, T] = {}
        self._plugins: dict[str, EntryPoint] | None = None

    def add(self, name: str, entry: T) -> None:
        """Register harecap's own entry ``name`` (built-in entries take precedence)."""
        if name in self._builtin:
            raise ValueError(f"{self.what} kind {name!r} is registered twice")
        self._builtin[name] = entry

    def get(self, name: str) -> T:
        """The entry of kind ``name``, loading its plugin on first use.

        Raises:
            ConfigError: ``name`` is not a known kind, or its plugin cannot be loaded.
        """
        if name in self._builtin:
            return self._builtin[name]
        if name not in self._loaded:
            point = self._entry_points().get(name)
            if point is None:
                known = ", ".join(self.names()) or "none"
                raise ConfigError(f"unknown {self.what} {name!r}; known: {known}")
            self._loaded[name] = self._load(name, point)
        return self._loaded[name]

    def names(self) -> tuple[str, ...]:
        """Every known kind: harecap's own, then the plugins' (sorted), without loading any."""
        plugins = sorted(set(self._entry_points()) - set(self._builtin))
        return (*self._builtin, *plugins)

    def loadable(self) -> list[T]:
        """The entry of every known kind, in :meth:`names` order, but plugins that fail to load.

        Those say what failed when a run asks for their kind.
        """
        entries = []
        for name in self.names():
            try:
                entries.append(self.get(name))
            except ConfigError:
                continue
        return entries

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and (name in self._builtin or name in self._entry_points())

    def _entry_points(self) -> dict[str, EntryPoint]:
        if self._plugins is None:
            self._plugins = {point.name: point for point in entry_points(group=self.group)}
        return self._plugins

    def _load(self, name: str, point: EntryPoint) -> T:
        source = _source(point)
        try:
            loaded: object = point.load()
            entry = loaded if isinstance(loaded, self._type) else _called(loaded)
        except Exception as e:  # a plugin's failure, whatever it is, becomes one line
            raise ConfigError(
                f"{self.what} plugin {name!r} ({source}) failed to load: {type(e).__name__}: {e}"
            ) from None
        if not isinstance(entry, self._type):
            raise ConfigError(
                f"{self.what} plugin {name!r} ({source}) gives an object of type "
                f"{type(entry).__name__}, not {self._type.__name__}"
            )
        return entry


def _called(loaded: object) -> object:
    """An entry point's object: the entry itself, or what a factory of no arguments returns."""
    return loaded() if callable(loaded) and not isinstance(loaded, type) else loaded


def _source(point: EntryPoint) -> str:
    """Where an entry point comes from: its group, value and distribution."""
    dist = point.dist
    where = f"{dist.name} {dist.version}" if dist is not None else "an unknown distribution"
    return f"entry point {point.group} = {point.value} in {where}"
