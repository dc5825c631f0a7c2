"""A stop is obeyed whatever the clock does (issue 19, item 1; issue 28, item 1).

An e-stop must give zero wheel commands at once, within one control period.  A zero
/cmd_vel (the path follower's end of path is one) winds the wheels down at
``stop_deceleration`` (issue 28: no swing back at the stop), so its wheels are at zero
within ``omega / stop_deceleration`` plus one period, never later, and not only once a
standing simulated clock moves again.  Under ``use_sim_time`` a simulator that
stands still but keeps publishing (its /clock repeats one time, its sensors come
stamped with it) is neither dead nor behind, so no fault fires and a ramp that
advanced by the data stamps alone would hold the last command for as long as the
clock stands: the wind-down counts the watchdog's steady clock once the simulated one
has stood for ``CLOCK_STANDS`` (then the whole time it stood).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator

import pytest
from rclpy.context import Context
from std_srvs.srv import SetBool

from slipctl.core.control.stop import CLOCK_STANDS
from slipctl.core.rover.limits import DEFAULT_STOP_DECELERATION
from test.faults.rig import Controller, Received, controller
from test.rosutil import ros_context

# closed loop: the controller and the stand-in driver, seconds of wall time each
pytestmark = pytest.mark.slow

#: One control period of the rig (20 Hz odometry) plus slack for a loaded machine [s]
#: of wall time; the stop itself does not wait for a period (it is answered on arrival).
STOP_BOUND = 0.1
#: The mux's watchdog period [s] (its default): a wind-down without targets that
#: advance counts the steady clock at its ticks.
WATCHDOG_PERIOD = 0.05


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def first_zero(cmds: list[Received]) -> Received | None:
    return next((c for c in cmds if max(abs(v) for v in c.data) == 0.0), None)


def ask_stop(rig: Controller, how: str) -> float:
    """Ask for a stop; the steady time [s] the request left (the zero /cmd_vel's send,
    or the e-stop call)."""
    if how == "e-stop":
        client = rig.rover.node.create_client(SetBool, "/wheel_command_mux/estop")
        assert client.wait_for_service(timeout_sec=10.0)
        t = time.monotonic()
        client.call_async(SetBool.Request(data=True))
        return t
    before = len(rig.cmd.sent)
    rig.cmd.v = 0.0
    while not any(v == 0.0 for _, v, _ in rig.cmd.sent[before:]):
        rig.ex.spin_once(timeout_sec=0.005)
    return next(t for t, v, _ in rig.cmd.sent[before:] if v == 0.0)


@pytest.mark.parametrize(("clock", "how"), [("still", "zero /cmd_vel"), ("still", "e-stop"),
                                            ("running", "zero /cmd_vel")])
def test_a_stop_gives_zero_wheel_commands_in_time(ctx: Context, clock: str, how: str) -> None:
    with controller(ctx, sim_time=True) as rig:
        rig.spin(3.0)
        assert rig.rover.commands[-1].data[0] > 1.0
        if clock == "still":
            rig.rover.time_still = True
            t_still = time.monotonic()
            rig.spin(0.5)
            # no fault: the wheels keep turning while time stands (a paused simulator)
            held = rig.rover.commands_after(t_still + 0.1)
            assert held and all(c.data[0] > 1.0 for c in held)
        omega0 = max(abs(v) for v in rig.rover.commands[-1].data)
        # a zero /cmd_vel: the fastest wheel down at stop_deceleration (3 rad/s^2: about
        # 0.7 s from 2.2 rad/s), within one watchdog period more; an e-stop: at once
        duration = omega0 / DEFAULT_STOP_DECELERATION if how == "zero /cmd_vel" else 0.0
        t_ask = ask_stop(rig, how)
        rig.spin(1.0 + duration)
        after = rig.rover.commands_after(t_ask)
        zero = first_zero(after)
        assert zero is not None, f"no zero wheel command within {1.0 + duration:.1f} s of the {how}"
        latency = zero.t - t_ask
        print(f"{how} under a {clock} clock: zero wheel command after {latency * 1e3:.1f} ms "
              f"(from {omega0:.2f} rad/s; wind-down {duration * 1e3:.0f} ms)")
        # under a standing clock the steady clock counts once it has stood CLOCK_STANDS
        bound = max(duration, CLOCK_STANDS) if duration and clock == "still" else duration
        assert latency < bound + WATCHDOG_PERIOD + STOP_BOUND
        if duration:
            # decelerated, not zeros at once: more than half the wind-down's time, through
            # values between (the rig's simulated clock need not keep pace with the wall
            # clock, so no value is pinned to a wall time), never up again on the way
            assert latency > 0.5 * duration
            way = [max(abs(v) for v in c.data) for c in after if c.t <= zero.t]
            assert all(b <= a + 1e-12 for a, b in itertools.pairwise(way))
            assert sum(0.1 * omega0 < w < 0.9 * omega0 for w in way) >= 3
        # and the wheels stay stopped while the stop stands
        assert all(c.data == [0.0] * 4 for c in after if c.t > zero.t)
