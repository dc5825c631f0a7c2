"""The bag tools' description YAML as a controller node's ``rover:=`` (issue 29, item 4):
docs/rovers.md promises one format for every tool, and the estimator used to answer
``expected a 'rover:' mapping``."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.parameter import Parameter

from slipctl.core.errors import DomainError
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.kinematics.rotations import rotation_from_rpy
from slipctl.core.offline.description import (
    DescriptionError,
    RoverDescription,
    WheelDescription,
)
from slipctl.core.offline.description_rover import (
    description_urdf,
    load_controller_rover,
    rover_from_description,
)
from slipctl.core.offline.urdf_wheels import rover_description
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.limits import DEFAULT_STEERING_ANGLE, DEFAULT_WHEEL_VELOCITY
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.rover_file import load_rover_file
from slipctl.nodes.slip_estimator import SlipEstimatorNode
from slipctl.ros.paramspec import NodeParameterError
from slipctl.ros.rover_source import load_rover_param
from test.rosutil import ros_context
from test.support import mecanum


def write(tmp_path: Path, doc: object, name: str = "rover.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


def test_a_rigid_rover_through_its_description_is_driven_as_through_its_rover_file() -> None:
    # skid4 is rigid (four wheels straight on the body): its description holds all of
    # its kinematics, so Eq. 14 gives the same wheel speeds both ways; only the speed
    # limit is the URDF's in one and the default in the other (a description has none)
    model = load_rover_file(rover_file_path("skid4"))
    again = rover_from_description(rover_description(model))
    a, b = DrivenRover.from_model(model), DrivenRover.from_model(again)
    assert b.omega_max == pytest.approx(DEFAULT_WHEEL_VELOCITY)
    assert a.drives_like(dataclasses.replace(b, omega_max=a.omega_max))
    np.testing.assert_allclose(again.positions, model.positions, atol=1e-12)
    assert again.wheel.r_s == pytest.approx(model.wheel.r_s, abs=1e-12)
    ka, kb = ChainKinematics(model.joint_table()), ChainKinematics(again.joint_table())
    rng = np.random.default_rng(29)
    for _ in range(50):
        R = rotation_from_rpy(*rng.uniform(-0.3, 0.3, 3))
        v, yaw = rng.uniform(-0.4, 0.4), rng.uniform(-1.0, 1.0)
        w_body = rng.uniform(-0.5, 0.5, 3)
        ta = ka.command(R, np.zeros(len(model.joint_table().names)), v, yaw, w_body=w_body)
        tb = kb.command(R, np.zeros(len(again.joint_table().names)), v, yaw, w_body=w_body)
        np.testing.assert_allclose(tb.v, ta.v, rtol=0.0, atol=1e-12)


def test_the_mecanum_description_keeps_its_wheels_kinds_and_radii(tmp_path: Path) -> None:
    model = load_controller_rover(write(tmp_path, mecanum.description_yaml()))
    assert model.wheel_joints == mecanum.WHEELS
    np.testing.assert_allclose(model.positions, mecanum.POSITIONS, atol=1e-12)
    assert model.wheel.r == pytest.approx(mecanum.RADIUS)
    assert model.wheel.r_s == pytest.approx(mecanum.RADIUS)      # no shearing radius given
    assert model.steering_joints == () and model.rigid
    assert all(model.wheel_kinds[j][0] == "mecanum" for j in mecanum.WHEELS)
    angles = [model.wheel_kinds[j][1] for j in mecanum.WHEELS]
    np.testing.assert_allclose(angles, mecanum.GAMMA, atol=1e-12)
    # what it did not say is said once each: the rigid body and width, the soil, the limits
    text = " ".join(model.warnings)
    assert "rover_description" in text and "soil" in text and "velocity limit" in text


def test_a_lugged_steered_mirrored_wheel() -> None:
    # r_s = r + lambda_s * h with lambda_s 1: h = r_s - r exactly; the steering joint
    # turns the wheel about z at its centre; spin -1 writes the axle along -y
    desc = RoverDescription("two", (
        WheelDescription("left", (0.0, 0.3, 0.0), "left_steer"),
        WheelDescription("right", (0.0, -0.3, 0.0), None, spin=-1)), 0.1, 0.11)
    model = rover_from_description(desc)
    assert model.wheel.h == pytest.approx(0.01) and model.wheel.r_s == pytest.approx(0.11)
    assert model.steering_joints == ("left_steer",)
    assert model.limits["left_steer"]["upper"] == pytest.approx(DEFAULT_STEERING_ANGLE)
    assert DrivenRover.from_model(model).spin == (1, -1)
    assert 'name="right"' in description_urdf(desc) and "0.0 -1.0 0.0" in description_urdf(desc)


def test_a_shearing_radius_below_the_wheel_radius_is_refused() -> None:
    desc = RoverDescription("small", (WheelDescription("w", (0.0, 0.2, 0.0)),
                                      WheelDescription("v", (0.0, -0.2, 0.0))), 0.1, 0.09)
    with pytest.raises(DescriptionError, match=r"shearing_radius 0.09 m is below"):
        rover_from_description(desc)


def test_a_node_names_the_description_problem(tmp_path: Path) -> None:
    bad = write(tmp_path, {"rover_description": {"name": "x", "wheel_radius": 0.1,
                                                 "wheels": []}})
    with pytest.raises(NodeParameterError) as err:
        load_rover_param("slip_estimator", str(bad))
    assert str(bad) in str(err.value) and "'wheels'" in str(err.value)
    assert isinstance(err.value.__cause__, DomainError)


def test_the_slip_estimator_takes_a_description(tmp_path: Path) -> None:
    path = write(tmp_path, mecanum.description_yaml())
    with ros_context() as ctx:
        node = SlipEstimatorNode(context=ctx, parameter_overrides=[
            Parameter("rover", value=str(path))])
        try:
            assert node._tracker.rover.wheel_joints == mecanum.WHEELS
            assert node._tracker.rover.r_s == pytest.approx(mecanum.RADIUS)
        finally:
            node.destroy_node()
    assert math.isfinite(mecanum.RADIUS)
