"""dock_sim's Fast DDS XML profile (config/fastdds_profiles.xml), shipped in share/dock_sim/config.

Fast DDS reads the XML profiles in the file named by FASTRTPS_DEFAULT_PROFILES_FILE when a process
creates its first participant (rclpy.init). The profile shortens two Fast DDS periods that made
the graph wait seconds: a reliable writer's heartbeat (3 s -> 0.1 s), after which a reader asks
for a sample it lost, and a participant's repeated announcement (3 s -> 0.5 s), by which a
process that missed another one's first announcements finds it. It changes no ROS QoS.

It applies to every process of a graph dock_sim starts (`dock_sim.launch.graph_environment`),
and to every dock_sim node started by hand: importing `dock_sim.nodes` calls
`use_packaged_profile`, which leaves a FASTRTPS_DEFAULT_PROFILES_FILE of the user's alone.
Other processes (the user's own nodes, a system ROS install's tools) run with Fast DDS's
defaults unless the variable is exported for them too.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

from dock_sim.core.config import default_config_dir
from dock_sim.errors import ConfigError

PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
PROFILE_FILE = 'fastdds_profiles.xml'
# The profile's writer heartbeat period (its <heartbeatPeriod>; tests/test_recorder.py checks).
HEARTBEAT_PERIOD_S = 0.1
# How long recorder_node needs to wait, after a stop, for samples lost on the way when every
# writer of its topics runs with the profile: a lost sample is asked for after the writer's next
# heartbeat, and a resend lost again after the one after that. Measured: the last 600-2000
# samples of a writer, lost while their reader was frozen, were all in 0.07-0.24 s after it
# resumed (3-6 s without the profile).
REPAIR_WINDOW_S = 5 * HEARTBEAT_PERIOD_S


def profile_path() -> Path:
    """The packaged profile: the installed share/dock_sim/config's, or the source tree's.

    Raises:
        ConfigError: it is missing.
    """
    path = default_config_dir() / PROFILE_FILE
    if not path.is_file():
        raise ConfigError(f'{path}: dock_sim\'s Fast DDS profile is missing')
    return path


def use_packaged_profile(environ: MutableMapping[str, str] = os.environ) -> None:
    """Point FASTRTPS_DEFAULT_PROFILES_FILE at the packaged profile unless it is set already.

    In a process this must come before rclpy.init; a missing profile leaves Fast DDS's
    defaults, so a node still starts.
    """
    if PROFILES_VARIABLE in environ:
        return
    try:
        environ[PROFILES_VARIABLE] = str(profile_path())
    except ConfigError:
        pass
