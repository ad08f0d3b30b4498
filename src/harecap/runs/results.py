"""A run's records: the results row of an episode, the manifest, and reading rows back."""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from harecap.trajectory import (
    EpisodeCounts,
    EpisodeEnd,
    EpisodeStart,
    Termination,
    local_usage,
)

ResultStatus = Literal["done", "error", "not_run"]
"""``done``: the episode ended for a reason of its own (success or not); ``error``: it raised an
unexpected exception (recorded with its traceback); ``not_run``: a run-level cap stopped the run
before the episode was scheduled (a resume runs it)."""

MANIFEST_FORMAT = 1


class _ResultHead(BaseModel):
    """The fields of a results row that come before its counters."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    task_id: str
    sample_index: int = 0
    """Which repetition of the task this is (0 unless the config asks for repeats)."""
    status: ResultStatus
    success: bool = False
    termination: Termination
    steps: int = 0


class EpisodeResult(EpisodeCounts, _ResultHead):
    """One row of ``results.jsonl``: the outcome and totals of one episode.

    Its counters are the trajectory's :class:`~harecap.trajectory.EpisodeCounts`, copied from
    ``episode_end``.
    """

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
            **end.counts(),
            prompt_tokens=end.usage.prompt_tokens,
            completion_tokens=end.usage.completion_tokens,
            cached_tokens=end.usage.cached_tokens,
            reasoning_tokens=end.usage.reasoning_tokens,
            local_prompt_tokens=end.local_prompt_tokens,
            **local_usage(end),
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


@dataclass(frozen=True, slots=True)
class ResultsScan:
    """What :meth:`RunDir.scan_results` found: the valid rows in file order, and the problems."""

    rows: tuple[EpisodeResult, ...]
    problems: tuple[str, ...]
    """One phrase per bad line: ``line 3 is not JSON``, ``line 9 (the last) is torn ...``."""

    @property
    def latest(self) -> dict[tuple[str, int], EpisodeResult]:
        """The latest valid row per episode."""
        return {row.key: row for row in self.rows}


def parse_row(line: bytes) -> EpisodeResult | str:
    r"""One results row, or what is wrong with the line (a phrase that quotes none of it).

    >>> parse_row(b'{"task_id": "t", "status": "done", "termination": "goal"}').task_id
    't'
    >>> parse_row(b"\xff"), parse_row(b"{"), parse_row(b"NaN")
    ('is not UTF-8 text', 'is not JSON', 'is not JSON')
    >>> parse_row(b'{"task_id": "t", "status": "won", "termination": "goal"}')
    "is not a results row (field 'status': Input should be 'done', 'error' or 'not_run')"
    >>> parse_row(b'{"task_id": "t", "status": "done", "termination": "goal", '
    ...           b'"episode_file": "/dev/zero"}')
    "is not a results row (field 'episode_file': not a file in episodes/)"
    """
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError:
        return "is not UTF-8 text"
    try:
        data = json.loads(text, parse_constant=_no_constant)
    except (ValueError, RecursionError):
        return "is not JSON"
    try:
        row = EpisodeResult.model_validate(data)
    except ValidationError as e:
        first = e.errors(include_url=False, include_input=False)[0]
        field = ".".join(str(part) for part in first["loc"]) or "the row"
        return f"is not a results row (field {field!r}: {first['msg']})"
    if row.episode_file and not _EPISODE_FILE.fullmatch(row.episode_file):
        return "is not a results row (field 'episode_file': not a file in episodes/)"
    return row


_EPISODE_FILE = re.compile(r"episodes/[^/.\x00][^/\x00]*\.jsonl")
"""What a row's ``episode_file`` may be: a trajectory of ``episodes/`` (readers open it)."""


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not JSON")
