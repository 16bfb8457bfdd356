"""Loopback by default on the wire: the Fast DDS profile of ``config/dds/``.

With ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone, rmw_fastrtps 8.4 still binds UDP
sockets to 0.0.0.0 and to the LAN address (it adds a UDPv4 transport on every interface).
The profile ``config/dds/fastdds_loopback.xml`` binds every socket to 127.0.0.1; it is
applied as written when the discovery range is ``SYSTEM_DEFAULT``. :func:`loopback_env`
sets both (unless the user chose a profile of their own); every node process calls
:func:`use_loopback` before ``rclpy.init`` (amb_model.node_main), and bringup, the tests
and the Makefile set the same environment for the processes they start.

To reach a rig on another host, point ``FASTRTPS_DEFAULT_PROFILES_FILE`` at a copy of the
profile with that interface's address added (README.md, "Network: loopback by default").
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

__all__ = ["PROFILE_VARIABLES", "default_profile", "loopback_env", "use_loopback"]

# Fast DDS 2.x reads the first; 3.x renamed it to the second
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
_NAME = "fastdds_loopback.xml"


def default_profile() -> Path | None:
    """The shipped loopback profile: ``AMB_CONFIG_DIR``/dds, else the repository's
    ``config/dds`` (this file is ros2_ws/src/amb_model/amb_model/ in the source tree; a
    symlink install resolves to it). None if neither exists."""
    candidates = []
    if os.environ.get("AMB_CONFIG_DIR"):
        candidates.append(Path(os.environ["AMB_CONFIG_DIR"]) / "dds" / _NAME)
    here = Path(__file__).resolve()
    if len(here.parents) > 4:
        candidates.append(here.parents[4] / "config" / "dds" / _NAME)
    return next((p for p in candidates if p.is_file()), None)


def loopback_env(env: Mapping[str, str] | None = None) -> dict[str, str]:
    """``env`` (default: this process's) with the loopback profile applied.

    A profile already chosen (either variable set) is kept, with the discovery range the
    user gave (LOCALHOST if none). Without a profile of the user's, the shipped one is set
    with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` (only then: without the file the
    range stays LOCALHOST, never the middleware's multicast default).
    """
    out = dict(os.environ if env is None else env)
    if not any(out.get(v) for v in PROFILE_VARIABLES):
        profile = default_profile()
        if profile is not None:
            for v in PROFILE_VARIABLES:
                out[v] = str(profile)
            out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    out.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return out


def use_loopback() -> None:
    """Apply :func:`loopback_env` to this process (before its first DDS participant)."""
    env = loopback_env()
    for key in (*PROFILE_VARIABLES, "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        if key in env and os.environ.get(key) != env[key]:
            os.environ[key] = env[key]
