"""The rover description: the rover file's, user YAML, URDF; validation with clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slipctl.core.offline.description import (
    DescriptionError,
    RoverDescription,
    WheelDescription,
    description_from_mapping,
)
from slipctl.core.offline.description_file import load_description_file
from slipctl.core.offline.urdf_wheels import default_description, description_from_urdf
from slipctl.paths import config_dir
from test import foreign


def test_default_description_is_eldorado2s_rover_file() -> None:
    d = default_description()
    assert d is default_description()                 # built once
    assert d.name == "ElDoradoII" and d.source.endswith("config/rovers/eldorado2.yaml")
    assert d.wheel_joints == tuple(f"wheel_{i}_joint" for i in range(1, 5))
    assert d.steering_joints == tuple(f"steering_{i}_joint" for i in range(1, 5))
    # wheel centres (+-l, +-d, -h) of the URDF (l 0.25, d 0.22, h 0.20 m), wheels
    # 1 FL, 2 RL, 3 RR, 4 FR (Fig. 9)
    l, w, h = 0.25, 0.22, 0.20
    np.testing.assert_allclose(d.positions, [[l, w, -h], [-l, w, -h], [-l, -w, -h],
                                             [l, -w, -h]], atol=1e-12)
    # r_s = r + lambda_s h of the ElDoradoII wheel: 0.092 + 0.5 * 0.010 m
    assert d.wheel_radius == pytest.approx(0.092)
    assert d.shearing_radius == pytest.approx(0.092 + 0.5 * 0.010)
    assert d.half_track == pytest.approx(0.22)
    assert d.spin_signs.tolist() == [1.0] * 4         # every axle along +y


def test_the_rover_files_urdf_alone_gives_the_same_wheels() -> None:
    urdf = (config_dir() / "rovers" / "eldorado2.urdf").read_text()
    d = description_from_urdf(urdf)
    p = default_description()
    assert d.wheel_joints == p.wheel_joints and d.steering_joints == p.steering_joints
    np.testing.assert_allclose(d.positions, p.positions, atol=1e-9)
    assert d.wheel_radius == pytest.approx(0.092)
    assert d.shearing_radius == d.wheel_radius  # not in a URDF


def test_an_old_rover_preset_file_is_refused_naming_the_way(tmp_path: Path) -> None:
    old = tmp_path / "old.yaml"
    old.write_text("rover:\n  name: X\n  geometry: {l: 0.25, d: 0.22, h: 0.2}\n")
    with pytest.raises(DescriptionError, match=r"old\.yaml: 'rover:' without 'urdf:'.*"
                       r"rover file"):
        load_description_file(old)


def test_foreign_urdf_other_root_and_positions() -> None:
    d = description_from_urdf(foreign.urdf_text())
    assert d.name == "scout" and d.base_frame == "base_link"
    assert d.wheel_joints == foreign.WHEELS
    assert d.steering_joints == (None,) * 4
    # positions relative to base_link, not to the root base_footprint (0.23 m below)
    np.testing.assert_allclose(d.positions, foreign.POSITIONS, atol=1e-9)
    assert d.wheel_radius == pytest.approx(foreign.RADIUS)
    picked = description_from_urdf(foreign.urdf_text(), wheel_joints=["fl_wheel", "fr_wheel"])
    assert picked.wheel_joints == ("fl_wheel", "fr_wheel")
    with pytest.raises(DescriptionError, match="no joints nope"):
        description_from_urdf(foreign.urdf_text(), wheel_joints=["nope"])
    with pytest.raises(DescriptionError, match="not well-formed"):
        description_from_urdf("<robot><link></robot>")


YAML = """rover_description:
  name: tracked_cart
  wheel_radius: 0.1
  shearing_radius: 0.105
  wheels:
    - {joint: left_wheel, position: [0.0, 0.2, 0.0], steering_joint: left_steer}
    - {joint: right_wheel, position: [0.0, -0.2, 0.0]}
"""


def test_user_yaml_and_its_errors(tmp_path: Path) -> None:
    f = tmp_path / "rover.yaml"
    f.write_text(YAML)
    d = load_description_file(f)
    assert d.wheel_joints == ("left_wheel", "right_wheel")
    assert d.steering_joints == ("left_steer", None)
    assert (d.wheel_radius, d.shearing_radius) == (0.1, 0.105)
    assert description_from_mapping(d.to_dict()) == RoverDescription(
        d.name, d.wheels, d.wheel_radius, d.shearing_radius, d.base_frame, d.source)
    bad = {
        "wheel_radius: 0.1": ("wheel_radius: -0.1", r"wheel_radius = -0\.1 must be in"),
        "[0.0, -0.2, 0.0]": ("[0.0, -0.2]", r"wheels\[1\]\.position = \[0\.0, -0\.2\]"),
        "right_wheel": ("left_wheel", "duplicate wheel joint names left_wheel"),
        "  name: tracked_cart": ("  nmae: tracked_cart", "unknown keys nmae"),
    }
    for old, (new, match) in bad.items():
        f.write_text(YAML.replace(old, new))
        with pytest.raises(DescriptionError, match=match):
            load_description_file(f)
    f.write_text("just: text\n")
    with pytest.raises(DescriptionError, match="expected a 'rover_description:'"):
        load_description_file(f)
    with pytest.raises(DescriptionError, match="No such file"):
        load_description_file(tmp_path / "missing.yaml")


def test_validation_refuses_inconsistent_wheels() -> None:
    w = WheelDescription("a", (0.0, 0.1, 0.0))
    with pytest.raises(DescriptionError, match="same position"):
        RoverDescription("r", (w, WheelDescription("b", (0.0, 0.1, 0.0))), 0.1, 0.1)
    with pytest.raises(DescriptionError, match="both wheel and steering: a"):
        RoverDescription("r", (WheelDescription("a", (0, 0, 0), "s"),
                               WheelDescription("s", (1, 0, 0), "a")), 0.1, 0.1)
    with pytest.raises(DescriptionError, match="three finite numbers"):
        WheelDescription("a", (0.0, float("nan"), 0.0))
    with pytest.raises(DescriptionError, match="no wheels"):
        RoverDescription("r", (), 0.1, 0.1)


def test_wheel_kinds_and_effective_track_from_yaml() -> None:
    import math as _m

    base = {"name": "m", "wheel_radius": 0.05, "effective_track": 0.5,
            "wheels": [{"joint": "a", "position": [0.2, 0.17, 0.0], "kind": "mecanum",
                        "roller_angle": -_m.pi / 4},
                       {"joint": "b", "position": [0.2, -0.17, 0.0], "kind": "omni"},
                       {"joint": "c", "position": [-0.2, 0.0, 0.0]}]}
    d = description_from_mapping(base)
    assert [w.kind for w in d.wheels] == ["mecanum", "omni", "standard"]
    # cot(-45 deg) = -1, omni: cot(90 deg) = 0, standard 0
    np.testing.assert_allclose(d.drive_cotangents(), [-1.0, 0.0, 0.0], atol=1e-12)
    # track = 2 mean |y| = 2 (0.17 + 0.17 + 0) / 3; offsets scaled by 0.5 / track
    np.testing.assert_allclose(d.travel_positions[:, 1],
                               np.array([0.17, -0.17, 0.0]) * 0.5 / (2 * 0.34 / 3))
    assert description_from_mapping(d.to_dict()) == d
    bad = {**base, "wheels": [{"joint": "a", "position": [0, 0, 0], "kind": "mecanum"}]}
    with pytest.raises(DescriptionError, match="a mecanum wheel needs its roller_angle"):
        description_from_mapping(bad)
    bad = {**base, "wheels": [{"joint": "a", "position": [0, 0, 0], "kind": "tracked"}]}
    with pytest.raises(DescriptionError, match="kind 'tracked' is not one of standard"):
        description_from_mapping(bad)
    bad = {**base, "wheels": [{"joint": "a", "position": [0, 0, 0], "roller_angle": 0.7}]}
    with pytest.raises(DescriptionError, match=r"roller_angle 0.7 given for a standard wheel"):
        description_from_mapping(bad)
