"""The watchdog judges on a clock that cannot stop (issue: a watchdog that depends on
the clock it guards): a dead driver, a frozen /clock and a clock that jumps back all
stop the wheels within input_timeout + watchdog_period of wall time."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from rclpy.context import Context

from slipctl.core.rover.limits import DEFAULT_WHEEL_ACCELERATION
from slipctl.ros.convert import WATCHDOG
from slipctl.ros.freshness import CLOCK_LEASE
from slipctl.ros.timeouts import INPUT_TIMEOUT
from test.faults.rig import Received, assert_commands_safe, controller
from test.rosutil import ros_context

# closed loop: the controller and the stand-in driver, seconds of wall time each
pytestmark = pytest.mark.slow

#: input_timeout + watchdog_period (defaults), plus 0.15 s for a loaded machine.
STOP_BOUND = INPUT_TIMEOUT + 0.05 + 0.15
#: Under sim time a dead simulator is noticed by its /clock liveliness lease.
SIM_STOP_BOUND = max(INPUT_TIMEOUT, CLOCK_LEASE) + 0.05 + 0.25


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def first_zero(cmds: list[Received]) -> Received:
    return next(c for c in cmds if max(abs(v) for v in c.data) == 0.0)


@pytest.mark.parametrize("sim_time", [False, True])
def test_a_dead_driver_gets_zeros_within_the_timeout(ctx: Context, sim_time: bool) -> None:
    with controller(ctx, sim_time=sim_time) as rig:
        rig.spin(3.0)
        assert rig.rover.commands[-1].data[0] > 1.0
        t_dead = time.monotonic()
        # no more sensors (and no more /clock). A simulator that merely pauses is
        # not dead (lockstep), so under sim time the driver must really go: its
        # publishers vanish with it and their liveliness is lost
        if sim_time:
            rig.rover.kill()
        else:
            rig.rover.alive = False
        rig.spin(1.0)
        after = rig.rover.commands_after(t_dead)
        zero = first_zero(after)
        assert zero.t - t_dead < (SIM_STOP_BOUND if sim_time else STOP_BOUND)
        assert zero.tag == WATCHDOG
        # and zeros keep coming (a driver with its own command timeout needs a stream)
        later = [c for c in after if c.t > zero.t]
        assert len(later) >= 10 and all(c.data == [0.0] * 4 for c in later)


def test_a_frozen_clock_stops_the_wheels_although_sensors_keep_coming(ctx: Context) -> None:
    with controller(ctx, sim_time=True) as rig:
        rig.spin(3.0)
        assert rig.rover.commands[-1].data[0] > 1.0
        t_freeze = time.monotonic()
        rig.rover.clock_frozen = True
        rig.spin(1.0)
        after = rig.rover.commands_after(t_freeze)
        zero = first_zero(after)
        assert zero.t - t_freeze < STOP_BOUND
        assert all(c.data == [0.0] * 4 for c in after if c.t > zero.t)
        # the clock resumes: the wheels ramp up again from zero
        rig.rover.clock_frozen = False
        rig.spin(2.0)
        assert rig.rover.commands[-1].data[0] > 1.0


def test_a_clock_that_jumps_back_stops_and_restarts_the_ramp(ctx: Context) -> None:
    alpha = DEFAULT_WHEEL_ACCELERATION        # the mux's alpha_max (config/controller.yaml)
    with controller(ctx, sim_time=True) as rig:
        rig.spin(3.0)
        held = rig.rover.commands[-1].data[0]
        assert held > 1.5
        t_reset = time.monotonic()
        rig.rover.sim_time_ns = 0             # the driver restarted: time back at 0
        rig.spin(2.0)
        after = rig.rover.commands_after(t_reset)
        zero = first_zero(after)
        assert zero.t - t_reset < STOP_BOUND
        # after the restart the command ramps from 0 at alpha_max by the data stamps:
        # never the held command in one period
        restarted = [c for c in after if c.t > zero.t and c.tag not in (None, WATCHDOG)]
        assert restarted
        t0 = restarted[0].tag
        assert t0 is not None
        for c in restarted:
            assert c.tag is not None
            assert c.data[0] <= alpha * (c.tag - t0) * 1e-9 + 1e-9
        assert_commands_safe(after)


def test_a_paused_simulator_is_not_stopped(ctx: Context) -> None:
    # a lockstep simulator pauses its clock and its sensors together while it steps,
    # however long; alive it must not be taken for dead (here it is in the same
    # process, as in the experiment runner: its liveliness lapses with its writes,
    # but it cannot have died)
    with controller(ctx, sim_time=True) as rig:
        rig.spin(3.0)
        held = rig.rover.commands[-1].data[0]
        assert held > 1.0
        t_pause = time.monotonic()
        rig.rover.alive = False               # paused, not gone
        rig.spin(1.0)
        assert all(c.data[0] > 1.0 for c in rig.rover.commands_after(t_pause)), \
            "a watchdog stop fired inside a pause"
        rig.rover.alive = True
        rig.spin(1.0)
        # resumes without a stop (no ramp from zero): the next commands are near the held one
        resumed = rig.rover.commands_after(t_pause + 1.0)
        assert resumed and min(c.data[0] for c in resumed) > 0.5 * held
