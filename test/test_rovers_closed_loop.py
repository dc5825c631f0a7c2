"""Every shipped rover in the closed loop (issue 20, item 6): the sim bridge in lockstep
with the rover file, the controller nodes with the same file, the path follower and the
recorder; the metrics from the recorded bags, as ``experiment compare --rover`` gives
them.

On the bumped unsymmetrical terrain (bumps under the left wheels at x = 1.9 and 2.7 m),
for El-Dorado II, the 6-wheel rocker-bogie and the 4-wheel skid-steer:

* M3 holds v_d within 5 % (the PID of Fig. 8 compensates the slip);
* M3's slip spread is below M1's (slip-ratio coordination);
* M2's effective work is at most M1's (equal slip is the energy optimum, Eq. 7-11).

And the steered rovers follow a left arc: the body turns at the commanded yaw rate.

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

ROVERS = ("eldorado2", "rocker_bogie6", "skid4")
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
    assert w2 <= w1, (rover, w1, w2)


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
    # ground; the run ends when the body passes x = 1.35 m (64 degrees into the arc)
    th = np.radians(ARC_DEG)
    wp = np.column_stack([RADIUS * np.sin(th), RADIUS * (1.0 - np.cos(th))]).ravel()
    spec = _spec(rover, "M3", tmp_path, terrain="flat", start_x=0.0, x_end=1.35,
                 x_from=0.5, x_to=1.3,
                 overrides=(("path_follower.waypoints", tuple(float(w) for w in wp)),))
    r = run_closed_loop(spec)
    assert r.ok, (rover, r.status, r.error, r.final_x)
    assert r.bag is not None
    measured, commanded, geometric = _yaw_rates(r.bag, 0.5, 1.3)
    # on the arc the path follower asks for v / R = 0.2 / 1.5 = 0.133 rad/s (plus its
    # heading correction); a rover that turns by Eq. 18's steering (and wheel speeds)
    # yaws at the commanded rate: within 10 %, the lateral slip (slip angle) of the
    # wheels on soft soil being what a rigid-ground kinematic turn does not have
    assert commanded == pytest.approx(V_D / RADIUS, rel=0.15), (rover, commanded)
    assert measured == pytest.approx(commanded, rel=0.10), (rover, measured, commanded)
    # and the body follows the arc: its yaw rate is its speed over the arc's radius
    assert measured == pytest.approx(geometric, rel=0.10), (rover, measured, geometric)
