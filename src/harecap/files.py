"""Safe file I/O: atomic writes and JSON decoding of text nobody here controls.

An atomic write leaves a reader, or a crash, the old file or the new one, never a mix; the
decoder turns every way a hostile text can fail into one error type.
"""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path
from typing import Any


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


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically; see :func:`write_atomic_bytes`."""
    write_atomic_bytes(path, text.encode("utf-8"))


def write_atomic_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never a mix.

    The bytes go to a hidden file beside ``path``, are flushed to disk and then renamed over
    ``path``; if anything fails on the way, the hidden file is removed and ``path`` is untouched.

    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> write_atomic(folder / "a.txt", "new")
    >>> (folder / "a.txt").read_text(), sorted(p.name for p in folder.iterdir())
    ('new', ['a.txt'])
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with tmp.open("wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
