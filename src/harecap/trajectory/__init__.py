"""Trajectory format v1: one append-only JSONL file per episode, and its reader.

Every line is one event with a version ``v`` and a ``kind`` tag. Lines are flushed as they are
written, so a killed process leaves a readable prefix. Rule learning, reports and the viewer read
these files and nothing else. See ``docs/trajectory.md`` for the field reference.

The events live in :mod:`.events`, the recorders and totals in :mod:`.record`, and the reader in
:mod:`.read`; every public name is importable from ``harecap.trajectory``.
"""

from harecap.trajectory.events import (
    EVENT,
    VERSION,
    Action,
    Deviation,
    EpisodeCounts,
    EpisodeEnd,
    EpisodeStart,
    Event,
    FailedCall,
    GroundAbstain,
    GroundFire,
    LLMCall,
    MessageRecord,
    NodePop,
    NodePopReason,
    NodePush,
    PlanAbstain,
    PlanReflex,
    ShadowCheck,
    Termination,
    UsageRecord,
    WindowTrim,
)
from harecap.trajectory.read import (
    UPGRADES,
    Episode,
    Upgrade,
    episode_files,
    iter_events,
    parse_line,
    read_episode,
    read_episodes,
    read_text,
)
from harecap.trajectory.record import (
    JsonlRecorder,
    Recorder,
    Totals,
    UsageSources,
    local_usage,
    message_hash,
    to_line,
    totals,
)

__all__ = [
    "EVENT",
    "UPGRADES",
    "VERSION",
    "Action",
    "Deviation",
    "Episode",
    "EpisodeCounts",
    "EpisodeEnd",
    "EpisodeStart",
    "Event",
    "FailedCall",
    "GroundAbstain",
    "GroundFire",
    "JsonlRecorder",
    "LLMCall",
    "MessageRecord",
    "NodePop",
    "NodePopReason",
    "NodePush",
    "PlanAbstain",
    "PlanReflex",
    "Recorder",
    "ShadowCheck",
    "Termination",
    "Totals",
    "Upgrade",
    "UsageRecord",
    "UsageSources",
    "WindowTrim",
    "episode_files",
    "iter_events",
    "local_usage",
    "message_hash",
    "parse_line",
    "read_episode",
    "read_episodes",
    "read_text",
    "to_line",
    "totals",
]
