"""Test isolation: every test process gets its own ROS domain, on localhost only."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from slipctl.domains import claim_domain

# Before anything imports rclpy: a domain claimed for the whole session (an flock in
# the temp folder, shared with the experiment batches), so concurrent test processes
# and the runs they start never see each other.  Under pytest-xdist every worker is a
# process of its own that imports this file, so each worker claims its own domain (the
# environment it inherits from the controller is overwritten here); the experiment
# engine's runs claim theirs from the same flock folder.
_CLAIM = claim_domain()
os.environ["ROS_DOMAIN_ID"] = str(_CLAIM.domain)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_sessionstart(session: object) -> None:
    """Compile the numba kernels once before any test runs: in a fresh clone the first
    call compiles them (seconds), a stall that timing-sensitive tests (the stand-in
    driver's wall-clock timers) would otherwise take for a fault."""
    from slipctl.ros.warmup import warm_up

    config = getattr(session, "config", None)
    if config is not None and config.pluginmanager.has_plugin("dsession"):
        return           # the pytest-xdist controller runs no test: its workers warm up
    warm_up()


@pytest.fixture
def own_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """A ROS domain of the test's own, for tests that start node processes: nodes of
    processes that ended just before (other tests', kept in the DDS graph until their
    participants' leases run out, or slow to exit) must not be taken for this test's,
    nor drive its rover.  The domain id is the value; the environment has it, so a
    Context made and a process started in the test use it."""
    with claim_domain() as claim:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(claim.domain))
        yield claim.domain
