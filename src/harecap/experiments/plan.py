"""An experiment as a file: the typed plan that ``harecap experiment PLAN.yaml`` plays.

A plan names the ReCAP baseline (a run config file, or one written inline), the rule libraries
to learn and where from, how every library makes its keys, the grounder settings of the HaReCAP
stages and an optional calibration::

    baseline: ../recap-robotouille-sync.yaml      # relative paths: beside the plan file
    libraries:                                     # one group of stages each, in this order
      - {source: in_sample}                        # rules/all.json, harecap-s<m>/
      - {source: heldout, supports: [2]}           # rules/fold<f>.json, harecap-s<m>-heldout-<f>/
      - {source: seeds, size: 4}                   # recap-seeds/, harecap-s<m>-seeds/
    library: {typed_ids: true, type_words: false}
    grounder: {supports: [1, 2, 4], plan_reflexes: false, shadow_rate: 0.0}
    calibration: {max_error: 0.01, pool: rule, size: 10}   # optional: *-certified stages

``baselines: {name: config, ...}`` instead of ``baseline`` plays several suites, each into its
own folder (the paper's protocol, ``configs/experiments/paper.yaml``). :func:`load_plan`
validates a file into a frozen :class:`ExperimentPlan`; a misspelt key is one line naming it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from harecap.errors import ConfigError
from harecap.merge import apply_overrides, recursive_merge
from harecap.rules.certify import CertifyPool
from harecap.schema import covers, dotted, error_path, hint, unknown_key

SourceKind = Literal["in_sample", "heldout", "seeds", "train", "file"]
"""Where a library's rules come from: the baseline's own successes (the paper), the other fold
of them, the evaluated recipes at other seeds, the benchmark's training tasks, or a file."""

BASELINE_PREFIX = "baseline."
"""``--set baseline.<key>=value`` overrides a key of every baseline run config."""


def _check_supports(supports: Sequence[int]) -> None:
    if any(m < 1 for m in supports):
        raise ValueError("support thresholds must be >= 1")


class _Plan(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class LibrarySettings(_Plan):
    """How every library of the plan makes its keys (``harecap rules learn`` settings)."""

    typed_ids: bool = True
    """Keys keep each id's type (the paper); ``false``: bare ``#`` placeholders."""
    type_words: bool = False
    """Also learn id-free leaves that name objects by type word."""


class GrounderSettings(_Plan):
    """The rule grounder of every HaReCAP stage (beside the baseline's own grounder keys)."""

    supports: tuple[int, ...] = Field(default=(1, 2, 4), min_length=1)
    """Support thresholds m; one stage per m and library (held-out: its own ``supports``)."""
    plan_reflexes: bool = False
    """Reuse learned decompositions at non-leaf nodes (folders ``*-plans``, labels ``+plans``)."""
    shadow_rate: float = Field(default=0.0, ge=0.0, le=1.0)
    """Share of firings also asked of the model (folders ``*-shadow``, labels ``+shadow``)."""

    @model_validator(mode="after")
    def _positive(self) -> GrounderSettings:
        _check_supports(self.supports)
        return self


class Library(_Plan):
    """One library source and the HaReCAP stages played with it."""

    source: SourceKind
    size: int = Field(default=10, ge=1)
    """``seeds``, ``train``: seeds per task (Robotouille) or games (ALFWorld) played for it."""
    supports: tuple[int, ...] | None = None
    """Its stages' thresholds (default: ``grounder.supports``; ``heldout``: 2)."""
    path: Path | None = None
    """``file``: the library file."""
    name: str = ""
    """``file``: the name in folders and labels (default: the file's stem)."""

    @model_validator(mode="after")
    def _fits_source(self) -> Library:
        if (self.source == "file") != (self.path is not None):
            raise ValueError("path is the library file of source 'file' (and only of it)")
        if self.name and self.source != "file":
            raise ValueError("name names a library of source 'file' only")
        _check_supports(self.supports or ())
        return self

    @property
    def key(self) -> str:
        """The library's name: ``all``, ``heldout``, ``seeds``, ``train`` or the file's."""
        if self.source == "file":
            return self.name or (self.path.stem if self.path else "file")
        return "all" if self.source == "in_sample" else self.source

    def thresholds(self, grounder: GrounderSettings) -> tuple[int, ...]:
        """The support thresholds of this library's stages."""
        if self.supports is not None:
            return self.supports
        return (2,) if self.source == "heldout" else grounder.supports


class Calibration(_Plan):
    """Calibrate one library away from the evaluation and play it with ``grounder.certify``."""

    max_error: float = Field(ge=0.0, le=1.0)
    pool: CertifyPool = "rule"
    """Whose calibration counts bound a rule: ``rule``, ``action_key`` or ``library``."""
    size: int = Field(default=10, ge=1)
    """Seeds per evaluated recipe of the calibration run (Robotouille only)."""
    library: str = ""
    """The library calibrated (``all``, ``seeds``, ``train`` or a file's name; default: the
    first library learned away from the evaluation, else ``all``)."""


class ReportSettings(_Plan):
    """The report written over every stage of the folder."""

    seed: int = 0
    """Seed of the report's bootstrap."""
    prices: str | None = None
    """``input=..,cached=..,output=..`` per million tokens: adds cost to the report."""
    markdown: bool = False
    """Print the whole report (Markdown) instead of the short summary."""


class Design(_Plan):
    """What an experiment plays beside its baseline: libraries, grounder settings, calibration."""

    libraries: tuple[Library, ...] = (Library(source="in_sample"), Library(source="heldout"))
    library: LibrarySettings = LibrarySettings()
    grounder: GrounderSettings = GrounderSettings()
    calibration: Calibration | None = None
    pool: tuple[Path, ...] = ()
    """ReCAP run directories of the same env whose successes join the in-sample library."""

    @model_validator(mode="after")
    def _one_of_each(self) -> Design:
        keys = [lib.key for lib in self.libraries]
        twice = sorted({k for k in keys if keys.count(k) > 1})
        if twice:
            raise ValueError(f"library {twice[0]!r} is listed twice; give each source once")
        named = self.calibration.library if self.calibration else ""
        if named and named not in {*keys, "all"}:
            raise ValueError(
                f"calibration.library {named!r} is none of the plan's libraries "
                f"({', '.join(sorted({*keys, 'all'}))})"
            )
        return self

    @property
    def calibrated(self) -> str:
        """The name of the library that the calibration certifies."""
        if self.calibration and self.calibration.library:
            return self.calibration.library
        away = [lib.key for lib in self.libraries if lib.source in ("seeds", "train", "file")]
        return away[0] if away else "all"


class ExperimentPlan(Design):
    """A whole experiment: its baseline run config(s), the design and the report."""

    baseline: Path | dict[str, Any] | None = None
    """The ReCAP baseline: a run config file or the config written inline."""
    baselines: dict[str, Path | dict[str, Any]] | None = None
    """Several baselines by suite name, each played into ``<out>/<name>/`` (instead of
    ``baseline``)."""
    pool_suites: bool = False
    """With ``baselines``: each in-sample library pools the successes of every baseline of the
    same env (the paper pools Robotouille's two splits)."""
    report: ReportSettings = ReportSettings()

    @model_validator(mode="after")
    def _one_baseline_field(self) -> ExperimentPlan:
        if (self.baseline is None) == (self.baselines is None):
            raise ValueError("give baseline (one run config) or baselines (several), not both")
        if self.baselines is not None and not self.baselines:
            raise ValueError("baselines names no run config")
        if self.pool_suites and self.baselines is None:
            raise ValueError("pool_suites pools several baselines: give baselines")
        return self

    def named_baselines(self) -> dict[str, Path | dict[str, Any]]:
        """The baselines by suite name; a single ``baseline`` has the empty name."""
        if self.baselines is not None:
            return dict(self.baselines)
        assert self.baseline is not None  # the validator saw to it
        return {"": self.baseline}


def load_plan(path: Path, overrides: Sequence[str] = ()) -> tuple[ExperimentPlan, list[str]]:
    """Read a plan file and apply ``--set`` overrides of its fields.

    Overrides under ``baseline.`` are not plan fields: they are returned (without the prefix)
    for every baseline's run config.

    Raises:
        ConfigError: The file is missing or not a YAML mapping, or the plan is invalid (one line
            per problem, naming the field).
    """
    data = _read_yaml(path)
    run_overrides = [o.removeprefix(BASELINE_PREFIX) for o in overrides if _for_runs(o)]
    plan_overrides = [o for o in overrides if not _for_runs(o)]
    merged = apply_overrides(_beside(data, path.parent), plan_overrides)
    return plan_from_data(merged, where=str(path), overrides=plan_overrides), run_overrides


def plan_from_data(
    data: Mapping[str, Any], *, where: str = "<plan>", overrides: Sequence[str] = ()
) -> ExperimentPlan:
    """Validate a plan given as plain data.

    Raises:
        ConfigError: Naming each bad field by its dotted path (and the ``--set`` that gave it).
    """
    try:
        return ExperimentPlan.model_validate(data)
    except ValidationError as e:
        problems = []
        for err in e.errors(include_input=False):
            loc = error_path(data, err["loc"])
            field = dotted(loc) or "<top>"
            given = [o for o in overrides if _gave(o.partition("=")[0].strip(), field)]
            source = f" (from --set {given[-1]!r})" if given else ""
            message = err["msg"].removeprefix("Value error, ")
            problems.append(f"{field}: {message}{_nearest(err['type'], loc)}{source}")
        raise ConfigError(f"{where}: invalid experiment plan: " + "; ".join(problems)) from None


def _gave(key: str, field: str) -> bool:
    """Whether a ``--set`` of ``key`` gave ``field`` or a misspelt key under it."""
    return covers(key, field) or covers(field, key)


def _nearest(error: str, loc: Sequence[str | int]) -> str:
    """The did-you-mean of an unknown key: the plan's nearest key at the same place."""
    unknown = unknown_key(ExperimentPlan, loc) if error == "extra_forbidden" else None
    return hint(loc, *unknown) if unknown else ""


def _for_runs(override: str) -> bool:
    return override.strip().startswith(BASELINE_PREFIX)


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"{path}: cannot read the experiment plan: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not UTF-8 text (byte {e.start}); save it as UTF-8") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        first = str(e).splitlines()[0] if str(e) else "a syntax error"
        raise ConfigError(f"{path}: not valid YAML ({first})") from None
    if not isinstance(data, dict):
        raise ConfigError(
            f"{path}: an experiment plan is a mapping of fields (baseline: ..., libraries: ...)"
        )
    return data


def _beside(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``data`` with its relative file paths made relative to the plan's folder.

    A path written in a plan means the file next to the plan wherever the command runs; paths
    given with ``--set`` stay relative to the current folder.
    """
    out = dict(data)
    if isinstance(out.get("baseline"), str):
        out["baseline"] = _near(out["baseline"], folder)
    if isinstance(out.get("baselines"), dict):
        out["baselines"] = {
            k: _near(v, folder) if isinstance(v, str) else v for k, v in out["baselines"].items()
        }
    if isinstance(out.get("pool"), list):
        out["pool"] = [_near(p, folder) if isinstance(p, str) else p for p in out["pool"]]
    if isinstance(out.get("libraries"), list):
        out["libraries"] = [
            recursive_merge(lib, {"path": _near(lib["path"], folder)})
            if isinstance(lib, dict) and isinstance(lib.get("path"), str)
            else lib
            for lib in out["libraries"]
        ]
    return out


def _near(path: str, folder: Path) -> str:
    return path if Path(path).is_absolute() else os.path.normpath(folder / path)
