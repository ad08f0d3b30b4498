"""Download the pinned upstream Robotouille files, verified by sha256, written atomically.

Each file of :data:`~harecap.envs.robotouille.datafiles.FILES` is fetched from
``<base URL>/<path>`` (default: raw GitHub files of the pinned commit), checked against its
sha256, and written next to its final place before an atomic ``os.replace``. A file already
present with the right hash is kept as is.
"""

from __future__ import annotations

import hashlib
import os
import urllib.error
import urllib.request
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from harecap.envs.datadir import user_cache_dir
from harecap.envs.robotouille.datafiles import BASE_URL_ENV, DEFAULT_BASE_URL, FILES
from harecap.errors import DataNotFoundError, HarecapError
from harecap.files import write_atomic_bytes

TIMEOUT_S = 30.0


class FetchError(HarecapError):
    """A download failed or a file did not match its pinned sha256."""


@dataclass(frozen=True, slots=True)
class FetchReport:
    """What :func:`fetch_robotouille` did."""

    target: Path
    downloaded: tuple[str, ...]
    kept: tuple[str, ...]
    """Files already present with the right hash."""


def default_target() -> Path:
    """Where the data goes without ``--data-dir``: the user cache's ``robotouille/``."""
    return user_cache_dir() / "robotouille"


def base_url(explicit: str | None = None) -> str:
    """``explicit``, else ``$HARECAP_ROBOTOUILLE_BASE_URL``, else the pinned GitHub commit."""
    return (explicit or os.environ.get(BASE_URL_ENV) or DEFAULT_BASE_URL).rstrip("/")


def fetch_robotouille(
    target: Path | None = None,
    *,
    url: str | None = None,
    files: Mapping[str, str] = FILES,
    timeout_s: float = TIMEOUT_S,
) -> FetchReport:
    """Download every pinned file into ``target`` (default: the user cache).

    Args:
        target: The data folder to fill (laid out like the upstream checkout).
        url: Base URL; ``<url>/<path>`` must serve each file (see :func:`base_url`).
        files: Path -> sha256 of the files to fetch.
        timeout_s: Per-request timeout.

    Raises:
        FetchError: a request failed or a file's sha256 differs; nothing is written for it.
    """
    root = target or default_target()
    base = base_url(url)
    downloaded: list[str] = []
    kept: list[str] = []
    for path, digest in files.items():
        dest = root / path
        if dest.is_file() and _sha256(dest.read_bytes()) == digest:
            kept.append(path)
            continue
        data = _download(f"{base}/{path}", timeout_s)
        actual = _sha256(data)
        if actual != digest:
            raise FetchError(
                f"{base}/{path}: sha256 {actual} does not match the pinned {digest}; the "
                "server does not hold the pinned upstream file (check the base URL)"
            )
        _write_atomic(dest, data)
        downloaded.append(path)
    return FetchReport(root, tuple(downloaded), tuple(kept))


def verify_robotouille(root: Path, files: Mapping[str, str] = FILES) -> list[str]:
    """Paths under ``root`` that are missing or differ from their pinned sha256."""
    bad = []
    for path, digest in files.items():
        dest = root / path
        if not dest.is_file() or _sha256(dest.read_bytes()) != digest:
            bad.append(path)
    return bad


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _download(url: str, timeout_s: float) -> bytes:
    if not url.startswith(("https://", "http://")):
        raise FetchError(f"{url}: unsupported URL scheme (use https://)")
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as response:
            data: bytes = response.read()
            return data
    except urllib.error.HTTPError as e:
        raise FetchError(f"{url}: HTTP {e.code} {e.reason}") from None
    except (urllib.error.URLError, TimeoutError, OSError) as e:
        raise FetchError(f"{url}: download failed ({e})") from None


def _write_atomic(dest: Path, data: bytes) -> None:
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise DataNotFoundError(f"{dest.parent}: cannot create the data folder ({e})") from None
    write_atomic_bytes(dest, data)
