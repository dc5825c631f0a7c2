"""A skid-steer's effective track (issue 28 item 4): the table by curvature, its fit
from a turning run, the rover-file key and ``slipctl rover calibrate``."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from slipctl.core.kinematics.skid_turning import (
    TurningTableError,
    TurningTracks,
    curvature_of,
    turn_share,
)
from slipctl.core.offline.turning_fit import TurnFitError, TurnFitSettings, fit_turning
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.rover_file import RoverFileError, load_rover_file

#: skid4's wheels (config/rovers/skid4.yaml): fl, rl on the left, rr, fr on the right.
LATERAL = np.array([0.2854, 0.2854, -0.2854, -0.2854])
SPIN = np.ones(4)
R_S = 0.1726
TRACK = 0.5708


def turning_run(b_eff: float, *, v: float = 0.1, yaw_w: float = 0.2, eta: float = 0.9,
                n: int = 400, noise: float = 0.002, seed: int = 3
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wheel speeds of a rigid-body command ``(v / eta, yaw_w)`` and the body's motion:
    speed ``v``, yaw rate ``yaw_w * TRACK / b_eff`` (the effective-track model), with
    Gaussian noise of ``noise`` [m/s, rad/s] on the measured motion."""
    rng = np.random.default_rng(seed)
    v_w = np.full(n, v / eta)
    u = v_w[:, None] - yaw_w * LATERAL[None, :]          # Eq. 14 on flat ground
    omega = u / R_S
    speed = v + noise * rng.standard_normal(n)
    yaw = yaw_w * TRACK / b_eff + noise * rng.standard_normal(n)
    return omega, speed, yaw


def test_the_fit_recovers_a_known_effective_track() -> None:
    # the measured yaw rate is the wheels' 0.2 rad/s times 0.5708 / 1.6 = 0.0714 rad/s,
    # with 0.002 rad/s noise over 400 samples: B_eff within 2 %, the speed factor 0.9
    omega, v, yaw = turning_run(1.6)
    fit = fit_turning(omega, v, yaw, LATERAL, SPIN, R_S)
    assert fit.track == pytest.approx(TRACK)
    assert fit.overall.effective_track == pytest.approx(1.6, rel=0.02)
    assert fit.overall.speed_factor == pytest.approx(0.9, rel=0.02)
    # the residuals are the noise: RMS about 0.002 rad/s and m/s
    assert 0.001 < fit.overall.yaw_rms < 0.003
    assert 0.001 < fit.overall.speed_rms < 0.003
    # one curvature (0.0714 / 0.1 = 0.71 1/m): one bin, so one number, no table
    assert len(fit.bins) == 1 and fit.table is None
    assert fit.rover_file_keys() == {"effective_track": pytest.approx(1.6, rel=0.02)}


def test_the_fit_gives_a_table_by_curvature_and_turning_in_place() -> None:
    # three runs: a wide arc (B 1.43 m: 0.1 rad/s wheels -> 0.040 rad/s at 0.1 m/s,
    # 0.40 1/m), a tight one (B 2.5 m: 0.4 rad/s -> 0.091 rad/s, 0.91 1/m) and turning
    # on the spot (B 1.8 m)
    parts = [turning_run(1.43, yaw_w=0.1, seed=1), turning_run(2.5, yaw_w=0.4, seed=2),
             turning_run(1.8, v=0.0, eta=1.0, yaw_w=0.4, seed=4)]
    omega = np.concatenate([p[0] for p in parts])
    v = np.concatenate([p[1] for p in parts])
    yaw = np.concatenate([p[2] for p in parts])
    fit = fit_turning(omega, v, yaw, LATERAL, SPIN, R_S)
    assert fit.table is not None
    assert len(fit.table.curvatures) == 2
    np.testing.assert_allclose(fit.table.curvatures, [0.40, 0.91], rtol=0.05)
    np.testing.assert_allclose(fit.table.tracks, [1.43, 2.5], rtol=0.02)
    assert fit.table.in_place == pytest.approx(1.8, rel=0.02)
    # one number cannot hold the three: the table's residual is the noise, the single
    # track's several times more
    assert fit.table_yaw_rms < 0.003 < fit.overall.yaw_rms
    keys = fit.rover_file_keys()["effective_track_by_curvature"]
    assert set(keys) == {fit.table.curvatures[0], fit.table.curvatures[1], "in_place"}


def test_the_body_lag_after_a_command_change_is_left_out() -> None:
    from slipctl.core.offline.turning_fit import steady

    # 8 s at 50 Hz; the body yaws at the model's rate only from 0.5 s after the start
    # (before: 0): over all samples that lag biases B_eff up by the lost share; with the
    # times, samples count once the wheels held for settle = 1 s, so B_eff is exact
    omega, v, yaw = turning_run(1.6, n=400, noise=0.0)
    t = np.arange(400) / 50.0
    yaw = np.where(t < 0.5, 0.0, yaw)
    biased = fit_turning(omega, v, np.where(t < 0.5, 0.011, yaw), LATERAL, SPIN, R_S)
    # 25 of 400 samples at 0.011 instead of 0.0714 rad/s: c falls by about 25/400 *
    # (1 - 0.011 / 0.0714) = 5.3 %, B_eff rises as much (to about 1.69 m)
    assert biased.overall.effective_track == pytest.approx(1.6 / (1 - 0.0529), rel=0.01)
    fit = fit_turning(omega, v, yaw, LATERAL, SPIN, R_S, t=t)
    assert fit.overall.effective_track == pytest.approx(1.6, rel=1e-9)
    assert fit.turning_samples == 400 - 50                 # the first second left out
    # a change of command restarts the wait: 1 s after it
    v_w, yaw_w = np.full(400, 0.1), np.where(t < 4.0, 0.2, 0.4)
    ok = steady(t, v_w, yaw_w, 1.0)
    assert not ok[:50].any() and ok[50:200].all()
    assert not ok[200:250].any() and ok[250:].all()


def test_a_timed_run_gives_one_point_per_held_command() -> None:
    # 4 s at 0.1 rad/s (B 1.5 m) then 4 s at 0.14 rad/s (B 1.9 m), wheels at 0.1 / 0.9
    # m/s: wheels' curvatures 0.9 and 1.26 1/m, one curvature bin apart at most; timed,
    # each held command is its own point, keyed by its measured curvature (0.1 * 0.5708
    # / 1.5 / 0.1 = 0.381 and 0.14 * 0.5708 / 1.9 / 0.1 = 0.421 1/m), the first second of
    # each left out
    a = turning_run(1.5, yaw_w=0.1, n=200, noise=0.0)
    b = turning_run(1.9, yaw_w=0.14, n=200, noise=0.0)
    omega, v, yaw = (np.concatenate([x, y]) for x, y in zip(a, b, strict=True))
    t = np.arange(400) / 50.0
    fit = fit_turning(omega, v, yaw, LATERAL, SPIN, R_S, t=t)
    assert [f.samples for f in fit.bins] == [150, 150]
    np.testing.assert_allclose([f.effective_track for f in fit.bins], [1.5, 1.9], rtol=1e-9)
    np.testing.assert_allclose([f.curvature for f in fit.bins],
                               [0.1 * TRACK / 1.5 / 0.1, 0.14 * TRACK / 1.9 / 0.1], rtol=1e-9)


def test_the_bins_follow_the_wheels_curvature_not_the_measured_one() -> None:
    # one command (wheels at 0.4 rad/s, 0.1 m/s / 0.9) whose measured yaw rate scatters
    # widely (stick-slip: 0.4 * 0.5708 / 3.2 = 0.0714 rad/s +- 0.03): binned by the
    # measured curvature (0.71 1/m +- 0.3) it would split into bins whose B_eff follows
    # the scatter; binned by the wheels' curvature (3.6 1/m for every sample) it is one
    # bin, and its B_eff is the mean's, 3.2 m, within the noise's 0.03 / sqrt(1000)
    omega, v, yaw = turning_run(3.2, yaw_w=0.4, noise=0.03, n=1000)
    fit = fit_turning(omega, v, yaw, LATERAL, SPIN, R_S)
    assert len(fit.bins) == 1
    assert fit.bins[0].effective_track == pytest.approx(3.2, rel=0.03)


def test_a_run_without_turning_is_refused() -> None:
    omega, v, yaw = turning_run(1.6, yaw_w=0.0)
    with pytest.raises(TurnFitError, match="no turning: 0 samples turn"):
        fit_turning(omega, v, yaw, LATERAL, SPIN, R_S)
    with pytest.raises(TurnFitError, match="do not match"):
        fit_turning(omega[:, :3], v, yaw, LATERAL, SPIN, R_S)
    with pytest.raises(TurnFitError, match="track 0 m"):
        fit_turning(omega, v, yaw, np.zeros(4), SPIN, R_S)
    with pytest.raises(TurnFitError, match="min_samples"):
        TurnFitSettings(min_samples=1)


def test_the_table_interpolates_in_the_turn_share() -> None:
    table = TurningTracks((0.25, 1.0), (1.4, 2.0), in_place=1.8)
    # turn share kappa / (1 + kappa): 0.2 at 0.25 1/m, 0.5 at 1, 1 in place
    assert turn_share(0.25) == pytest.approx(0.2)
    assert turn_share(math.inf) == 1.0
    assert table.track_at(0.25) == pytest.approx(1.4)
    assert table.track_at(0.1) == pytest.approx(1.4)            # held below the table
    # 0.5 1/m: share 1/3, a third of the way from 0.2 to 0.5 -> 1.4 + 0.6 * (0.1333 /
    # 0.3) = 1.6667
    assert table.track_at(0.5) == pytest.approx(1.4 + 0.6 * (1 / 3 - 0.2) / 0.3)
    # 3 1/m: share 0.75, halfway from 0.5 (2.0 m) to 1 (1.8 m)
    assert table.track_at(3.0) == pytest.approx(1.9)
    assert table.track_for(0.0, 0.3) == pytest.approx(1.8)      # turning in place
    assert table.track_for(0.2, -0.05) == pytest.approx(1.4)    # either way
    assert curvature_of(0.2, -0.1) == pytest.approx(0.5)
    assert TurningTracks.from_mapping(table.to_mapping()) == table


@pytest.mark.parametrize(("mapping", "why"), [
    ({}, "non-empty mapping"),
    ({0.5: -1.0}, r"must be in \(0, 100\) m"),
    ({"fast": 1.0}, "must be a curvature"),
    ({0.0: 1.0}, "finite number > 0"),
    ({0.5: "wide"}, "effective track 'wide'"),
    ({"in_place": 200.0}, "effective track 200.0 at curvature in_place"),
])
def test_a_bad_table_names_the_entry(mapping: object, why: str) -> None:
    with pytest.raises(TurningTableError, match=why):
        TurningTracks.from_mapping(mapping)


def skid4_file(tmp_path: Path, extra: str) -> Path:
    src = rover_file_path("skid4")
    (tmp_path / "skid4.urdf").write_text((src.parent / "skid4.urdf").read_text())
    path = tmp_path / "cal.yaml"
    path.write_text(src.read_text() + extra)
    return path


@pytest.mark.parametrize(("extra", "why"), [
    ("  effective_track_by_curvature: {0.5: 0.0}\n", "effective track 0.0 at curvature 0.5"),
    ("  effective_track_by_curvature: [1.4, 1.6]\n", "non-empty mapping"),
    ("  effective_track: 1.5\n  effective_track_by_curvature: {0.5: 1.6}\n",
     "give one of 'effective_track' and 'effective_track_by_curvature'"),
])
def test_the_rover_file_key_is_validated(tmp_path: Path, extra: str, why: str) -> None:
    path = skid4_file(tmp_path, extra)
    with pytest.raises(RoverFileError, match=why) as err:
        load_rover_file(path)
    # one line, naming the file
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_the_inverse_kinematics_gain_follows_the_curvature(tmp_path: Path) -> None:
    path = skid4_file(tmp_path, "  effective_track_by_curvature: {0.25: 1.4, 1.0: 2.0, "
                                "in_place: 1.8}\n")
    rover = DrivenRover.from_model(load_rover_file(path))
    assert rover.track == pytest.approx(TRACK)
    # 0.1 m/s at 0.025 rad/s: 0.25 1/m, B 1.4 m: gain 1.4 / 0.5708
    assert rover.yaw_gain_at(0.1, 0.025) == pytest.approx(1.4 / TRACK)
    assert rover.yaw_gain_at(0.0, 0.3) == pytest.approx(1.8 / TRACK)
    lateral = rover.side_lateral_at(0.2, 0.2)                  # 1 1/m: B 2.0 m
    assert lateral is not None
    np.testing.assert_allclose(lateral, LATERAL * 2.0 / TRACK, rtol=1e-3)
    # without a table the gain is the one number's (1 without effective_track)
    plain = DrivenRover.from_model(load_rover_file(rover_file_path("skid4")))
    assert plain.yaw_gain_at(0.1, 0.2) == 1.0
    assert not plain.drives_like(rover)


def test_the_bag_tools_travel_model_takes_the_table(tmp_path: Path) -> None:
    from slipctl.core.offline.urdf_wheels import rover_description

    path = skid4_file(tmp_path, "  effective_track_by_curvature: {0.25: 1.4, 1.0: 2.0}\n")
    desc = rover_description(load_rover_file(path))
    # the gain at each sample's measured curvature: 0.25 1/m -> 1.4 / 0.5708
    gain = desc.travel_gain(np.array([0.2, 0.1]), np.array([0.05, 0.1]))
    assert gain is not None
    np.testing.assert_allclose(gain, [1.4 / TRACK, 2.0 / TRACK], rtol=1e-3)


def write_turning_bag(path: Path, omega: np.ndarray, v: np.ndarray, yaw: np.ndarray,
                      hz: float = 50.0) -> None:
    """A bag of skid4's /joint_states and /odom (body twist) at ``hz``."""
    from builtin_interfaces.msg import Time
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from slipctl.bag.container.writer import BagWriter, QosProfile

    joints = list(load_rover_file(rover_file_path("skid4")).wheel_joints)
    t0 = 1_700_000_000_000_000_000
    with BagWriter(path) as w:
        w.add_topic("/joint_states", "sensor_msgs/msg/JointState", [QosProfile()])
        w.add_topic("/odom", "nav_msgs/msg/Odometry", [QosProfile()])
        for i in range(len(v)):
            ns = t0 + round(i / hz * 1e9)
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
            js = JointState()
            js.header.stamp = stamp
            js.name = joints
            js.position = [0.0] * 4
            js.velocity = [float(x) for x in omega[i]]
            w.write("/joint_states", serialize_message(js), ns)
            o = Odometry()
            o.header.stamp = stamp
            o.header.frame_id, o.child_frame_id = "odom", "base_link"
            o.pose.pose.orientation.w = 1.0
            o.twist.twist.linear.x = float(v[i])
            o.twist.twist.angular.z = float(yaw[i])
            w.write("/odom", serialize_message(o), ns)


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "slipctl", "rover", "calibrate", *args],
                          check=False, capture_output=True, text=True, timeout=120)


def test_calibrate_refuses_a_bag_without_turning(tmp_path: Path) -> None:
    omega, v, yaw = turning_run(1.6, yaw_w=0.0, noise=0.0)
    write_turning_bag(tmp_path / "straight.mcap", omega, v, yaw)
    got = cli("skid4", "--bag", str(tmp_path / "straight.mcap"))
    assert got.returncode == 2
    lines = got.stderr.strip().splitlines()
    assert len(lines) == 1 and "no turning" in lines[0] and "Traceback" not in got.stderr
    # a steered rover has no effective track to calibrate
    got = cli("rocker_bogie6", "--bag", str(tmp_path / "straight.mcap"))
    assert got.returncode == 2 and "steering joints" in got.stderr


def test_calibrate_prints_the_fit_and_writes_a_rover_file(tmp_path: Path) -> None:
    omega, v, yaw = turning_run(1.6, n=300)
    write_turning_bag(tmp_path / "turn.mcap", omega, v, yaw)
    out = tmp_path / "out" / "skid4_cal.yaml"
    got = cli("skid4", "--bag", str(tmp_path / "turn.mcap"), "--json", "--write", str(out))
    assert got.returncode == 0, got.stderr
    report = yaml.safe_load(got.stdout)
    assert report["overall"]["effective_track"] == pytest.approx(1.6, rel=0.02)
    # the written file is skid4's rover file with the key, read back with its URDF
    model = load_rover_file(out)
    assert model.effective_track == pytest.approx(1.6, rel=0.02)
    assert model.wheel_joints == load_rover_file(rover_file_path("skid4")).wheel_joints
    # never over an existing file
    again = cli("skid4", "--bag", str(tmp_path / "turn.mcap"), "--write", str(out))
    assert again.returncode == 2 and "exists" in again.stderr


def test_keep_curvature_scales_the_wheels_alike_at_the_limits() -> None:
    from slipctl.core.control.modes import RateLimiter, RateLimits

    # skid4 turning left: inner (left) wheels 1 rad/s, outer 3 rad/s, a ratio of 3;
    # omega_max 2 rad/s
    target = np.array([1.0, 1.0, 3.0, 3.0])
    fast = RateLimits(omega_max=2.0, alpha_max=1.0e4)
    kept = RateLimiter(fast, 4, keep_ratio=True).update(target, 0.01)
    clipped = RateLimiter(fast, 4).update(target, 0.01)
    # scaled by 2 / 3: [0.667, 0.667, 2, 2], the ratio 3 kept; clipped per wheel [1, 1,
    # 2, 2], a ratio of 2: the speed difference (what turns it) falls from 2 to 1 rad/s
    # while the mean falls only from 2 to 1.5, so the curvature drops to 2/3 (1 / 1.5
    # against 2 / 2)
    np.testing.assert_allclose(kept, [2 / 3, 2 / 3, 2.0, 2.0])
    np.testing.assert_allclose(clipped, [1.0, 1.0, 2.0, 2.0])
    # from standstill with alpha_max * dt = 0.5 rad/s a step: kept, the first step is
    # the target times 0.5 / 3 (ratio 3 all along the ramp); clipped per wheel every
    # wheel gets 0.5: the rover starts straight
    slow = RateLimits(omega_max=10.0, alpha_max=50.0)
    np.testing.assert_allclose(RateLimiter(slow, 4, keep_ratio=True).update(target, 0.01),
                               target * 0.5 / 3.0)
    np.testing.assert_allclose(RateLimiter(slow, 4).update(target, 0.01), [0.5] * 4)


def test_the_command_path_takes_keep_curvature_from_the_parameters() -> None:
    from slipctl.core.control.command_path import CommandPath

    rover = DrivenRover.from_model(load_rover_file(rover_file_path("skid4")))
    params = {"omega_max": 2.0, "alpha_max": 1.0e4, "steering_limit": 0.5,
              "restart_gap": 0.5, "keep_curvature": True}
    path = CommandPath.for_rover(rover, params)
    path.run([1.0, 1.0, 3.0, 3.0], [], 0.0)                   # the first stamp: a restart
    out = path.run([1.0, 1.0, 3.0, 3.0], [], 0.01)
    np.testing.assert_allclose(out.omega, [2 / 3, 2 / 3, 2.0, 2.0])
    # switched off at run time: clipped per wheel from the next command
    path.set_limits(2.0, 1.0e4, 0.5, keep_curvature=False)
    np.testing.assert_allclose(path.run([1.0, 1.0, 3.0, 3.0], [], 0.02).omega,
                               [1.0, 1.0, 2.0, 2.0])
