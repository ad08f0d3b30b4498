"""Where benchmark data lives.

An explicit ``--data-dir``, an environment variable, or the user cache folder, in that order.
Data is never shipped in the package.
"""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path

from harecap.errors import DataNotFoundError


def user_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/harecap`` (``~/.cache/harecap`` by default)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "harecap"


def resolve_data_dir(
    name: str,
    explicit: Path | None,
    *,
    env_vars: Sequence[str],
    marker: str,
    fetch_hint: str,
) -> Path:
    """Find the data folder of benchmark ``name`` and check it holds ``marker``.

    Candidates, first found wins: ``explicit``; each variable of ``env_vars`` (a value may point
    at the benchmark folder itself or at a folder holding ``<name>/``); the user cache folder's
    ``<name>/``. ``fetch_hint`` tells the user how to get the data when none has it.
    """
    candidates: list[tuple[str, Path]] = []
    if explicit is not None:
        candidates.append(("--data-dir", explicit))
    for var in env_vars:
        value = os.environ.get(var)
        if value:
            candidates.extend([(f"${var}", Path(value)), (f"${var}/{name}", Path(value) / name)])
    candidates.append(("the user cache", user_cache_dir() / name))
    for _, path in candidates:
        if (path / marker).exists():
            return path
    if explicit is not None:
        raise DataNotFoundError(
            f"the data folder {explicit} (--data-dir or env.data_dir) holds no {name} data "
            f"(expected {explicit / marker}). Point it at a folder laid out like the upstream "
            f"checkout, or {fetch_hint}."
        )
    looked = ", ".join(f"{label} ({path})" for label, path in candidates)
    raise DataNotFoundError(
        f"no {name} data found (looked in {looked}). Either pass --data-dir DIR (or set "
        f"{' or '.join(env_vars)}) to a folder holding {marker}, or {fetch_hint}."
    )


def write_folder_once(root: Path, files: Mapping[str, bytes]) -> Path:
    """Write ``files`` (relative path -> bytes) as the folder ``root``, unless it exists.

    The files go into a temporary folder next to ``root`` that is then renamed, so ``root`` is
    complete or absent; when another process wins the race, its identical folder is kept.
    """
    if root.is_dir():
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    scratch = root.parent / f".{root.name}.{os.getpid()}.{uuid.uuid4().hex}"
    for path, data in files.items():
        (scratch / path).parent.mkdir(parents=True, exist_ok=True)
        (scratch / path).write_bytes(data)
    try:
        scratch.rename(root)
    except OSError:
        shutil.rmtree(scratch, ignore_errors=True)
        if not root.is_dir():
            raise
    return root
