"""ALFWorld text games on the real engine (TextWorld's PDDL backend and alfworld 0.4.2).

Importing this package needs neither textworld nor alfworld; the first game load does, and says
``pip install 'harecap[alfworld]'`` when they are missing.

>>> from harecap.envs.alfworld import ALFWORLD_IDS
>>> import re
>>> re.findall(ALFWORLD_IDS.pattern, "take apple 1 from countertop 2")
[('apple', '1'), ('countertop', '2')]
"""

from harecap.envs.alfworld.dialect import ALFWORLD_IDS, NOTHING_HAPPENS, Dialect, to_dialect
from harecap.envs.alfworld.dump import dump_episode
from harecap.envs.alfworld.env import AlfworldEnv
from harecap.envs.alfworld.expert import walkthrough
from harecap.envs.alfworld.games import (
    DEFAULT_MAX_STEPS,
    SUITES,
    TASK_TYPES,
    find_task,
    load_suite,
    resolve_alfworld_dir,
)
from harecap.envs.alfworld.tiny import TINY_IDS, build_tiny_games

__all__ = [
    "ALFWORLD_IDS",
    "DEFAULT_MAX_STEPS",
    "NOTHING_HAPPENS",
    "SUITES",
    "TASK_TYPES",
    "TINY_IDS",
    "AlfworldEnv",
    "Dialect",
    "build_tiny_games",
    "dump_episode",
    "find_task",
    "load_suite",
    "resolve_alfworld_dir",
    "to_dialect",
    "walkthrough",
]
