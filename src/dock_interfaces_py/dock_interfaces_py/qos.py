"""QoS of every dock topic, as plain data; `ros.py` turns it into rclpy QoSProfile."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Final

from dock_interfaces_py import names


class Reliability(Enum):
    RELIABLE = 'reliable'
    BEST_EFFORT = 'best_effort'


class Durability(Enum):
    VOLATILE = 'volatile'
    TRANSIENT_LOCAL = 'transient_local'


class History(Enum):
    KEEP_LAST = 'keep_last'
    KEEP_ALL = 'keep_all'


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile in the terms of rmw_qos_profile_t."""

    reliability: Reliability
    durability: Durability
    history: History
    depth: int


# Sample streams (1 kHz sim time, far faster with real_time_factor 0): reliable so the
# recorder sees every message, and a deep queue so a briefly slow reader does not drop any.
STREAM_QOS: Final = QosSpec(Reliability.RELIABLE, Durability.VOLATILE, History.KEEP_LAST, 1000)
# Low-rate events (status, scenario markers): latched, so a late subscriber sees the latest.
EVENT_QOS: Final = QosSpec(Reliability.RELIABLE, Durability.TRANSIENT_LOCAL, History.KEEP_LAST,
                           100)
# /clock: reliable publisher; rclpy's own /clock subscriber is best effort depth 1, compatible.
CLOCK_QOS: Final = QosSpec(Reliability.RELIABLE, Durability.VOLATILE, History.KEEP_LAST, 100)

TOPIC_QOS: Final = {
    names.WRENCH_TOPIC: STREAM_QOS,
    names.STATE_TOPIC: STREAM_QOS,
    names.STATUS_TOPIC: EVENT_QOS,
    names.SCENARIO_TOPIC: EVENT_QOS,
    names.CLOCK_TOPIC: CLOCK_QOS,
}
