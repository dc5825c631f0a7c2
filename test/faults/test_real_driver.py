"""The controller against a stand-in real driver (issue: real-driver data shapes).

Joints split over two messages, in another order, with extra joints; 50 Hz joint
states; 20 Hz odometry stamped 50 ms behind the encoders; no IMU; no /clock.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from rclpy.context import Context
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from test.faults.rig import KP, ROVER, Controller, assert_commands_safe, controller
from test.rosutil import Collector, ros_context

# closed loop: the controller and the stand-in driver, seconds of wall time each
pytestmark = pytest.mark.slow

#: P-only M3 residual for slip s (core/control/pid.py): v/v_d = (1-s)(1+kp)/(1+kp(1-s)).
SLIP = 0.1
RESIDUAL = (1 - SLIP) * (1 + KP) / (1 + KP * (1 - SLIP))


@pytest.fixture
def ctx() -> Iterator[Context]:
    with ros_context() as c:
        yield c


def _run(rig: Controller, seconds: float = 6.0) -> Collector:
    slips = Collector(rig.rover.node, Float64MultiArray, "/slip_estimator/slip")
    rig.spin(seconds)
    return slips


def settled(slips: Collector) -> np.ndarray:
    """Median per wheel of the last 1.5 s of estimates (30 odometry samples): robust to
    a late timer on a loaded machine."""
    return np.median([m.data for m in slips.msgs[-30:]], axis=0)


def test_drives_a_real_driver_with_split_joints_lagging_odometry_and_no_imu(
        ctx: Context) -> None:
    with controller(ctx) as rig:
        slips = _run(rig)
        # the slip estimate pairs each odometry sample with the encoder sample nearest
        # its stamp (50 ms earlier than it arrives): the model's slip, 0.1, exactly
        assert len(slips.msgs) > 40
        np.testing.assert_allclose(settled(slips), [SLIP] * 4, atol=0.01)
        # M3 with k_p = 2 holds v_d = 0.2 m/s up to the P-only residual (0.964 v_d)
        assert rig.rover.settled_speed == pytest.approx(0.2 * RESIDUAL, rel=0.03)
        assert_commands_safe(rig.rover.commands)


@pytest.mark.parametrize("rates", ["empty", "nan"])
def test_rocker_rates_are_optional(ctx: Context, rates: str) -> None:
    def no_rates(msg: JointState) -> JointState:
        # JointState allows an empty velocity array; a driver without rate sensors
        # may also fill NaN for the joints it cannot measure
        msg.velocity = [] if rates == "empty" else [math.nan] * len(msg.name)
        return msg

    with controller(ctx) as rig:
        rig.rover.tamper["joints_other"] = no_rates
        slips = _run(rig)
        assert len(slips.msgs) > 40
        np.testing.assert_allclose(settled(slips), [SLIP] * 4, atol=0.01)
        assert rig.rover.settled_speed == pytest.approx(0.2 * RESIDUAL, rel=0.03)


def test_a_missing_joint_is_named_and_the_wheels_stay_stopped(
        ctx: Context, capfd: pytest.CaptureFixture[str]) -> None:
    gone = ROVER.roles.passive_joints[1]

    def drop_rocker(msg: JointState) -> JointState:
        keep = [i for i, n in enumerate(msg.name) if n != gone]
        msg.name = [msg.name[i] for i in keep]
        msg.position = [msg.position[i] for i in keep]
        msg.velocity = [msg.velocity[i] for i in keep]
        return msg

    with controller(ctx) as rig:
        rig.rover.tamper["joints_other"] = drop_rocker
        rig.spin(2.0)
        cmds = rig.rover.commands
        assert cmds, "the mux answers every period, with a stop"
        assert all(max(abs(v) for v in c.data) == 0.0 for c in cmds)
    err = capfd.readouterr().err
    # the joints that are missing and those that are not the rover's, by name
    assert f"missing joints ['{gone}']" in err
    assert "the inverse kinematics has no targets" in err
