"""The Fast DDS profile slipctl's processes use when asked (``SLIPCTL_DDS_PROFILE=udp``).

Fast DDS 2.14's shared-memory transport checks a peer's port the first time it
sends to it: when the peer's listener has not woken since the last watchdog pass,
the sending thread sleeps a third of the port's ``healthy_check_timeout_ms``
(1000 ms by default: 333 ms), holding the writer, so a ``publish`` stalls about
0.33 s when a tool (``ros2 topic echo``, a recorder) joins the graph — longer than
the controller's 0.25 s input timeouts (docs/safety.md, "DDS stalls").  The profile
``config/fastdds_udp_localhost.xml`` keeps this host's traffic on UDP loopback and
has no shared-memory transport, so the participant never opens a peer's port.

It is not the default: over UDP each message costs the receiving process far more
than over shared memory, and under a runaway publisher (20,000 copies a second,
``benchmarks.bench_flood``, quiet machine) the largest gap between wheel commands
grew from 25-28 ms to 117-157 ms, the rate from 98-100 % to 83-98 % (docs/BENCHMARKS.md,
flood).  The stall it removes came in 3 of 148 join trials.

With ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (scripts/env.sh) rmw_fastrtps adds
its own shared-memory transport to any profile, so the profile goes with
``SYSTEM_DEFAULT`` (the profile's own localhost-only discovery).  Applied only when
the range is ``LOCALHOST``, Fast DDS is the middleware, ``SLIPCTL_DDS_PROFILE=udp``
asks for it, and no profile file or static peers say otherwise.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, MutableMapping
from pathlib import Path

from slipctl.paths import config_dir

PROFILE_NAME = "fastdds_udp_localhost.xml"
OPT_IN = "SLIPCTL_DDS_PROFILE"             # "udp": the profile; else Fast DDS's own transports
ON = ("udp", "on", "1", "true")
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
FAST_DDS_RMWS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


def profile_path() -> Path:
    """The shipped profile file (config/fastdds_udp_localhost.xml)."""
    return config_dir() / PROFILE_NAME


def profile_environment(environ: Mapping[str, str], profile: Path) -> dict[str, str]:
    """The variables to set so a process uses ``profile``; empty if the user chose.

    Nothing unless ``SLIPCTL_DDS_PROFILE=udp`` (or on/1/true); nothing when a profile
    file is already named (either variable); the middleware is not Fast DDS; the
    discovery range is not ``LOCALHOST`` (unset means SUBNET in Jazzy: a multi-host
    setup is left alone);
    or ``ROS_STATIC_PEERS`` is set (the profile would drop them).
    """
    if environ.get(OPT_IN, "").strip().lower() not in ON:
        return {}
    if any(environ.get(name, "") for name in PROFILE_VARS):
        return {}
    if environ.get("RMW_IMPLEMENTATION", "") not in FAST_DDS_RMWS:
        return {}
    if environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "") != "LOCALHOST":
        return {}
    if environ.get("ROS_STATIC_PEERS", ""):
        return {}
    return {"FASTRTPS_DEFAULT_PROFILES_FILE": str(profile),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}


def apply_profile(environ: MutableMapping[str, str] | None = None) -> dict[str, str]:
    """Set :func:`profile_environment`'s variables (before ``rclpy.init``); returns them.

    A missing profile file (an install without config/) changes nothing.
    """
    env = os.environ if environ is None else environ
    try:
        profile = profile_path()
    except FileNotFoundError:
        return {}
    if not profile.is_file():
        return {}
    changes = profile_environment(env, profile)
    env.update(changes)
    return changes


#: Fast DDS's publication mode variable (rmw_fastrtps reads it when the context starts).
PUBLICATION_MODE = "RMW_FASTRTPS_PUBLICATION_MODE"


def apply_publication_mode(mode: str, environ: MutableMapping[str, str] | None = None
                           ) -> bool:
    """``mode`` (``ASYNCHRONOUS``: a publish hands the message to the middleware's own
    thread and returns) for this process's Fast DDS writers, unless the user set
    :data:`PUBLICATION_MODE` or another middleware is chosen; before ``rclpy.init``.
    Whether it was set.

    The controller's: with its writers asynchronous, a wheel command is sent by the
    middleware's thread while the estimators run on (docs/BENCHMARKS.md, "The
    middleware's publication mode"): p99 from /odom to the wheel command 1.4 ms above
    the echo floor against 2.1 ms synchronous (the default of these wheels).
    """
    env = os.environ if environ is None else environ
    if env.get(PUBLICATION_MODE, "") or env.get("RMW_IMPLEMENTATION", "") not in FAST_DDS_RMWS:
        return False
    env[PUBLICATION_MODE] = mode
    return True

