"""What a run's summary says about how faithfully the requests followed the official code.

Two facts are learnt only from the server: whether it accepts JSON mode (``response_format``),
and how long a context it serves. The first is counted from the episodes' deviations, the
second read from the ``context_limit`` an episode recorded in its settings.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from harecap.runs.layout import RunDir
from harecap.runs.results import EpisodeResult
from harecap.trajectory import UsageSources


def fidelity_notes(results: Sequence[EpisodeResult], run_dir: RunDir) -> list[str]:
    """Lines for the run summary: the context limit used, JSON-mode refusals (plain text)."""
    finished = [r for r in results if r.finished and r.episode_file]
    lines = []
    limit = _recorded_limit(run_dir, finished)
    if limit is not None:
        lines.append(context_line(limit))
    lines.extend(usage_notes(results))
    refused = sum(1 for r in finished if r.deviations.get("json_mode_refused"))
    if refused:
        lines.append(
            f"JSON mode refused: the server rejected response_format json_object, so {refused} "
            "episode(s) ran without it (deviation json_mode_refused; the official code always "
            "sends it)"
        )
    return lines


def usage_notes(results: Sequence[EpisodeResult]) -> list[str]:
    """Lines saying how many calls' tokens are not the server's own numbers (none if all are).

    >>> row = EpisodeResult(task_id="t", status="done", termination="goal", n_calls=4,
    ...     prompt_tokens=900, completion_tokens=100, n_local_usage_calls=1,
    ...     local_usage_tokens=250)
    >>> print(usage_notes([row])[0])  # doctest: +NORMALIZE_WHITESPACE
    local token counts: 1 of 4 calls had no usage from the server; their 250 tokens (25.0% of
    1,000) are the local tokenizer's count
    """
    used = UsageSources.of([r for r in results if r.finished])
    lines = []
    if used.local_calls:
        tokens = used.tokens
        share = f"{100 * used.local_tokens / tokens:.1f}% of {tokens:,}" if tokens else "of 0"
        lines.append(f"local token counts: {used.local_clause(share)}")
    if used.unmetered:
        lines.append(
            f"unmetered calls: {used.unmetered_clause()} and no local count (model.tokenizer: "
            "none), so they add 0 tokens to the totals"
        )
    return lines


def context_line(limit: Mapping[str, Any]) -> str:
    """The summary line of a recorded ``context_limit``.

    >>> context_line({"tokens": 8192, "source": "server"})
    'context limit: 8,192 tokens (published by the server, below agent.max_context_tokens)'
    >>> context_line({"tokens": None, "source": "none"})
    'context limit: none (agent.max_context_tokens is null; server refusals trim old messages)'
    """
    tokens, source = limit.get("tokens"), limit.get("source")
    if source == "none" or not isinstance(tokens, int):
        return (
            "context limit: none (agent.max_context_tokens is null; server refusals trim old "
            "messages)"
        )
    where = (
        "published by the server, below agent.max_context_tokens"
        if source == "server"
        else "agent.max_context_tokens"
    )
    return f"context limit: {tokens:,} tokens ({where})"


def _recorded_limit(run_dir: RunDir, finished: Sequence[EpisodeResult]) -> dict[str, Any] | None:
    """The ``context_limit`` of the first readable episode's settings (its first line)."""
    for result in finished[:5]:
        try:
            with (run_dir.root / result.episode_file).open(encoding="utf-8") as f:
                start = json.loads(f.readline())
        except (OSError, ValueError):
            continue
        limit = start.get("settings", {}).get("context_limit") if isinstance(start, dict) else None
        if isinstance(limit, dict):
            return limit
    return None
