"""Test isolation: every test process gets its own ROS domain, on localhost only."""

from __future__ import annotations

import os

from slipctl.domains import claim_domain

# Before anything imports rclpy: a domain claimed for the whole session (an flock in
# the temp folder, shared with the experiment batches), so concurrent test processes
# and the runs they start never see each other.
_CLAIM = claim_domain()
os.environ["ROS_DOMAIN_ID"] = str(_CLAIM.domain)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_sessionstart(session: object) -> None:
    """Compile the numba kernels once before any test runs: in a fresh clone the first
    call compiles them (seconds), a stall that timing-sensitive tests (the stand-in
    driver's wall-clock timers) would otherwise take for a fault."""
    from slipctl.ros.warmup import warm_up

    warm_up()
