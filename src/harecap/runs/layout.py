"""The run directory: where a run's manifest, results table and trajectories live.

```
<run dir>/
├── manifest.json        resolved config, config hash, versions, library hash, command lines
├── results.jsonl        one EpisodeResult per finished episode; append-only (latest line wins)
├── episodes/<id>.jsonl  the trajectory of one episode (trajectory format v1)
├── interrupted/         partial trajectories of killed episodes, moved aside before a redo
└── replaced/            finished trajectories replaced by ``--no-resume`` or ``--retry-errors``
```

Only ``manifest.json`` is ever rewritten, and always atomically (write a temporary file, then
rename). Everything else is appended to or moved, never edited in place, so a crash at any moment
leaves every finished episode intact.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from harecap.errors import ConfigError, TrajectoryError
from harecap.files import write_atomic
from harecap.trajectory import EpisodeEnd, EpisodeStart, Termination, read_text

ResultStatus = Literal["done", "error", "not_run"]
"""``done``: the episode ended for a reason of its own (success or not); ``error``: it raised an
unexpected exception (recorded with its traceback); ``not_run``: a run-level cap stopped the run
before the episode was scheduled (a resume runs it)."""

MANIFEST_FORMAT = 1


class EpisodeResult(BaseModel):
    """One row of ``results.jsonl``: the outcome and totals of one episode."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    task_id: str
    sample_index: int = 0
    """Which repetition of the task this is (0 unless the config asks for repeats)."""
    status: ResultStatus
    success: bool = False
    termination: Termination
    steps: int = 0
    n_calls: int = 0
    n_failed_calls: int = 0
    """Calls that got no reply (the trajectory's ``llm_error`` events)."""
    n_grounding_calls: int = 0
    """Strict leaf grounding calls (paper Figure 1)."""
    n_rule_fires: int = 0
    n_shortcuts: int = 0
    n_plan_reflexes: int = 0
    """DOWN calls replaced by a reused decomposition (plan reflexes)."""
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cached_tokens: int | None = None
    """Cached prompt tokens as the server reported them; ``None``: not reported."""
    reasoning_tokens: int | None = None
    local_prompt_tokens: int | None = None
    n_local_usage_calls: int = 0
    """Calls whose server sent no usage: their tokens above are the local tokenizer's count."""
    local_usage_tokens: int = 0
    """The prompt plus completion tokens of those calls (part of the totals above)."""
    n_unmetered_calls: int = 0
    """Calls with no usage and no local count: they add 0 tokens to the totals."""
    wall_s: float = 0.0
    episode_file: str = ""
    """The trajectory, relative to the run directory (empty for ``not_run``)."""
    error: str | None = None
    deviations: dict[str, int] = Field(default_factory=dict)
    """How often the agent deviated from the official code, by deviation name."""

    @property
    def key(self) -> tuple[str, int]:
        """``(task_id, sample_index)``: what identifies an episode within a run."""
        return (self.task_id, self.sample_index)

    @property
    def total_tokens(self) -> int:
        """Prompt plus completion tokens."""
        return self.prompt_tokens + self.completion_tokens

    @property
    def finished(self) -> bool:
        """True for ``done`` and ``error``: a resume does not run it again (by default)."""
        return self.status != "not_run"

    @classmethod
    def of(
        cls,
        start: EpisodeStart,
        end: EpisodeEnd,
        *,
        episode_file: str,
        deviations: Mapping[str, int] | None = None,
    ) -> EpisodeResult:
        """The row of a finished trajectory (its first and last events, its deviation counts)."""
        return cls(
            task_id=start.task_id,
            sample_index=start.sample_index,
            status="error" if end.termination == "error" else "done",
            success=end.success,
            termination=end.termination,
            steps=end.steps,
            n_calls=end.n_calls,
            n_failed_calls=end.n_failed_calls,
            n_grounding_calls=end.n_grounding_calls,
            n_rule_fires=end.n_rule_fires,
            n_shortcuts=end.n_shortcuts,
            n_plan_reflexes=end.n_plan_reflexes,
            prompt_tokens=end.usage.prompt_tokens,
            completion_tokens=end.usage.completion_tokens,
            cached_tokens=end.usage.cached_tokens,
            reasoning_tokens=end.usage.reasoning_tokens,
            local_prompt_tokens=end.local_prompt_tokens,
            n_local_usage_calls=end.n_local_usage_calls,
            local_usage_tokens=end.local_usage_tokens,
            n_unmetered_calls=end.n_unmetered_calls,
            wall_s=end.wall_s,
            episode_file=episode_file,
            error=end.error,
            deviations=dict(deviations or {}),
        )


class Session(BaseModel):
    """One invocation of ``harecap run`` on a run directory (the first, or a resume)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    started_at: str
    """ISO 8601 time, UTC."""
    command: list[str] = Field(default_factory=list)
    """The command line (``sys.argv``) or a description of the caller."""
    selection: dict[str, Any] = Field(default_factory=dict)
    """The task selection and workers of this session (they may differ between sessions)."""


class Manifest(BaseModel):
    """``manifest.json``: everything needed to know what a run is and to redo it."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    format: Literal[1] = 1
    config: dict[str, Any]
    """The full resolved config of the latest session."""
    config_hash: str
    """Hash of the parts of the config that change results (see ``harecap.config``)."""
    versions: dict[str, str] = Field(default_factory=dict)
    """harecap, python and key packages."""
    library_hash: str | None = None
    """SHA-256 of the rule library file, when the grounder uses one."""
    started_at: str
    sessions: list[Session] = Field(default_factory=list)


class RunDir:
    """Paths and files of one run directory; appends to ``results.jsonl`` are thread-safe."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._lock = threading.Lock()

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

    # -- manifest ------------------------------------------------------------------------------

    def read_manifest(self) -> Manifest | None:
        """The manifest, or ``None`` when the directory holds no run yet."""
        if not self.manifest_path.exists():
            return None
        try:
            return Manifest.model_validate_json(self.manifest_path.read_text(encoding="utf-8"))
        except ValidationError as e:
            raise ConfigError(f"{self.manifest_path}: not a harecap run manifest ({e})") from None

    def write_manifest(self, manifest: Manifest) -> None:
        """Replace the manifest atomically."""
        text = json.dumps(manifest.model_dump(mode="json"), indent=2, sort_keys=False) + "\n"
        write_atomic(self.manifest_path, text)

    # -- results -------------------------------------------------------------------------------

    def read_results(self) -> dict[tuple[str, int], EpisodeResult]:
        """The latest row per episode. A torn last line (the writer was killed) is ignored."""
        if not self.results_path.exists():
            return {}
        *lines, tail = read_text(self.results_path, what="results table").split("\n")
        latest: dict[tuple[str, int], EpisodeResult] = {}
        for number, line in enumerate(lines, start=1):
            if line.strip():
                result = _parse_result(line, where=f"{self.results_path}:{number}")
                latest[result.key] = result
        del tail  # an unterminated last line was being written when the process died
        return latest

    def repair_results(self) -> None:
        """Cut a torn last line off ``results.jsonl`` so that appends start on a fresh line."""
        path = self.results_path
        if not path.exists():
            return
        data = path.read_bytes()
        if data and not data.endswith(b"\n"):
            with path.open("r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)
                f.flush()
                os.fsync(f.fileno())

    def append_result(self, result: EpisodeResult) -> None:
        """Append one row and hand it to the operating system before returning.

        Like trajectory lines, rows are flushed but not fsync'ed: they survive the process being
        killed at any moment; after a crash of the machine itself, a row lost with the page
        cache is rebuilt from its trajectory on resume (if that survived) or the episode is
        played again.
        """
        line = result.model_dump_json() + "\n"
        with self._lock:
            self.root.mkdir(parents=True, exist_ok=True)
            with self.results_path.open("a", encoding="utf-8") as f:
                f.write(line)

    # -- trajectories --------------------------------------------------------------------------

    def set_aside(self, path: Path, *, folder: Literal["interrupted", "replaced"]) -> Path:
        """Move an episode file out of ``episodes/`` (never delete it); return its new path."""
        target_dir = self.root / folder
        target_dir.mkdir(parents=True, exist_ok=True)
        stem = path.name.removesuffix(".jsonl")
        n = 1
        while (target := target_dir / f"{stem}.{n}.jsonl").exists():
            n += 1
        path.replace(target)
        return target


def _parse_result(line: str, *, where: str) -> EpisodeResult:
    try:
        return EpisodeResult.model_validate_json(line)
    except ValidationError as e:
        raise TrajectoryError(f"{where}: invalid results row: {e}") from None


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
