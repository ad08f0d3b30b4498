"""ALFWorld game files: where they live, which ones make up each split, and their tasks.

A data folder is laid out like ``$ALFWORLD_DATA`` after ``alfworld-download``:
``json_2.1.1/<split folder>/<task folder>/<trial folder>/{game.tw-pddl,traj_data.json}``.
Game selection follows ALFWorld's own loader (``AlfredTWEnv.collect_game_files``), so
``eval_out_of_distribution`` is the 134 games every paper reports on. Nothing here needs the
alfworld extra except the ``tiny`` suite, which builds its games from the installed wheel.
"""

from __future__ import annotations

import difflib
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from harecap.core import Task
from harecap.envs.alfworld import tiny
from harecap.envs.alfworld.dialect import goal_of
from harecap.envs.datadir import resolve_data_dir
from harecap.errors import ConfigError, DataNotFoundError

TASK_TYPES: Mapping[int, str] = MappingProxyType(
    {
        1: "pick_and_place_simple",
        2: "look_at_obj_in_light",
        3: "pick_clean_then_place_in_recep",
        4: "pick_heat_then_place_in_recep",
        5: "pick_cool_then_place_in_recep",
        6: "pick_two_obj_and_place",
    }
)
"""ALFWorld's six task types by id (the seventh ALFRED type, with movable receptacles, and the
sliced variants are not played)."""

DATA_ROOT = "json_2.1.1"
"""The folder of a data dir that holds the split folders."""

SPLIT_FOLDERS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "eval_out_of_distribution": ("valid_unseen",),
        "eval_in_distribution": ("valid_seen",),
        "train": ("train", "valid_train"),
        "valid_train": ("valid_train",),
    }
)
"""Suite name -> candidate split folders under ``json_2.1.1/``; the first that exists is used."""

SUITES: tuple[str, ...] = (*(f"alfworld/{s}" for s in SPLIT_FOLDERS), "alfworld/tiny")
"""Every suite :func:`load_suite` knows."""

DEFAULT_MAX_STEPS = 49
"""ReAct's and ReCAP's budget: ``for i in range(1, 50)`` allows 49 actions."""

GAME_FILE = "game.tw-pddl"
TRAJ_FILE = "traj_data.json"
_FETCH_HINT = (
    "get ALFWorld's json_2.1.1 game files (alfworld-download writes them to ~/.cache/alfworld; "
    "offline, copy such a folder) and point ALFWORLD_DATA at the folder holding json_2.1.1/"
)
_LOOKUP_ORDER = ("valid_unseen", "valid_seen", "train", "valid_train")
_TASK_RULE = re.compile(r'"task"\s*:\s*\[\s*\{\s*"rhs"\s*:\s*("(?:[^"\\]|\\.)*")')


@dataclass(frozen=True, slots=True, kw_only=True)
class GameFile:
    """The parts of a ``game.tw-pddl`` file (plain JSON) the adapter reads."""

    path: Path
    data: Mapping[str, Any]
    """The whole JSON object, as TextWorld's ``PddlEnv.load`` takes it."""
    grammar: str
    solvable: bool | None
    """The ``solvable`` key; None when missing (ALFWorld then skips the game)."""
    walkthrough: tuple[str, ...] | None
    """The stored walkthrough in the game's own dialect, if the file has one."""

    @property
    def goal(self) -> str:
        """The task sentence written into the grammar, e.g. ``"put a mug in desk."``."""
        match = _TASK_RULE.search(self.grammar)
        return goal_of(json.loads(match.group(1))) if match else ""


def read_game_file(path: Path) -> GameFile:
    """Read and check a ``game.tw-pddl`` file; a broken file is a ConfigError naming it."""
    if not path.is_file():
        raise DataNotFoundError(f"{path}: no such game file")
    data = _read_json(path, "corrupt game file, not valid JSON", "corrupt game file, expected")
    for key in ("pddl_domain", "grammar", "pddl_problem"):
        if not isinstance(data.get(key), str) or not data[key].strip():
            raise ConfigError(f"{path}: corrupt game file, key {key!r} missing or not a string")
    walkthrough = data.get("walkthrough")
    if walkthrough is not None and not (
        isinstance(walkthrough, list) and all(isinstance(a, str) for a in walkthrough)
    ):
        raise ConfigError(f"{path}: key 'walkthrough' must be a list of commands")
    solvable = data.get("solvable")
    return GameFile(
        path=path,
        data=data,
        grammar=data["grammar"],
        solvable=None if solvable is None else bool(solvable),
        walkthrough=None if walkthrough is None else tuple(walkthrough),
    )


def resolve_alfworld_dir(data_dir: Path | None = None) -> Path:
    """The ALFWorld data folder, which must hold ``json_2.1.1/``.

    Looked for in ``data_dir``, ``$ALFWORLD_DATA``, ``$HARECAP_DATA_DIR`` (itself or its
    ``alfworld/``), and the user cache's ``alfworld/``, in that order.
    """
    return resolve_data_dir(
        "alfworld",
        data_dir,
        env_vars=("ALFWORLD_DATA", "HARECAP_DATA_DIR"),
        marker=DATA_ROOT,
        fetch_hint=_FETCH_HINT,
    )


def load_suite(
    name: str, data_dir: Path | None = None, *, max_steps: int = DEFAULT_MAX_STEPS
) -> list[Task]:
    """The tasks of an ALFWorld suite, sorted by id.

    ``name`` is one of :data:`SUITES` (the ``alfworld/`` prefix may be left out). ``train``
    uses ``json_2.1.1/train`` and falls back to ``json_2.1.1/valid_train`` when the full
    training set is absent. ``tiny`` needs no data: it builds the project's own small games.
    """
    if max_steps <= 0:
        raise ConfigError(f"max_steps must be positive, got {max_steps}")
    split = name.removeprefix("alfworld/")
    if split == "tiny":
        root = tiny.build_tiny_games()
        return [
            _task(folder, root=root, suite="alfworld/tiny", max_steps=max_steps)
            for folder in select_games(root)
        ]
    if split not in SPLIT_FOLDERS:
        raise ConfigError(f"unknown ALFWorld suite {name!r}; known: {', '.join(SUITES)}")
    root = resolve_alfworld_dir(data_dir)
    candidates = [root / DATA_ROOT / folder for folder in SPLIT_FOLDERS[split]]
    split_dir = next((c for c in candidates if c.is_dir()), None)
    if split_dir is None:
        wanted = " or ".join(str(c) for c in candidates)
        raise DataNotFoundError(f"suite alfworld/{split} needs {wanted}; {_FETCH_HINT}")
    folders = select_games(split_dir)
    if not folders:
        raise DataNotFoundError(
            f"{split_dir}: no playable games (ALFWorld keeps folders holding {TRAJ_FILE} and a "
            f"{GAME_FILE} whose 'solvable' is true; a stub traj_data.json "
            '{"task_type": ...} is enough)'
        )
    return [
        _task(folder, root=root, suite=f"alfworld/{split}", max_steps=max_steps)
        for folder in folders
    ]


def select_games(split_dir: Path) -> list[Path]:
    """The trial folders ALFWorld's loader plays, sorted by id.

    A folder is kept when it holds ``traj_data.json`` of one of the six task types and a
    ``game.tw-pddl`` whose ``solvable`` is true, and its path below ``split_dir`` names no
    ``movable`` or ``Sliced`` task.
    """
    kept: list[Path] = []
    for traj_path in sorted(split_dir.rglob(TRAJ_FILE)):
        folder = traj_path.parent
        relative = folder.relative_to(split_dir).as_posix()
        if "movable" in relative or "Sliced" in relative:
            continue
        if _read_json(traj_path).get("task_type") not in TASK_TYPES.values():
            continue
        game_path = folder / GAME_FILE
        if game_path.is_file() and read_game_file(game_path).solvable:
            kept.append(folder)
    return sorted(kept, key=lambda f: f.relative_to(split_dir).as_posix())


def find_task(
    game_id: str, data_dir: Path | None = None, *, max_steps: int = DEFAULT_MAX_STEPS
) -> Task:
    """The task of one game, by id (``"<task folder>/<trial folder>"``) or by file path.

    Tiny game ids need no data. Other ids are looked up in ``json_2.1.1/valid_unseen``,
    ``valid_seen``, ``train`` and ``valid_train``, in that order; any game folder there counts,
    whether or not its split selects it. A path to a ``game.tw-pddl`` file (or to its folder)
    plays that file.
    """
    if game_id in tiny.TINY_IDS:
        root = tiny.build_tiny_games()
        return _task(root / game_id, root=root, suite="alfworld/tiny", max_steps=max_steps)
    as_path = Path(game_id)
    if as_path.name == GAME_FILE or (as_path / GAME_FILE).is_file():
        folder = as_path.parent if as_path.name == GAME_FILE else as_path
        if not (folder / GAME_FILE).is_file():
            raise DataNotFoundError(f"{folder / GAME_FILE}: no such game file")
        return _task(folder, root=None, suite="alfworld/file", max_steps=max_steps)
    if game_id.count("/") != 1 or ".." in game_id.split("/") or game_id.startswith("/"):
        raise ConfigError(
            f"game id {game_id!r} is not of the form '<task folder>/<trial folder>' "
            "(list ids with `harecap env list alfworld --split eval_out_of_distribution`)"
        )
    root = resolve_alfworld_dir(data_dir)
    for folder_name in _LOOKUP_ORDER:
        folder = root / DATA_ROOT / folder_name / game_id
        if (folder / GAME_FILE).is_file():
            suite = next(s for s, fs in SPLIT_FOLDERS.items() if folder_name in fs)
            return _task(folder, root=root, suite=f"alfworld/{suite}", max_steps=max_steps)
    known = sorted(
        p.parent.relative_to(p.parents[2]).as_posix()
        for p in (root / DATA_ROOT).glob(f"*/*/*/{GAME_FILE}")
    )
    close = difflib.get_close_matches(game_id, known, n=3, cutoff=0.8)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise DataNotFoundError(
        f"unknown ALFWorld game id {game_id!r}: no {DATA_ROOT}/<split>/{game_id}/{GAME_FILE} "
        f"under {root}{hint} (list ids with `harecap env list alfworld --split <split>`)"
    )


def game_path(task: Task, data_dir: Path | None = None) -> Path:
    """The ``game.tw-pddl`` file that plays ``task``."""
    if task.env != "alfworld":
        raise ConfigError(f"task {task.id!r} is for env {task.env!r}, not alfworld")
    game = task.meta.get("game")
    if not isinstance(game, str):
        return game_path(find_task(task.id, data_dir), data_dir)
    if task.suite == "alfworld/tiny":
        return tiny.build_tiny_games() / game
    if Path(game).is_absolute():
        return Path(game)
    return resolve_alfworld_dir(data_dir) / game


def task_type_of(folder: Path) -> str:
    """A game's task type: ``traj_data.json``'s ``task_type``, else the task folder's prefix."""
    traj_path = folder / TRAJ_FILE
    if traj_path.is_file():
        task_type = _read_json(traj_path).get("task_type")
        if isinstance(task_type, str):
            return task_type
    prefix = folder.parent.name.split("-", 1)[0]
    return prefix if prefix in TASK_TYPES.values() else "unknown"


def _task(folder: Path, *, root: Path | None, suite: str, max_steps: int) -> Task:
    """The task of the trial ``folder``; its game path is relative to ``root`` (or absolute)."""
    game_file = read_game_file(folder / GAME_FILE)
    goal = game_file.goal
    if not goal:
        raise ConfigError(f"{game_file.path}: the grammar has no 'Your task is to: ...' sentence")
    task_type = task_type_of(folder)
    type_id = next((i for i, t in TASK_TYPES.items() if t == task_type), 0)
    path = folder / GAME_FILE
    return Task(
        id=f"{folder.parent.name}/{folder.name}",
        env="alfworld",
        suite=suite,
        goal=goal,
        max_steps=max_steps,
        meta={
            "task_type": task_type,
            "type_id": type_id,
            "game": path.relative_to(root).as_posix() if root else str(path.resolve()),
            "split": folder.parent.parent.name
            if root and suite != "alfworld/tiny"
            else suite.removeprefix("alfworld/"),
        },
    )


def _read_json(
    path: Path, not_json: str = "corrupt JSON", expected: str = "expected"
) -> dict[str, Any]:
    """The JSON object in ``path``; the errors start with ``not_json`` or ``expected``."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ConfigError(f"{path}: {not_json} ({e})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: {expected} a JSON object")
    return data
