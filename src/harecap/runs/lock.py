"""One writer per run directory: ``run.lock`` names the process playing it.

Two sessions on one run directory would both play every pending episode (twice the model cost)
and append duplicate result rows. :func:`run_lock` creates ``run.lock`` atomically with the
process id, host and start time, and removes it when the session ends; a second session is
refused with the first one's pid and host. A lock left by a process that died on this host is
taken over with a warning; one from another host is reported with how to remove it.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

from harecap.errors import ConfigError, LinkRefused
from harecap.files import append_whole, link_refused, open_inside

_log = logging.getLogger(__name__)

LOCK_NAME = "run.lock"


class RunLocked(ConfigError):
    """Another live process holds the run directory."""


@contextmanager
def run_lock(root: Path) -> Iterator[Path]:
    """Hold ``root/run.lock`` for the duration of the ``with`` block.

    Raises:
        RunLocked: Another process (alive, or on another host) holds the directory.
    """
    path = root / LOCK_NAME
    _acquire(path)
    try:
        yield path
    finally:
        path.unlink(missing_ok=True)


def _acquire(path: Path) -> None:
    record = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "started_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": sys.argv,
    }
    for _ in range(3):
        if _create(path, json.dumps(record) + "\n"):
            return
        holder = _read(path)
        if holder is None:  # removed meanwhile, or torn: try again
            continue
        if not _is_stale(holder):
            raise RunLocked(
                f"{path.parent} is being played by process {holder.get('pid')} on "
                f"{holder.get('host')} (since {holder.get('started_at')}); wait for it to end, "
                "or play into another directory with -o. If that process is gone, delete "
                f"{path}"
            )
        _log.warning(
            "%s: taking over the lock of process %s, which is no longer running",
            path, holder.get("pid"),
        )  # fmt: skip
        path.unlink(missing_ok=True)
    raise RunLocked(f"{path}: cannot take the run lock; delete the file if no run is using it")


def _create(path: Path, text: str) -> bool:
    """Create ``path`` holding ``text``, atomically; False when it already exists."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.unlink(missing_ok=True)  # left by a process of the same pid that died
    fd = open_inside(path.parent, tmp.name, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
    try:
        append_whole(fd, text.encode("utf-8"))
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        os.close(fd)
    try:
        os.link(tmp, path)  # fails if the lock exists; never shows a half-written lock
        return True
    except FileExistsError:
        return False
    finally:
        tmp.unlink(missing_ok=True)


def _read(path: Path) -> dict[str, object] | None:
    try:
        with os.fdopen(open_inside(path.parent, path.name, os.O_RDONLY), "rb") as f:
            data = json.loads(f.read().decode("utf-8"))
    except FileNotFoundError:
        return None
    except OSError as e:
        if link_refused(e):
            raise LinkRefused(
                f"{path} is a symbolic link; a run never writes through links: remove it"
            ) from None
        return {"pid": "?", "host": "?", "started_at": "?", "torn": True}
    except ValueError:  # torn, or not UTF-8
        return {"pid": "?", "host": "?", "started_at": "?", "torn": True}
    return data if isinstance(data, dict) else {"pid": "?", "host": "?", "torn": True}


def _is_stale(holder: dict[str, object]) -> bool:
    """True when the holder ran on this host and its process is gone."""
    pid = holder.get("pid")
    if holder.get("host") != socket.gethostname() or not isinstance(pid, int):
        return False
    if pid == os.getpid():
        return False  # this very process holds it (a second session in another thread)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False  # alive, another user's
    return False
