"""The contact-normal estimate (IMU attitude + rocker angles only) against the
simulator's true terrain normals under each wheel, on the paper's rough terrains.

The estimate sees chord slopes between contact points, not the local tangent, so it
cannot be exact on bumps; the check bounds its error where it matters (the mean over a
traverse) and guards against a gross error (a wrong frame or sign would give tens of
degrees).  The figures are reported in docs/controller-core.md.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim_bridge.config import SimConfig
from sim_bridge.world import SimWorld
from slipctl.core.kinematics.rotations import rotation_from_quaternion
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.rover_file import default_rover


def normal_errors(terrain: str, seconds: float = 8.0, omega: float = 2.0) -> np.ndarray:
    """Angles [deg] between estimated and true normals, sampled every 0.1 s while driving."""
    errs = []
    rover = DrivenRover.from_model(default_rover())   # the rover the world plays by default
    with SimWorld(SimConfig(terrain=terrain)) as world:
        world.step(1000)                   # settle after the drop onto the terrain
        world.set_wheel_velocity_targets([omega] * rover.n_wheels)
        for _ in range(int(seconds / 0.1)):
            world.step(100)
            st = world.state()
            R = rotation_from_quaternion(*st.orientation)
            q, _ = rover.joint_vectors([st.joint(name)[0] for name in rover.chain_joints], None)
            est = rover.kinematics.contact_normals(R, q, "triangle")
            true = st.wheels.contact_normal
            cos = np.clip(np.sum(est * true, axis=1), -1.0, 1.0)
            errs.append(np.degrees(np.arccos(cos)))
    return np.array(errs)


def test_nearly_exact_on_flat_ground() -> None:
    # on one plane every wheel centre is one loaded radius above it: the estimate is exact
    # but for unequal sinkage (load transfer while accelerating: measured max 0.9 deg)
    e = normal_errors("flat", seconds=3.0)
    assert e.mean() < 0.3
    assert e.max() < 2.0


# measured (TRIANGLE, 8 s at 2 rad/s): bumped mean 0.5 deg, p95 1.9 deg; random mean 3.6 deg,
# p95 17 deg (its 0.25 m correlation length is shorter than the 0.5 m wheelbase)
@pytest.mark.parametrize(("terrain", "mean_limit", "p95_limit"), [
    ("bumped_unsymmetrical", 2.0, 5.0), ("random_rough", 6.0, 25.0)])
def test_bounded_on_rough_terrain(terrain: str, mean_limit: float, p95_limit: float) -> None:
    e = normal_errors(terrain)
    assert e.mean() < mean_limit
    assert np.percentile(e, 95) < p95_limit
