"""A stop is obeyed within one control period, whatever the clock does (issue 19, item 1).

A zero /cmd_vel (the path follower's end of path is one) or an e-stop must give zero
wheel commands at once: not after the rate limiter's ramp, and not only once a
standing simulated clock moves again.  Under ``use_sim_time`` a simulator that
stands still but keeps publishing (its /clock repeats one time, its sensors come
stamped with it) is neither dead nor behind, so no fault fires and the limiter,
which advances by the data stamps, would hold the last command for as long as the
clock stands.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from rclpy.context import Context
from std_srvs.srv import SetBool

from test.faults.rig import Controller, Received, controller
from test.rosutil import ros_context

# closed loop: the controller and the stand-in driver, seconds of wall time each
pytestmark = pytest.mark.slow

#: One control period of the rig (20 Hz odometry) plus slack for a loaded machine [s]
#: of wall time; the stop itself does not wait for a period (it is answered on arrival).
STOP_BOUND = 0.1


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
def test_a_stop_gives_zero_wheel_commands_within_a_period(ctx: Context, clock: str,
                                                          how: str) -> None:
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
        t_ask = ask_stop(rig, how)
        rig.spin(1.0)
        after = rig.rover.commands_after(t_ask)
        zero = first_zero(after)
        assert zero is not None, f"no zero wheel command within 1 s of the {how}"
        latency = zero.t - t_ask
        print(f"{how} under a {clock} clock: zero wheel command after {latency * 1e3:.1f} ms")
        assert latency < STOP_BOUND
        # and the wheels stay stopped while the stop stands
        assert all(c.data == [0.0] * 4 for c in after if c.t > zero.t)
