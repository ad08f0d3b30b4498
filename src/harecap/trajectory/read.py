"""Reading episode files back: lines upgraded and validated, episodes and run folders."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from harecap.core import Message
from harecap.errors import TrajectoryError, validation_summary
from harecap.files import JSONTextError, loads_json
from harecap.trajectory.events import (
    EVENT,
    VERSION,
    EpisodeEnd,
    EpisodeStart,
    Event,
    EventT,
    FailedCall,
    LLMCall,
    MessageRecord,
)

_log = logging.getLogger(__name__)

Upgrade = Callable[[dict[str, Any]], dict[str, Any]]
UPGRADES: dict[int, Upgrade] = {}
"""``UPGRADES[n]`` turns an event of version ``n`` into version ``n + 1``. Version 1 is the first
published format, so the table is empty; a format change adds an entry here."""


def parse_line(line: str, *, where: str = "<line>") -> Event:
    """Validate one JSON line, upgrading older versions to the current one."""
    try:
        data = loads_json(line)
    except JSONTextError as e:
        raise TrajectoryError(f"{where}: not valid JSON ({e.msg})") from None
    if not isinstance(data, dict) or not isinstance(data.get("v"), int):
        raise TrajectoryError(f"{where}: an event must be an object with an integer 'v'")
    version: int = data["v"]
    while version < VERSION and version in UPGRADES:
        data = UPGRADES[version](data)
        version = data["v"]
    if version != VERSION:
        raise TrajectoryError(
            f"{where}: trajectory version {version} is not supported (this harecap reads "
            f"{VERSION}); upgrade harecap or convert the file"
        )
    try:
        return EVENT.validate_python(data)
    except ValidationError as e:
        kind = data.get("kind")
        what = f"{kind!r} event" if isinstance(kind, str) and len(kind) <= 40 else "event"
        raise TrajectoryError(f"{where}: invalid {what}: {validation_summary(e)}") from None


def iter_events(path: Path) -> Iterator[Event]:
    """Read the events of one file. A torn last line (the writer was killed) is skipped."""
    *lines, tail = read_text(path, what="trajectory").split("\n")
    for number, line in enumerate(lines, start=1):
        if line.strip():
            yield parse_line(line, where=f"{path}:{number}")
    if tail.strip():
        try:
            yield parse_line(tail, where=f"{path}:{len(lines) + 1}")
        except TrajectoryError:
            return


@dataclass
class Episode:
    """The events of one episode file, with lookups."""

    path: Path
    start: EpisodeStart
    events: list[Event]
    end: EpisodeEnd | None
    """``None`` when the episode did not finish (the process was killed)."""
    messages: dict[str, MessageRecord] = field(default_factory=dict)

    @property
    def finished(self) -> bool:
        """True when the file ends with ``episode_end``."""
        return self.end is not None

    @property
    def success(self) -> bool:
        """The env's verdict (False for unfinished episodes)."""
        return self.end is not None and self.end.success

    def of_kind(self, kind: type[EventT]) -> list[EventT]:
        """The events of one class, in order."""
        return [e for e in self.events if isinstance(e, kind)]

    def request(self, call: LLMCall | FailedCall) -> list[Message]:
        """The full request messages of a call (answered or failed), from the message store."""
        try:
            return [Message(self.messages[h].role, self.messages[h].content) for h in call.messages]
        except KeyError as e:
            raise TrajectoryError(
                f"{self.path}: call {call.call_id} refers to unknown message {e}"
            ) from None


def read_episode(path: Path) -> Episode:
    """Read and validate one episode file."""
    events = list(iter_events(path))
    if not events or not isinstance(events[0], EpisodeStart):
        raise TrajectoryError(f"{path}: the first event must be 'episode_start'")
    starts = [i for i, e in enumerate(events) if isinstance(e, EpisodeStart)]
    if len(starts) > 1:
        raise TrajectoryError(
            f"{path}: event {starts[1] + 1} is a second 'episode_start': two episodes were "
            "written to one file; move the file aside and rerun the episode"
        )
    end = events[-1] if isinstance(events[-1], EpisodeEnd) else None
    messages = {e.hash: e for e in events if isinstance(e, MessageRecord)}
    return Episode(path=path, start=events[0], events=events, end=end, messages=messages)


def episode_files(paths: Iterable[Path]) -> list[Path]:
    """Expand run directories and files into episode files, sorted, each once.

    A folder is searched for ``episodes/`` folders at any depth (a run directory, or a folder of
    runs such as an experiment); their ``*.jsonl`` files are the episodes, while moved-aside
    files (``interrupted/``, ``replaced/``) and ``results.jsonl`` are not. A folder without any
    ``episodes/`` is read as a plain folder of trajectory files.
    """
    found: set[Path] = set()
    for path in paths:
        if path.is_dir():
            folders = [path] if path.name == "episodes" else sorted(path.rglob("episodes"))
            folders = [f for f in folders if f.is_dir()]
            if folders:
                for folder in folders:
                    found.update(f for f in folder.glob("*.jsonl") if f.is_file())
            else:
                found.update(f for f in path.glob("*.jsonl") if f.name != "results.jsonl")
        elif path.is_file():
            found.add(path)
        else:
            raise TrajectoryError(f"{path}: no such file or directory")
    return sorted(found)


def read_episodes(paths: Iterable[Path]) -> list[Episode]:
    """Read every episode under the given run directories or files.

    A file found inside a folder that cannot be read as an episode (empty, torn, not UTF-8) is
    skipped with a warning naming it, so one bad file does not block a whole run directory;
    a file named directly must be readable.

    Raises:
        TrajectoryError: A file named in ``paths`` is not a readable episode.
    """
    given = list(paths)
    named = {p for p in given if not p.is_dir()}
    episodes: list[Episode] = []
    for path in episode_files(given):
        try:
            episodes.append(read_episode(path))
        except TrajectoryError as e:
            if path in named:
                raise
            _log.warning("skipping %s", e)
    return episodes


def read_text(path: Path, *, what: str) -> str:
    """The UTF-8 text of ``path``.

    Raises:
        TrajectoryError: The file is not UTF-8 text (names the file, the offset and the way out).
    """
    data = path.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise TrajectoryError(
            f"{path}: not a UTF-8 {what} (byte {e.start} is {data[e.start : e.start + 1]!r}); "
            "move the file aside, or replay it (a run resumes without it)"
        ) from None
