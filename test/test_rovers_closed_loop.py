"""Every shipped rover in the closed loop (issue 20, item 6): the sim bridge in lockstep
with the rover file, the controller nodes with the same file, the path follower and the
recorder; the metrics from the recorded bags, as ``experiment compare --rover`` gives
them.

On the bumped unsymmetrical terrain (bumps under the left wheels at x = 1.9 and 2.7 m),
for the 6-wheel rocker-bogie and the 4-wheel skid-steer:

* M3 holds v_d within 5 % (the PID of Fig. 8 compensates the slip);
* M3's slip spread is below M1's (slip-ratio coordination);
* M2's effective work is at most M1's (equal slip is the energy optimum, Eq. 7-11).

El-Dorado II's three criteria are test_closed_loop's, which holds them more strongly:
over the paper's full window (x0 = 1.5-4 m, not these short runs' 1.5-2.9 m), with M1's
speed equal to v_d (1 - s) and both M2's and M3's slip spread below M1's.

And the steered rovers, El-Dorado II among them, follow a left arc: the body turns at the
commanded yaw rate.

The skid-steer steers by its wheel speeds alone, also under M1 (see RIGID), and as a
rigid rover its M2 is nearly its M1: test_skid_steer_m2_is_m1_without_heading_correction
shows it on a straight line.

The runs are short (start at x = 0.8 m, end at 3.0 m, window 1.5-2.9 m over the first
two bumps, about 11 s simulated each) and run one at a time in this process.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from slipctl.bag.container.reader import BagReader
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.runner import run_closed_loop
from slipctl.experiments.engine.spec import RunSpec

# closed loop: runs of every shipped rover through the ROS graph
pytestmark = pytest.mark.slow

#: The straight runs: the rovers other than El-Dorado II (test_closed_loop has its runs).
ROVERS = ("rocker_bogie6", "skid4")
STEERED = ("eldorado2", "rocker_bogie6")
METHODS = ("M1", "M2", "M3")
V_D = 0.2
# 3.5 s of run-up before the window: the compensator's measurement filter (two 0.5 s
# stages) and the rate limiter have settled by x = 1.5 m, as they have from x = 0 in
# the full 1.5-4 m runs of test_closed_loop.
STRAIGHT = {"terrain": "bumped_unsymmetrical", "v_d": V_D, "start_x": 0.8, "x_end": 3.0,
            "x_from": 1.5, "x_to": 2.9, "t_limit": 30.0}
#: The turning run's arc: radius [m], left turn from the start pose (heading +x).
RADIUS = 1.5
ARC_DEG = np.arange(0.0, 121.0, 10.0)


#: The skid-steer (skid4) has no suspension and no steering joint. It holds its line on
#: the one-sided bumps only by a left-right difference of wheel speeds, so its M1 is the
#: paper's M1 with that difference: equal speeds per side, the flat-ground rigid-body law
#: (slipctl.core.control.modes.m1_wheel_speeds; a steered rover's M1 steers with equal
#: speeds). Eq. 14 on a rigid body gives every wheel of a side the same speed up to the
#: contact geometry, so its M2 is nearly its M1 (measured on these runs: work M1 185.77 J,
#: M2 185.75 J, M3 185.60 J; slip spread M1 0.0619, M2 0.0620, M3 0.0610): the slip
#: coordination has little to coordinate on a rigid rover. M2's work is held to M1's
#: within 0.1 % there (the rounding of the lockstep graph, see
#: test_skid_steer_m2_is_m1_without_heading_correction), the others strictly.
RIGID = {"skid4": 1e-3}


def _spec(rover: str, method: str, folder: Path, **fields: object) -> RunSpec:
    spec = RunSpec(method=method, rover=rover, domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                   **{**STRAIGHT, **fields})  # type: ignore[arg-type]
    return spec.placed(bag=str(folder / f"{spec.label}.mcap"))


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory
         ) -> Callable[[str], dict[str, RunResult]]:
    """rover -> method -> result of the straight runs; each rover's run once, when a test
    first asks for it (so ``-k skid4`` runs that rover alone)."""
    folder = tmp_path_factory.mktemp("rover_bags")
    done: dict[str, dict[str, RunResult]] = {}

    def get(rover: str) -> dict[str, RunResult]:
        if rover not in done:
            done[rover] = {m: run_closed_loop(_spec(rover, m, folder)) for m in METHODS}
            for m, r in done[rover].items():
                assert r.ok, (rover, m, r.status, r.error, r.final_x)
        return done[rover]
    return get


@pytest.mark.parametrize("rover", ROVERS)
def test_m3_holds_the_commanded_speed(runs: Callable[[str], dict[str, RunResult]],
                                      rover: str) -> None:
    by = runs(rover)
    m1, m3 = by["M1"].metrics, by["M3"].metrics
    assert m3.mean_speed is not None and m1.mean_speed is not None
    # Fig. 8's PID: mean speed over the window within 5 % of v_d (the issue's criterion)
    assert m3.mean_speed == pytest.approx(V_D, rel=0.05), (rover, m3)
    # M1 turns its wheels at v_d / r_s and loses its slip (speed v_d (1 - s), s > 0 on
    # this soil): M3 is the faster, or the PID would have nothing to do
    assert m1.mean_speed < m3.mean_speed, (rover, m1, m3)


@pytest.mark.parametrize("rover", ROVERS)
def test_m3_coordinates_the_wheel_slips(runs: Callable[[str], dict[str, RunResult]],
                                        rover: str) -> None:
    by = runs(rover)
    s1, s3 = by["M1"].metrics.slip_spread, by["M3"].metrics.slip_spread
    assert s1 is not None and s3 is not None
    assert s3 < s1, (rover, s1, s3)


@pytest.mark.parametrize("rover", ROVERS)
def test_m2_needs_no_more_energy_than_m1(runs: Callable[[str], dict[str, RunResult]],
                                         rover: str) -> None:
    by = runs(rover)
    w1, w2 = by["M1"].metrics.effective_work, by["M2"].metrics.effective_work
    assert w1 is not None and w2 is not None
    assert w2 <= w1 * (1.0 + RIGID.get(rover, 0.0)), (rover, w1, w2)


def test_skid_steer_m2_is_m1_without_heading_correction(tmp_path: Path) -> None:
    # skid4 has no suspension or steering joints: its wheel centres move with the rigid
    # body and lie on one plane, so the triangle contact normals are the body z and Eq.
    # 14-18 fed with (v_d, yaw rate 0) give every wheel v_d: M2 commands M1's speeds.
    # With the path follower's heading correction off (yaw rate limit 1e-6 rad/s) the two
    # runs are then the same run, to the rounding of the lockstep graph: the extra work
    # and slip spread of M2 on the full graph is the heading correction (RIGID).
    over = (("path_follower.yaw_rate_max", 1e-6),)
    by = {m: run_closed_loop(_spec("skid4", m, tmp_path, overrides=over)) for m in ("M1", "M2")}
    assert all(r.ok for r in by.values()), by
    w1, w2 = by["M1"].metrics.effective_work, by["M2"].metrics.effective_work
    s1, s2 = by["M1"].metrics.slip_spread, by["M2"].metrics.slip_spread
    assert w1 is not None and w2 is not None and s1 is not None and s2 is not None
    assert w2 == pytest.approx(w1, rel=1e-3) and w2 <= w1 * (1.0 + 1e-4)
    assert s2 == pytest.approx(s1, rel=1e-2)


def _yaw_rates(bag: str, x_from: float, x_to: float) -> tuple[float, float, float]:
    """(measured, commanded, v / R) mean yaw rates [rad/s] while the body's x is in
    [x_from, x_to]: measured from /odom's twist (about the body z, which is the world
    z on flat ground), commanded from /cmd_vel (the path follower's), and the arc's
    geometric rate from the measured speed."""
    t_odom, wz, x, v = [], [], [], []
    t_cmd, wz_cmd = [], []
    with BagReader(bag) as reader:
        for raw, msg in reader.decoded(["/odom", "/cmd_vel"]):
            if raw.channel.topic == "/odom":
                t_odom.append(raw.log_time)
                wz.append(msg["twist"]["twist"]["angular"]["z"])
                lin = msg["twist"]["twist"]["linear"]
                v.append(math.hypot(lin["x"], lin["y"]))
                x.append(msg["pose"]["pose"]["position"]["x"])
            else:
                t_cmd.append(raw.log_time)
                wz_cmd.append(msg["angular"]["z"])
    xs, ts = np.array(x), np.array(t_odom)
    inside = (xs >= x_from) & (xs <= x_to)
    t0, t1 = ts[inside].min(), ts[inside].max()
    tc = np.array(t_cmd)
    cmd = np.array(wz_cmd)[(tc >= t0) & (tc <= t1)]
    measured = float(np.mean(np.array(wz)[inside]))
    return measured, float(np.mean(cmd)), float(np.mean(np.array(v)[inside])) / RADIUS


@pytest.mark.parametrize("rover", STEERED)
def test_steered_rover_turns_as_commanded(tmp_path: Path, rover: str) -> None:
    # a left arc of radius 1.5 m as waypoints from the start pose, M3 at v_d on flat
    # ground; the run ends when the body passes x = 1.35 m (64 degrees into the arc).
    # keep_curvature: M3 raises the speed command to v_c = v_d / (1 - s) and, without
    # it, keeps the yaw rate, so the slip takes the same share off the yaw: the rover
    # yaws at (1 - s) of the command (measured 0.133 of 0.165 rad/s on rocker_bogie6,
    # s = 0.2, and 0.136 of 0.146 on El-Dorado II, s = 0.08). With it the yaw rate is
    # scaled by v_c / v_d as well, which turns the rover at the commanded rate.
    th = np.radians(ARC_DEG)
    wp = np.column_stack([RADIUS * np.sin(th), RADIUS * (1.0 - np.cos(th))]).ravel()
    spec = _spec(rover, "M3", tmp_path, terrain="flat", start_x=0.0, x_end=1.35,
                 x_from=0.5, x_to=1.3,
                 overrides=(("path_follower.waypoints", tuple(float(w) for w in wp)),
                            ("velocity_compensator.keep_curvature", True)))
    r = run_closed_loop(spec)
    assert r.ok, (rover, r.status, r.error, r.final_x)
    assert r.bag is not None
    measured, commanded, geometric = _yaw_rates(r.bag, 0.5, 1.3)
    # on the arc the path follower asks for v / R = 0.2 / 1.5 = 0.133 rad/s, plus its
    # heading correction while it closes on the arc (0.128-0.133 measured: within 15 %)
    assert commanded == pytest.approx(V_D / RADIUS, rel=0.15), (rover, commanded)
    # Eq. 18 steers the wheels to the turn's centre and Eq. 14 gives them its speeds, so
    # the rover yaws at the commanded rate, short only by the wheels' side slip on soft
    # soil and the one-period delay: measured 2.3 % (rocker_bogie6) and 0.7 % (El-Dorado
    # II) short; 5 % is the margin
    assert measured == pytest.approx(commanded, rel=0.05), (rover, measured, commanded)
    # and the body follows the arc: its yaw rate is its speed over the arc's radius
    # (4 % measured on rocker_bogie6, still closing on the arc inside the window)
    assert measured == pytest.approx(geometric, rel=0.10), (rover, measured, geometric)
