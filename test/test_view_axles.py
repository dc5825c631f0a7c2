"""The 3-D view of rovers in the URDF patterns of public rovers (issue 26, items 1, 6):
a base_footprint root is reachable from odom, and each wheel's drawn forward direction
is the simulator's, whatever its axle (test/support/axle_rovers.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim_bridge.config import SimConfig
from sim_bridge.rover import sim_rover
from sim_bridge.world import SimWorld
from slipctl.core.kinematics.rotations import quaternion_from_rotation, rotation_from_rpy
from slipctl.foxglove import derived as dv
from slipctl.foxglove.frames import by_child, compose
from slipctl.foxglove.rover_tree import load_view_rover
from test.support.axle_rovers import FOOTPRINT_Z, write_rover


def test_every_link_under_a_footprint_root_is_reachable_from_odom(tmp_path: Path) -> None:
    tree = load_view_rover(str(write_rover(tmp_path, "footprint")))
    assert (tree.base_link, tree.root_link) == ("base_link", "base_footprint")
    R = rotation_from_rpy(0.1, -0.2, 0.7)
    pos = np.array([1.0, -2.0, 0.3])
    d = dv.Derived(tree)
    d.set_odom({"header": {"stamp": {"sec": 3, "nanosec": 0}},
                "pose": {"pose": {"position": dict(zip("xyz", pos, strict=True)),
                                  "orientation": dict(zip("xyzw", quaternion_from_rotation(R),
                                                          strict=True))}}})
    names = list(tree.joints)
    tfs = [*d.transforms(), *d.static_transforms()]
    assert not [t for t in tfs if t.child == "base_link" and t.parent == "odom"]
    tfs += tree.joint_tf(names, [0.0] * len(names), 0)
    for link in tree.model.urdf.links:                # every link, laser included
        by_child(tfs, link)
    # odom -> base_footprint -> base_link is /odom's pose of base_link
    p, Rb = compose(by_child(tfs, "base_link"))
    np.testing.assert_allclose(p, pos, atol=1e-12)
    np.testing.assert_allclose(Rb, R, atol=1e-12)
    # the footprint FOOTPRINT_Z below base_link, the laser 0.4 m above it, 0.1 m ahead
    p, _ = compose(by_child(tfs, "base_footprint"))
    np.testing.assert_allclose(p, pos + R @ [0.0, 0.0, -FOOTPRINT_Z], atol=1e-12)
    p, _ = compose(by_child(tfs, "laser"))
    np.testing.assert_allclose(p, pos + R @ [0.1, 0.0, 0.4 - FOOTPRINT_Z], atol=1e-12)


def test_a_rooted_rover_still_hangs_from_odom_at_base_link() -> None:
    tree = load_view_rover("skid4")
    t = tree.odom_tf((1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0), 7)
    assert (t.parent, t.child, t.translation, t.rotation) == (
        "odom", "base_link", (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0))


@pytest.mark.parametrize("pattern", ["z", "-y", "mixed"])
def test_the_drawn_forward_directions_are_the_simulators(tmp_path: Path,
                                                         pattern: str) -> None:
    path = write_rover(tmp_path, pattern)
    tree = load_view_rover(str(path))
    with SimWorld(SimConfig(terrain="flat", rover=sim_rover(str(path)))) as w:
        w.step(50)
        s = w.state()
    R = np.asarray(rotation_from_rpy(0.0, 0.0, 0.0))
    centres, forward, _ = tree.wheel_frames(s.position, R, {})
    # the contact's wheel frame (f = a x n, a the joint axis) and the view's (s x z):
    # the same unit vector, +x for an axle +y, -x for an axle -y
    np.testing.assert_allclose(forward, s.wheels.wheel_frame[:, 0, :], atol=1e-3)
    expect = {"z": [1, 1, 1, 1], "-y": [-1, -1, -1, -1], "mixed": [1, -1, 1, -1]}[pattern]
    np.testing.assert_allclose(forward[:, 0], expect, atol=1e-3)
    assert np.allclose(centres[:, 2], s.position[2] - 0.05, atol=2e-3)
