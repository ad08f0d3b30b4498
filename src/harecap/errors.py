"""Every exception harecap raises on purpose."""


class HarecapError(Exception):
    """Base of every error harecap raises on purpose."""

    exit_code = 2
    """The command line's exit code for this error (2: fix the input and rerun)."""


class ConfigError(HarecapError):
    """A config, domain, problem or library file is invalid; the message names the file and key."""


class DataNotFoundError(HarecapError):
    """Benchmark data is missing; the message says how to get it."""


class EngineError(HarecapError):
    """An environment's engine failed on good input; the message names the game file and call."""


class ReplyParseError(HarecapError):
    """The model's reply is not a valid plan; the agent retries with this message as feedback."""


class InvalidActionError(HarecapError):
    """The agent gave up: its replies held no valid action, step after step.

    The episode ends with ``invalid_action`` and this message (what was tried, the last reply).
    """


class BudgetExceeded(HarecapError):
    """A step, call or token limit was hit; the episode ends with that limit as its reason."""

    def __init__(self, message: str, *, limit: str) -> None:
        super().__init__(message)
        self.limit = limit
        """Which limit: ``"max_calls"``, ``"max_tokens"``, ``"run_calls"``, ``"run_tokens"``..."""


class LLMError(HarecapError):
    """The endpoint failed after retries; the episode is recorded as an error, the run goes on.

    Where the model knows them, it sets what a failed-call record keeps: ``status`` (the HTTP
    status, ``None`` for a timeout, a dropped connection or a body that is not a completion),
    ``retries`` (attempts after the first) and ``latency_s`` (seconds spent on all attempts).
    """

    def __init__(
        self,
        message: str,
        *,
        status: int | None = None,
        retries: int = 0,
        latency_s: float | None = None,
    ) -> None:
        super().__init__(message)
        self.status = status
        self.retries = retries
        self.latency_s = latency_s


class ContextLengthExceeded(LLMError):
    """The server refused a request as longer than its context window (an HTTP 400).

    Every agent (ReCAP, ReAct, CoT) answers it as the official ReCAP code does: it drops old
    messages (never the pinned ones) and asks again.
    """


class RunStopped(HarecapError):
    """A run stopped early because the server kept failing; finished episodes are kept."""

    exit_code = 3


class TrajectoryError(HarecapError):
    """A trajectory file is corrupt or of an unknown version."""


def validation_summary(error: Exception, *, limit: int = 5) -> str:
    """One line naming the first problems of a pydantic ``ValidationError``: ``loc: msg; ...``.

    Values are never echoed (a hostile file's text stays out of the message); the location is
    the path of keys and indexes, ``(top)`` for the value itself.
    """
    errors = getattr(error, "errors", None)
    if errors is None:
        return str(error).splitlines()[0] if str(error) else type(error).__name__
    problems = [
        f"{'.'.join(str(p) for p in err['loc']) or '(top)'}: {err['msg']}"
        for err in errors(include_input=False)[:limit]
    ]
    more = error.error_count() - limit if hasattr(error, "error_count") else 0
    return "; ".join(problems) + (f" (and {more} more)" if more > 0 else "")


class LinkRefused(ConfigError):
    """A file or folder a run would write is a symbolic link; runs never write through links."""


class WriteFailed(HarecapError):
    """Writing a run's files failed in a way that repeats (disk full, read-only); the run stopped.

    Finished episodes are kept; a resume after the cause is fixed goes on where it stopped.
    """

    exit_code = 3
