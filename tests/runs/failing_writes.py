"""Make real writes fail: an ``OSError`` at the one ``os.write`` seam of :mod:`harecap.files`."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

import harecap.files


def fail_writes(
    monkeypatch: pytest.MonkeyPatch,
    error: OSError,
    *,
    to: Callable[[str, bytes], bool],
    after_bytes: int = 0,
) -> list[str]:
    """Fail with ``error`` every write that ``to`` accepts (it gets the file's path and bytes).

    With ``after_bytes``, the first such write writes that many bytes first (a short write, as
    a disk does when it fills up mid-line). Returns the paths whose writes failed.
    """
    failed: list[str] = []
    real = os.write

    cut_short: list[str] = []  # the path of a short write: the rest of that line fails

    def write(fd: int, data: bytes) -> int:
        path = str(Path(f"/proc/self/fd/{fd}").readlink())
        if path in cut_short:
            cut_short.remove(path)
        elif not to(path, data):
            return real(fd, data)
        elif after_bytes and not failed and len(data) > after_bytes:
            cut_short.append(path)
            return real(fd, data[:after_bytes])
        failed.append(path)
        raise error

    monkeypatch.setattr(harecap.files, "_write", write)
    return failed
