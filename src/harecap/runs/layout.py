"""The run directory: where a run's manifest, results table and trajectories live.

```
<run dir>/
├── manifest.json        resolved config, config hash, versions, library hash, command lines
├── results.jsonl        one EpisodeResult per finished episode; append-only (latest line wins)
├── episodes/<id>.jsonl  the trajectory of one episode (trajectory format v1)
├── interrupted/         partial trajectories of killed episodes, moved aside before a redo
├── replaced/            finished trajectories replaced by ``--no-resume`` or ``--retry-errors``
└── damaged/             results tables with damaged rows, kept when they were rebuilt
```

Only ``manifest.json`` is ever rewritten, and always atomically (write a temporary file, then
rename); a damaged ``results.jsonl`` is rebuilt from the trajectories the same way. Everything
else is appended to or moved, never edited in place, so a crash at any moment leaves every
finished episode intact. Rows are appended whole or not at all, and nothing is written through
a symbolic link inside the directory.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import threading
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Literal

from pydantic import ValidationError

from harecap.errors import ConfigError, HarecapError, LinkRefused, TrajectoryError, WriteFailed
from harecap.files import (
    append_whole,
    is_link_below,
    link_refused,
    open_inside,
    repeats,
    write_atomic_bytes,
)
from harecap.runs.results import (
    EpisodeResult,
    Manifest,
    ResultsScan,
    parse_row,
)
from harecap.trajectory import (
    Deviation,
    Episode,
    Event,
    JsonlRecorder,
    read_episode,
)


class RunDir:
    """Paths and files of one run directory; appends to ``results.jsonl`` are thread-safe.

    Nothing is written through a symbolic link inside the directory (:meth:`check_links` and
    :func:`harecap.files.open_inside`), and the first write failure that would repeat (disk
    full, read-only file system) is kept in :attr:`failure` so that the run stops scheduling.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self._lock = threading.Lock()
        self.failure: OSError | None = None
        """The first write failure that repeats, or a refused link; ``None`` while all is well."""

    def __repr__(self) -> str:
        return f"RunDir({str(self.root)!r})"

    @property
    def manifest_path(self) -> Path:
        return self.root / "manifest.json"

    @property
    def results_path(self) -> Path:
        return self.root / "results.jsonl"

    @property
    def episodes_dir(self) -> Path:
        return self.root / "episodes"

    def episode_path(self, task_id: str, sample_index: int = 0) -> Path:
        """Where the trajectory of one episode goes."""
        return self.episodes_dir / episode_filename(task_id, sample_index)

    def relative(self, path: Path) -> str:
        """``path`` relative to the run directory, with ``/`` separators."""
        return path.relative_to(self.root).as_posix()

    # -- links and write failures --------------------------------------------------------------

    def check_links(self) -> None:
        """Refuse a run directory in which a file or folder a run writes is a symbolic link.

        Raises:
            LinkRefused: One line naming the link (its target is not read).
        """
        for name in (*_WRITTEN, *_FOLDERS):
            if (link := is_link_below(self.root, self.root / name)) is not None:
                raise self._refused(link)
        for folder in _FOLDERS:
            path = self.root / folder
            if path.is_dir():
                for entry in sorted(path.iterdir()):
                    if entry.is_symlink():
                        raise self._refused(entry)

    def note_failure(self, error: OSError) -> None:
        """Keep ``error`` as :attr:`failure` if it would repeat (or is a refused link)."""
        if repeats(error) or link_refused(error):
            with self._lock:
                self.failure = self.failure or error

    def failure_error(self, *, not_started: int | None, cut_short: int = 0) -> HarecapError:
        """The error that ends a run stopped by :attr:`failure` (exit 3; 2 for a link).

        ``not_started`` episodes were not scheduled (``None``: the run stopped before it
        scheduled any); ``cut_short`` episodes ended in an error after the failure and got no
        row (a resume plays them again).
        """
        error = self.failure
        assert error is not None
        if link_refused(error):
            return self._refused(Path(error.filename or self.root))
        cut = f", {cut_short} cut short by it (played again on resume)" if cut_short else ""
        started = "none played" if not_started is None else f"{not_started} episodes not started"
        return WriteFailed(
            f"stopped: writing {error.filename or self.root} failed ({error.strerror}); "
            f"{started}{cut}. Finished episodes are kept in "
            f"{self.root}: free space on its disk (or fix the file system), then rerun the same "
            "command to resume"
        )

    def _refused(self, link: Path) -> LinkRefused:
        return LinkRefused(
            f"{link} is a symbolic link inside the run directory {self.root}; a run never "
            "writes through links: replace it with the file or folder itself (or remove it), "
            "or play into another directory with -o"
        )

    def _open(self, path: Path, flags: int) -> int:
        try:
            return open_inside(self.root, self.relative(path), flags)
        except OSError as e:
            if link_refused(e):
                raise self._refused(Path(e.filename or path)) from None
            raise

    # -- manifest ------------------------------------------------------------------------------

    def read_manifest(self) -> Manifest | None:
        """The manifest, or ``None`` when the directory holds no run yet."""
        data = self._read_bytes(self.manifest_path)
        if data is None:
            return None
        try:
            return Manifest.model_validate_json(data.decode("utf-8"))
        except (ValidationError, UnicodeDecodeError) as e:
            raise ConfigError(f"{self.manifest_path}: not a harecap run manifest ({e})") from None

    def write_manifest(self, manifest: Manifest) -> None:
        """Replace the manifest atomically."""
        text = json.dumps(manifest.model_dump(mode="json"), indent=2, sort_keys=False) + "\n"
        self._write_atomic(self.manifest_path, text.encode("utf-8"))

    # -- results -------------------------------------------------------------------------------

    def read_results(self) -> dict[tuple[str, int], EpisodeResult]:
        """The latest valid row per episode (damaged rows and a torn last row are left out).

        :meth:`scan_results` says what was left out; a run rebuilds a damaged table from the
        trajectories before it plays (:meth:`rebuild_results`).
        """
        return self.scan_results().latest

    def scan_results(self) -> ResultsScan:
        """Every valid row of ``results.jsonl`` and what is wrong with the other lines.

        Raises:
            LinkRefused: ``results.jsonl`` is a symbolic link (it is not read).
        """
        data = self._read_bytes(self.results_path)
        if data is None:
            return ResultsScan(rows=(), problems=())
        *lines, tail = data.split(b"\n")
        rows: list[EpisodeResult] = []
        problems: list[str] = []
        for number, line in enumerate(lines, start=1):
            if line.strip():
                row = parse_row(line)
                if isinstance(row, EpisodeResult):
                    rows.append(row)
                else:
                    problems.append(f"line {number} {row}")
        if tail.strip():  # the writer stopped mid-row
            problems.append(f"line {len(lines) + 1} (the last) is torn (no end of line)")
        return ResultsScan(rows=tuple(rows), problems=tuple(problems))

    def rebuild_results(self, scan: ResultsScan) -> str:
        """Rewrite ``results.jsonl`` atomically from the trajectories; return what it did.

        The finished trajectories in ``episodes/`` are the source of truth: each gives its row.
        Of the old valid rows, ``not_run`` rows and rows of episodes whose trajectory could not
        be written (no episode file) are kept; a ``done`` or ``error`` row whose trajectory is
        missing or unfinished is dropped (a resume plays the episode). The old file is kept as
        ``damaged/results.<n>.jsonl``.
        """
        rebuilt = dict(scan.latest)
        from_files = self._finished_trajectories()
        for key, row in list(rebuilt.items()):
            if key in from_files:
                rebuilt[key] = from_files[key]
            elif row.status != "not_run" and row.episode_file:
                del rebuilt[key]
        for key, row in from_files.items():
            rebuilt.setdefault(key, row)
        kept = self._keep_damaged()
        text = "".join(row.model_dump_json() + "\n" for row in rebuilt.values())
        self._write_atomic(self.results_path, text.encode("utf-8"))
        dropped = len(scan.latest) - sum(key in rebuilt for key in scan.latest)
        return (
            f"{self.results_path}: {'; '.join(scan.problems)}. Rebuilt it from the trajectories "
            f"in {self.episodes_dir} ({len(from_files)} finished): {len(rebuilt)} rows, "
            f"{dropped} rows without a finished trajectory dropped (a resume plays them); the "
            f"old file is kept as {kept}"
        )

    def repair_results(self) -> None:
        """Cut a torn last line off ``results.jsonl`` so that appends start on a fresh line."""
        data = self._read_bytes(self.results_path)
        if data and not data.endswith(b"\n"):
            fd = self._open(self.results_path, os.O_RDWR)
            try:
                os.ftruncate(fd, data.rfind(b"\n") + 1)
                os.fsync(fd)
            finally:
                os.close(fd)

    def append_result(self, result: EpisodeResult) -> None:
        """Append one row, whole or not at all, and hand it to the operating system.

        The row goes in one write; if that fails the file is cut back to its last whole row
        (:func:`harecap.files.append_whole`). Like trajectory lines, rows are not fsync'ed: they
        survive the process being killed at any moment; after a crash of the machine itself, a
        row lost with the page cache is rebuilt from its trajectory on resume (if that
        survived) or the episode is played again.

        Raises:
            OSError: The row was not written (the file holds none of it, unless the error is a
                :class:`~harecap.files.PartialWrite`); ``filename`` is the results file.
            LinkRefused: ``results.jsonl`` is a symbolic link.
        """
        line = (result.model_dump_json() + "\n").encode("utf-8")
        try:
            with self._lock:
                fd = self._open(self.results_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
                try:
                    append_whole(fd, line)
                finally:
                    os.close(fd)
        except OSError as e:
            e.filename = str(self.results_path)
            self.note_failure(e)
            raise

    # -- trajectories --------------------------------------------------------------------------

    def recorder(self, task_id: str, sample_index: int = 0) -> JsonlRecorder:
        """A recorder of the episode's trajectory; its write failures are noted in the run.

        Raises:
            OSError: The file cannot be opened (a link: ``errno.ELOOP``).
        """
        path = self.episode_path(task_id, sample_index)
        try:
            return _RunRecorder(self, path)
        except OSError as e:
            self.note_failure(e)
            raise

    def write_episode(self, path: Path, text: str) -> None:
        """Write a whole trajectory file atomically (executors that get it at the end)."""
        try:
            write_atomic_bytes(path, text.encode("utf-8"), root=self.root)
        except OSError as e:
            self.note_failure(e)
            raise

    def set_aside(
        self, path: Path, *, folder: Literal["interrupted", "replaced", "damaged"]
    ) -> Path:
        """Move an episode file out of ``episodes/`` (never delete it); return its new path."""
        target_dir = self.root / folder
        if (link := is_link_below(self.root, target_dir)) is not None:
            raise self._refused(link)
        target_dir.mkdir(parents=True, exist_ok=True)
        stem = path.name.removesuffix(".jsonl")
        n = 1
        while (target := target_dir / f"{stem}.{n}.jsonl").exists() or target.is_symlink():
            n += 1
        path.replace(target)
        return target

    def _finished_trajectories(self) -> dict[tuple[str, int], EpisodeResult]:
        """The row of every finished trajectory in ``episodes/`` that is where its key says."""
        rows: dict[tuple[str, int], EpisodeResult] = {}
        if not self.episodes_dir.is_dir():
            return rows
        for path in sorted(self.episodes_dir.glob("*.jsonl")):
            if path.is_symlink() or not path.is_file():
                continue
            try:
                episode = read_episode(path)
            except (TrajectoryError, OSError):
                continue
            start, end = episode.start, episode.end
            if end is None or self.episode_path(start.task_id, start.sample_index) != path:
                continue
            row = EpisodeResult.of(
                start, end, episode_file=self.relative(path), deviations=_deviations(episode)
            )
            rows[row.key] = row
        return rows

    def _keep_damaged(self) -> Path:
        data = self._read_bytes(self.results_path) or b""
        folder = self.root / "damaged"
        n = 1
        while (target := folder / f"results.{n}.jsonl").exists() or target.is_symlink():
            n += 1
        self._write_atomic(target, data)
        return target

    def _read_bytes(self, path: Path) -> bytes | None:
        """The bytes of a file of the run (``None`` if missing), not read through a link."""
        try:
            fd = self._open(path, os.O_RDONLY)
        except (FileNotFoundError, NotADirectoryError):  # no run yet, or a file in the way
            return None
        with os.fdopen(fd, "rb") as f:
            return f.read()

    def _write_atomic(self, path: Path, data: bytes) -> None:
        try:
            write_atomic_bytes(path, data, root=self.root)
        except OSError as e:
            if link_refused(e):
                raise self._refused(Path(e.filename or path)) from None
            e.filename = e.filename or str(path)
            raise


_WRITTEN = ("manifest.json", "results.jsonl", "run.lock")
_FOLDERS = ("episodes", "interrupted", "replaced", "damaged")


def _deviations(episode: Episode) -> dict[str, int]:
    return dict(Counter(e.name for e in episode.events if isinstance(e, Deviation)))


class _RunRecorder(JsonlRecorder):
    """A trajectory recorder that notes its write failures in the run (so the run can stop)."""

    def __init__(self, run_dir: RunDir, path: Path) -> None:
        self._run_dir = run_dir
        super().__init__(path, root=run_dir.root)

    def record(self, event: Event) -> None:
        try:
            super().record(event)
        except OSError as e:
            self._run_dir.note_failure(e)
            raise


_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")
_MAX_NAME = 200


def episode_filename(task_id: str, sample_index: int = 0) -> str:
    """A portable file name for an episode: ``/`` becomes ``__``, other unsafe characters ``%XX``.

    Repetitions other than the first get an ``@<k>`` suffix. Over-long names are shortened and
    made unique with a hash of the id.

    >>> episode_filename("synchronous/0_cheese_sandwich/42")
    'synchronous__0_cheese_sandwich__42.jsonl'
    >>> episode_filename("a b/c", 2)
    'a%20b__c@2.jsonl'
    >>> episode_filename(".hidden")
    '%2Ehidden.jsonl'
    """
    parts = [_UNSAFE.sub(lambda m: f"%{ord(m.group()):02X}", part) for part in task_id.split("/")]
    name = "__".join(parts)
    if name.startswith("."):
        name = "%2E" + name[1:]
    if len(name) > _MAX_NAME:
        digest = hashlib.sha256(task_id.encode()).hexdigest()[:12]
        name = f"{name[: _MAX_NAME - 13]}-{digest}"
    suffix = f"@{sample_index}" if sample_index else ""
    return f"{name}{suffix}.jsonl"


def check_unique_filenames(keys: Iterable[tuple[str, int]]) -> None:
    """Refuse a selection in which two episodes would share one trajectory file.

    >>> check_unique_filenames([("a/b", 0), ("a__b", 0)])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    harecap.errors.ConfigError: task ids 'a/b' and 'a__b' map to the same episode file ...
    """
    seen: dict[str, str] = {}
    for task_id, sample_index in keys:
        name = episode_filename(task_id, sample_index)
        other = seen.setdefault(name, task_id)
        if other != task_id:
            raise ConfigError(
                f"task ids {other!r} and {task_id!r} map to the same episode file {name!r}; "
                "rename one of them"
            )
