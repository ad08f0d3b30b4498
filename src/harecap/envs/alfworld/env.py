"""``AlfworldEnv``: the :class:`~harecap.core.TextEnv` over TextWorld's PDDL engine."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harecap.core import Closing, Observation, ResetResult, StepResult, Task
from harecap.envs.alfworld.dialect import (
    DIALECTS,
    NOTHING_HAPPENS,
    Dialect,
    detect_dialect,
    drop_banner,
    feedback_to_dialect,
    goal_of,
    strip_loc_prefix,
    to_dialect,
)
from harecap.envs.alfworld.engine import Engine
from harecap.envs.alfworld.games import game_path, read_game_file
from harecap.errors import ConfigError, HarecapError


class AlfworldEnv(Closing):
    """ALFWorld text games on the real engine, with one command dialect for agents.

    ``reset(task)`` loads the task's game (an unchanged game is not loaded again) and returns
    the intro without its welcome banner, as the ReAct and ReCAP harnesses show it. Valid
    actions are the engine's admissible commands in its sorted order, written in ``dialect``.
    ``step`` takes one of them; anything else is answered ``"Nothing happens."`` with
    ``info["valid_action"] = False`` and leaves the game as it was, as the engine does.
    Success is the engine's ``won``, which also ends the episode. The env never truncates: the
    runner enforces ``Task.max_steps``.

    Args:
        data_dir: ALFWorld data folder (holding ``json_2.1.1/``); None looks in
            ``$ALFWORLD_DATA``, ``$HARECAP_DATA_DIR`` and the user cache. Tiny games need none.
        dialect: how put commands read for agents: ``"put"`` (``put X in/on Y``, the form of
            the ReAct and ReCAP prompts) or ``"move"`` (``move X to Y``, alfworld >= 0.4). The
            game's own dialect is translated both ways, feedback sentences included; the
            engine's text is kept in ``info["raw_observation"]``.
        keep_loc_prefix: keep the ``You arrive at loc N.`` that starts json_2.1.1 arrival
            feedback. False (the default) drops it, as ReAct does; ReCAP kept it.
    """

    def __init__(
        self,
        data_dir: Path | None = None,
        *,
        dialect: Dialect = "put",
        keep_loc_prefix: bool = False,
    ) -> None:
        if dialect not in DIALECTS:
            raise ConfigError(f"unknown ALFWorld dialect {dialect!r}; use one of {DIALECTS}")
        self.data_dir = data_dir
        self.dialect: Dialect = dialect
        self.keep_loc_prefix = keep_loc_prefix
        self._engine: Engine | None = None
        self._native: Dialect = dialect
        self._game_info: dict[str, Any] = {}
        self._native_of: dict[str, str] = {}
        self._observation: Observation | None = None
        self._won = False

    def reset(self, task: Task) -> ResetResult:
        path = game_path(task, self.data_dir)
        engine = self._engine or Engine()
        self._engine = engine
        if engine.path != path:
            game = read_game_file(path)
            native = detect_dialect(game.grammar)
            if native is None:
                raise ConfigError(f"{path}: the grammar has neither a put nor a move command")
            engine.load(path, game.data)
            self._native = native
        state = engine.reset()
        self._won = bool(state["won"])
        text = drop_banner(state.feedback)
        observation = self._observe(text, state["admissible_commands"])
        self._game_info = {"native_dialect": self._native, "dialect": self.dialect}
        info = {
            **self._game_info,
            "game": str(task.meta.get("game", path)),
            "task_type": task.meta.get("task_type", ""),
            "success": self._won,
            "won": self._won,
            "raw_observation": state.feedback,
        }
        return ResetResult(observation, goal_of(observation.text), info)

    def step(self, action: str) -> StepResult:
        if self._engine is None or self._observation is None:
            raise HarecapError("AlfworldEnv.step() was called before reset(task)")
        native = self._native_of.get(action.strip())
        if native is None:
            observation = Observation(
                text=NOTHING_HAPPENS, valid_actions=self._observation.valid_actions
            )
            info = self._step_info(valid=False, native=None, raw=NOTHING_HAPPENS)
            return StepResult(observation, float(self._won), self._won, False, info)
        state = self._engine.step(native)
        self._won = bool(state["won"])
        raw = state.feedback
        text = raw if self.keep_loc_prefix else strip_loc_prefix(raw)
        observation = self._observe(text, state["admissible_commands"])
        info = self._step_info(valid=True, native=native, raw=raw)
        return StepResult(observation, float(self._won), self._won, False, info)

    def expert_plan(self) -> list[str]:
        """The planner's plan from the current state, in :attr:`dialect`.

        Empty when the goal is reached or cannot be reached. Takes up to a few seconds.
        """
        if self._engine is None or self._observation is None:
            raise HarecapError("AlfworldEnv.expert_plan() was called before reset(task)")
        return [to_dialect(c, self.dialect) for c in self._engine.plan()]

    def close(self) -> None:
        if self._engine is not None:
            self._engine.close()
        self._engine = None
        self._observation = None

    def _observe(self, text: str, admissible: list[str]) -> Observation:
        valid = tuple(to_dialect(c, self.dialect) for c in admissible)
        self._native_of = dict(zip(valid, admissible, strict=True))
        self._observation = Observation(
            text=feedback_to_dialect(text, self.dialect), valid_actions=valid
        )
        return self._observation

    def _step_info(self, *, valid: bool, native: str | None, raw: str) -> dict[str, Any]:
        return {
            **self._game_info,
            "success": self._won,
            "won": self._won,
            "valid_action": valid,
            "native_action": native,
            "raw_observation": raw,
        }
