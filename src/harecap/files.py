"""Safe file I/O: atomic writes, whole-line appends, no links followed, hostile JSON decoded.

* :func:`write_atomic` replaces a file so that a reader, or a crash, sees the old file or the
  new one, never a mix.
* :func:`open_inside` opens a file below a folder without following a symbolic link on the way
  (the folders between, or the file itself): a planted link cannot send a write elsewhere.
* :func:`append_whole` appends one line in one write, or nothing: on a failed or short write the
  file is cut back to where it was.
* :func:`repeats` tells the write failures that the next write would hit as well (a full disk,
  a read-only file system) from those of one file.
* :func:`loads_json` turns every way a hostile text can fail to decode into one error type.

Every write failure is an :class:`OSError`; a refused link is one with ``errno.ELOOP`` and the
link's path as its ``filename``.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import stat
import threading
from collections.abc import Callable
from pathlib import Path, PurePosixPath
from typing import Any

REPEATING_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO, errno.EFBIG})
"""Write failures of the file system rather than of one file: the next write fails too."""

_write: Callable[[int, bytes], int] = os.write
"""The one call that writes bytes (a seam: tests replace it to fail a write)."""


class JSONTextError(ValueError):
    """Text that :func:`loads_json` rejects: ``msg`` says why, ``lineno``/``colno`` where."""

    def __init__(self, msg: str, lineno: int | None = None, colno: int | None = None) -> None:
        where = "" if lineno is None else f" at line {lineno} column {colno}"
        super().__init__(f"{msg}{where}")
        self.msg = msg
        self.lineno = lineno
        self.colno = colno


def loads_json(text: str | bytes) -> Any:
    """``json.loads`` for text nobody here controls: every rejection is a :class:`JSONTextError`.

    Besides syntax errors this covers nesting too deep for the decoder (``RecursionError``) and
    integer literals past Python's digit limit (``ValueError``), which ``json.loads`` raises as
    other exceptions.

    >>> loads_json('{"a": [1]}')
    {'a': [1]}
    >>> loads_json("[" * 100_000)
    Traceback (most recent call last):
    ...
    harecap.files.JSONTextError: nested too deeply
    >>> loads_json("9" * 5000)
    Traceback (most recent call last):
    ...
    harecap.files.JSONTextError: an integer literal has too many digits
    """
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise JSONTextError(e.msg, e.lineno, e.colno) from None
    except RecursionError:
        raise JSONTextError("nested too deeply") from None
    except UnicodeDecodeError as e:
        raise JSONTextError(f"not UTF-8 text (byte {e.start})") from None
    except ValueError as e:
        digits = "integer string conversion" in str(e)
        raise JSONTextError(
            "an integer literal has too many digits" if digits else str(e)
        ) from None


def repeats(error: OSError) -> bool:
    """True when ``error`` would come back on the next write (disk full, read-only, I/O error).

    >>> repeats(OSError(errno.ENOSPC, "No space left on device")), repeats(FileNotFoundError())
    (True, False)
    """
    return error.errno in REPEATING_ERRNOS


def link_refused(error: OSError) -> bool:
    """True when ``error`` is a link that :func:`open_inside` refused to follow."""
    return error.errno == errno.ELOOP


def write_atomic(path: Path, text: str, *, root: Path | None = None) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically; see :func:`write_atomic_bytes`."""
    write_atomic_bytes(path, text.encode("utf-8"), root=root)


def write_atomic_bytes(path: Path, data: bytes, *, root: Path | None = None) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never a mix.

    The bytes go to a hidden file beside ``path``, are flushed to disk and then renamed over
    ``path``; if anything fails on the way, the hidden file is removed and ``path`` is untouched.
    The hidden file is never opened through a link, and the rename replaces a link at ``path``
    rather than the file it points to. With ``root``, no folder between ``root`` and ``path``
    may be a link either (``path`` must lie below ``root``).

    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> write_atomic(folder / "a.txt", "new")
    >>> (folder / "a.txt").read_text(), sorted(p.name for p in folder.iterdir())
    ('new', ['a.txt'])
    """
    if root is None:
        path.parent.mkdir(parents=True, exist_ok=True)
        base, relative = path.parent, PurePosixPath(path.name)
    else:
        base, relative = root, PurePosixPath(path.relative_to(root).as_posix())
    tmp_name = f".{relative.name}.{os.getpid()}.{threading.get_ident()}.tmp"
    folder = open_folder(base, relative.parent)
    try:
        fd = os.open(tmp_name, _CREATE | os.O_WRONLY | os.O_TRUNC, 0o644, dir_fd=folder)
        try:
            try:
                _write_all(fd, data)
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp_name, relative.name, src_dir_fd=folder, dst_dir_fd=folder)
        except BaseException:
            _unlink_quietly(tmp_name, folder)
            raise
    finally:
        os.close(folder)


def open_inside(root: Path, relative: str, flags: int, mode: int = 0o644) -> int:
    """Open ``root/relative`` (``/``-separated) following no link below ``root``; a descriptor.

    With ``os.O_CREAT`` in ``flags``, missing folders on the way are created. ``root`` itself
    may be a link (it is the caller's choice of folder).

    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> (folder / "elsewhere.txt").write_text("keep")
    4
    >>> (folder / "link.txt").symlink_to(folder / "elsewhere.txt")
    >>> open_inside(folder, "link.txt", os.O_WRONLY | os.O_APPEND)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    OSError: [Errno 40] a symbolic link; refusing to write through it: '.../link.txt'

    Raises:
        OSError: ``errno.ELOOP`` (with the link's path) for a link on the way; any error of
            opening the file.
    """
    path = PurePosixPath(relative)
    folder = open_folder(root, path.parent, make=bool(flags & os.O_CREAT))
    try:
        return os.open(path.name, flags | _NO_FOLLOW, mode, dir_fd=folder)
    except OSError as e:
        raise _explained(e, root / relative, path.name, folder) from None
    finally:
        os.close(folder)


def open_folder(root: Path, relative: PurePosixPath | str, *, make: bool = True) -> int:
    """A descriptor of the folder ``root/relative``, reached through no link below ``root``.

    With ``make``, missing folders (``root`` included) are created.

    Raises:
        OSError: ``errno.ELOOP`` (with the link's path) for a link on the way.
    """
    if make:
        root.mkdir(parents=True, exist_ok=True)
    fd = os.open(root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    reached = root
    try:
        for name in PurePosixPath(relative).parts:
            reached = reached / name
            if make:
                with contextlib.suppress(FileExistsError):
                    os.mkdir(name, 0o777, dir_fd=fd)
            try:
                inner = os.open(name, os.O_RDONLY | os.O_DIRECTORY | _NO_FOLLOW, dir_fd=fd)
            except OSError as e:
                raise _explained(e, reached, name, fd) from None
            os.close(fd)
            fd = inner
    except BaseException:
        os.close(fd)
        raise
    return fd


def is_link_below(root: Path, path: Path) -> Path | None:
    """The first link on the way from ``root`` (excluded) to ``path`` (included), or ``None``.

    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> is_link_below(folder, folder / "a" / "b.txt") is None
    True
    """
    reached = root
    for name in path.relative_to(root).parts:
        reached = reached / name
        try:
            if stat.S_ISLNK(os.lstat(reached).st_mode):
                return reached
        except (FileNotFoundError, NotADirectoryError):  # not there (yet)
            return None
    return None


def append_whole(fd: int, data: bytes) -> None:
    """Append ``data`` (one line) to the end of ``fd`` whole, or leave the file as it was.

    The line goes in one write; a short write is finished (or fails with the real error) and
    on any failure the file is cut back to its size before the call.

    Raises:
        OSError: The write failed; the file holds none of ``data`` (``filename`` unset).
        PartialWrite: The write failed and so did cutting the file back: part of ``data`` may
            be left at its end.
    """
    size = os.lseek(fd, 0, os.SEEK_END)
    try:
        _write_all(fd, data)
    except OSError as e:
        try:
            os.ftruncate(fd, size)
        except OSError as cut:
            raise PartialWrite(
                e.errno, f"{e.strerror}; cutting the partial line off failed too ({cut.strerror})"
            ) from None
        raise


class PartialWrite(OSError):
    """A failed append that could not be undone: part of the line may be in the file."""


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        written = _write(fd, bytes(view))
        if written <= 0:
            raise OSError(errno.EIO, "the write wrote nothing")
        view = view[written:]


_NO_FOLLOW = os.O_NOFOLLOW | os.O_CLOEXEC
_CREATE = os.O_CREAT | _NO_FOLLOW


def _explained(error: OSError, path: Path, name: str, folder: int) -> OSError:
    """``error`` with ``path`` as its file; a link (ELOOP, or ENOTDIR on a link) as ELOOP."""
    try:
        link = stat.S_ISLNK(os.lstat(name, dir_fd=folder).st_mode)
    except OSError:
        link = False
    if link or error.errno == errno.ELOOP:
        return OSError(errno.ELOOP, "a symbolic link; refusing to write through it", str(path))
    return OSError(error.errno, error.strerror, str(path))


def _unlink_quietly(name: str, folder: int) -> None:
    with contextlib.suppress(OSError):
        os.unlink(name, dir_fd=folder)
