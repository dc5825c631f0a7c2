"""Pure-pursuit path follower (the experiments' /cmd_vel source)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.control.path_follow import PathFollower, PathFollowerParams, straight_line
from slipctl.core.validation import ParameterError


def _drive(f: PathFollower, pose: tuple[float, float, float], dt: float = 0.05,
           steps: int = 2000) -> tuple[list[tuple[float, float, float]], list[float]]:
    """Ideal unicycle driven by the follower; returns poses and cross-track errors."""
    x, y, yaw = pose
    poses, cross = [], []
    for _ in range(steps):
        c = f.update(x, y, yaw)
        cross.append(c.cross_track)
        if c.done:
            break
        x += c.v_d * math.cos(yaw) * dt
        y += c.v_d * math.sin(yaw) * dt
        yaw += c.yaw_rate * dt
        poses.append((x, y, yaw))
    return poses, cross


def test_straight_line_converges_and_stops_at_the_end() -> None:
    path = straight_line((0.0, 0.0), 0.0, 3.0)
    f = PathFollower(path, PathFollowerParams(speed=0.1, lookahead=0.4, goal_tolerance=0.05))
    poses, cross = _drive(f, (0.0, 0.3, 0.3))
    x, y, _ = poses[-1]
    assert f.update(x, y, 0.0).done
    # stops at the goal (within the tolerance plus one step of 0.1*0.05 m)
    assert math.hypot(x - 3.0, y) < 0.05 + 0.005
    # starting 0.3 m left of the line (path to the robot's right: cross-track < 0)
    assert cross[0] == pytest.approx(-0.3)
    # converged: the last metre is within 1 cm of the line
    assert max(abs(p[1]) for p in poses if p[0] > 2.0) < 0.01
    # latched: stays stopped even if pushed back from the goal
    c = f.update(2.0, 0.0, 0.0)
    assert c.done and c.v_d == 0.0 and c.yaw_rate == 0.0


def test_waypoints_followed_in_order() -> None:
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    f = PathFollower(path, PathFollowerParams(speed=0.2, lookahead=0.3, yaw_rate_max=1.0))
    poses, _ = _drive(f, (0.0, 0.0, 0.0))
    xy = np.array([p[:2] for p in poses])
    assert np.linalg.norm(xy[-1] - [2.0, 2.0]) < 0.06
    # corner cut by at most ~ lookahead/2 (pure pursuit rounds the 90 deg corner)
    d_corner = np.min(np.linalg.norm(xy - [2.0, 0.0], axis=1))
    assert d_corner < 0.3
    assert f.length == pytest.approx(4.0)


def test_turn_direction_and_limits() -> None:
    f = PathFollower(straight_line((0.0, 0.0), 0.0, 5.0),
                     PathFollowerParams(speed=0.1, lookahead=0.5, yaw_rate_max=0.2))
    # robot 0.2 m right of the line, heading along it: turn left (positive yaw rate);
    # target (0.5, 0) seen at (0.5, 0.2): kappa = 2*0.2/0.29, yaw rate = 0.1*kappa = 0.138
    c = f.update(0.0, -0.2, 0.0)
    assert c.yaw_rate == pytest.approx(0.1 * 2 * 0.2 / 0.29)
    assert c.cross_track == pytest.approx(0.2)
    # facing away: clipped at yaw_rate_max
    assert abs(f.update(0.0, -0.2, math.pi / 2 + 1.0).yaw_rate) == pytest.approx(0.2)


def test_slow_down_and_bad_pose() -> None:
    f = PathFollower(straight_line((0.0, 0.0), 0.0, 2.0),
                     PathFollowerParams(speed=0.2, slow_down_distance=1.0,
                                        min_speed_fraction=0.25))
    assert f.update(0.0, 0.0, 0.0).v_d == pytest.approx(0.2)
    assert f.update(1.5, 0.0, 0.0).v_d == pytest.approx(0.1)      # 0.5 m left: half speed
    assert f.update(1.9, 0.0, 0.0).v_d == pytest.approx(0.05)     # floor 0.25*0.2
    c = f.update(float("nan"), 0.0, 0.0)
    assert c.v_d == 0.0 and not c.done


def test_validation() -> None:
    with pytest.raises(ParameterError, match="shape"):
        PathFollower([[0.0, 0.0]])
    with pytest.raises(ParameterError, match="repeated"):
        PathFollower([[0.0, 0.0], [0.0, 0.0]])
    with pytest.raises(ParameterError, match=r"path\.speed"):
        PathFollowerParams(speed=0.0)
