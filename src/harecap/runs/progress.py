"""Live totals of a run, and the protocol a progress display implements.

The runner keeps one :class:`RunMeter` per run; every model call and every finished episode
updates it, and each update is passed to the :class:`Progress` given to ``run_suite`` (the CLI
passes a rich progress bar; library callers pass nothing or their own).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, replace
from typing import Protocol

from harecap.core import Usage
from harecap.runs.results import EpisodeResult


@dataclass(frozen=True, slots=True, kw_only=True)
class RunTotals:
    """A snapshot of a run's progress (episodes resumed from an earlier session included)."""

    total: int = 0
    """Episodes selected for this run."""
    finished: int = 0
    """Episodes done or errored (resumed ones included)."""
    resumed: int = 0
    """Episodes already finished by an earlier session and skipped."""
    successes: int = 0
    errors: int = 0
    not_run: int = 0
    """Episodes a run-level cap kept from being scheduled."""
    calls: int = 0
    """Model calls so far, in finished and running episodes."""
    tokens: int = 0
    """Prompt plus completion tokens so far."""

    @property
    def left(self) -> int:
        """Episodes not finished yet (``not_run`` ones included: a resume plays them).

        >>> RunTotals(total=10, finished=3).left
        7
        """
        return self.total - self.finished

    @property
    def success_rate(self) -> float:
        """Successes over finished episodes (0 when none finished).

        >>> RunTotals(finished=4, successes=3).success_rate
        0.75
        """
        return self.successes / self.finished if self.finished else 0.0


def counts_line(totals: RunTotals) -> str:
    """Done, solved, errored and left episodes, each counted once.

    >>> counts_line(RunTotals(total=10, finished=3, successes=1, errors=2))
    'done 3/10 · solved 1 (33.3%) · errors 2 · left 7'
    """
    rate = f" ({100 * totals.success_rate:.1f}%)" if totals.finished else ""
    return (
        f"done {totals.finished}/{totals.total} · solved {totals.successes}{rate} · "
        f"errors {totals.errors} · left {totals.left}"
    )


def resume_line(totals: RunTotals) -> str | None:
    """What a resumed run found (``None`` when no episode was done before).

    >>> resume_line(RunTotals(total=10, finished=3, resumed=3, successes=1, errors=2))
    'resuming: 3 episodes already done (1 solved, 2 errors); 7 left to play'
    """
    if not totals.resumed:
        return None
    return (
        f"resuming: {totals.resumed} episodes already done ({totals.successes} solved, "
        f"{totals.errors} errors); {totals.total - totals.resumed} left to play"
    )


class Progress(Protocol):
    """Receives the run's totals as they change; called from worker threads."""

    def start(self, totals: RunTotals) -> None: ...
    def update(self, totals: RunTotals) -> None: ...
    def stop(self, totals: RunTotals) -> None: ...


class CallMeter(Protocol):
    """Counts the model calls of running episodes: the run's meter, or a forwarder to it."""

    def add_call(self, usage: Usage) -> None: ...


class NoProgress:
    """A :class:`Progress` that shows nothing."""

    def start(self, totals: RunTotals) -> None:
        del totals

    def update(self, totals: RunTotals) -> None:
        del totals

    def stop(self, totals: RunTotals) -> None:
        del totals


class RunMeter:
    """Thread-safe running totals of one run, forwarded to a :class:`Progress` on each change.

    Calls and tokens of a finished episode are counted live by :meth:`add_call`; a resumed
    episode's are added by :meth:`add_resumed`, so run-level caps cover every session of a run.
    """

    def __init__(self, total: int, progress: Progress | None = None) -> None:
        self._lock = threading.Lock()
        self._totals = RunTotals(total=total)
        self._progress: Progress = progress or NoProgress()

    @property
    def totals(self) -> RunTotals:
        with self._lock:
            return self._totals

    def start(self) -> None:
        self._progress.start(self.totals)

    def stop(self) -> None:
        self._progress.stop(self.totals)

    def add_call(self, usage: Usage) -> None:
        """Count one model call of a running episode."""
        self._change(calls=1, tokens=usage.total_tokens)

    def add_calls(self, calls: int, tokens: int) -> None:
        """Count model calls reported when their episode ended (executors without live counts)."""
        self._change(calls=calls, tokens=tokens)

    def add_resumed(self, result: EpisodeResult) -> None:
        """Count an episode finished by an earlier session (with its calls and tokens)."""
        self._change(
            finished=1,
            resumed=1,
            successes=int(result.success),
            errors=int(result.status == "error"),
            calls=result.n_calls,
            tokens=result.total_tokens,
        )

    def add_finished(self, result: EpisodeResult) -> None:
        """Count an episode of this session that just ended (its calls are already counted)."""
        if result.status == "not_run":
            self._change(not_run=1)
        else:
            self._change(
                finished=1,
                successes=int(result.success),
                errors=int(result.status == "error"),
            )

    def _change(self, **delta: int) -> None:
        with self._lock:
            current = self._totals
            self._totals = replace(
                current, **{name: getattr(current, name) + n for name, n in delta.items()}
            )
            snapshot = self._totals
        self._progress.update(snapshot)
