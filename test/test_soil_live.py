"""The live soil estimate and the traction reserve (slipctl.core.soil.live)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from slipctl.core.quasistatic.from_rover import planar_from_rover
from slipctl.core.quasistatic.model import QuasiStaticModel
from slipctl.core.rover.params import SoilParams
from slipctl.core.rover.rover_file import default_rover
from slipctl.core.soil.live import (
    SLIP_GRID,
    LiveSettings,
    LiveSoilEstimator,
    traction_reserve,
)
from slipctl.core.soil.loads import AxleLoads
from slipctl.core.terramechanics.wheel import WheelSoilModel
from slipctl.core.validation import ParameterError

ROVER = default_rover()
WHEEL, PRIOR = ROVER.wheel, ROVER.soil
TRUTH = replace(PRIOR, phi=PRIOR.phi * 0.9, K=PRIOR.K * 1.4, name="truth")
P = planar_from_rover(ROVER)
LOADS = AxleLoads(QuasiStaticModel(P.planar), P.axles, P.planar.wheels_per_axle)
JOINTS = tuple(w.joint for w in ROVER.roles.wheels)
FRONT = [JOINTS.index(j) for j in P.axles[0]]


def _feed(est: LiveSoilEstimator, slips: np.ndarray, slope: float, seed: int = 2,
          soil: SoilParams = TRUTH, t0: float = 0.0) -> None:
    """One instant per row of ``slips`` (front wheels at 1.6 x), at 10 Hz and 0.05 m/s
    from ``t0`` [s], the first half on flat ground, the second at ``slope`` [rad], with
    ``soil``'s torques at its loads and 3 % noise."""
    rng = np.random.default_rng(seed)
    for i, s0 in enumerate(slips):
        at = slope if i >= len(slips) // 2 else 0.0
        s = np.array([s0 * (1.6 if j in FRONT else 1.0) for j in range(4)])
        W = LOADS.with_soil(soil).wheel_loads(JOINTS, np.array([at]), s[None, :])[0]
        t = np.asarray(WheelSoilModel(WHEEL, soil).solve_load(W, s).M_R, float)
        ti = t0 + 0.1 * i
        est.add(ti, at, s, t * (1.0 + 0.03 * rng.standard_normal(4)), distance=0.05 * ti)


def test_spread_slips_identify_constant_slip_is_not_identifiable_yet() -> None:
    est = LiveSoilEstimator(WHEEL, PRIOR, LOADS, JOINTS, LiveSettings(window=60.0))
    assert est.estimate().status == "not identifiable yet"     # nothing held
    rng = np.random.default_rng(4)
    _feed(est, rng.choice([0.04, 0.1, 0.2, 0.3], 300), np.radians(9.0))
    e = est.estimate()
    assert e.status == "identified", e.message
    phi = e.fit.parameters["phi"] if e.fit else None
    assert phi is not None and phi.identified
    assert abs(e.soil.phi - TRUTH.phi) / TRUTH.phi < 0.05
    est.reset()
    _feed(est, np.full(300, 0.12), np.radians(9.0))
    e2 = est.estimate()
    # one slip (front and rear: two, under 3 distinct): the prior, not a value
    assert e2.status == "not identifiable yet"
    assert e2.soil == PRIOR and "low confidence" in e2.message


def test_the_window_drops_old_instants_and_bad_ones_are_counted() -> None:
    est = LiveSoilEstimator(WHEEL, PRIOR, LOADS, JOINTS, LiveSettings(window=5.0))
    for i in range(100):                                       # 10 s at 10 Hz
        est.add(0.1 * i, 0.0, [0.1] * 4, [1.0] * 4)
    # instants within 5 s of the last (9.9 s): 4.9 .. 9.9 s, 51 of them
    assert est.instants == 51
    assert not est.add(10.0, float("nan"), [0.1] * 4, [1.0] * 4)
    assert not est.add(10.0, 0.0, [0.1] * 3, [1.0] * 3)
    assert est.estimate().ignored == 2
    with pytest.raises(ParameterError, match="window"):
        LiveSettings(window=0.0)


def test_traction_reserve_falls_to_zero_at_the_drawbar_pull_peak() -> None:
    W = np.full(SLIP_GRID.size, 60.0)
    dp = np.asarray(WheelSoilModel(WHEEL, PRIOR).solve_load(W, SLIP_GRID).F_DP, float)
    s_peak = float(SLIP_GRID[np.argmax(dp)])
    r = traction_reserve(WHEEL, PRIOR, [0.05, 0.2, s_peak, min(s_peak + 0.05, 0.95)],
                         [60.0] * 4)
    # at a slip the pull is F_DP(s); the reserve is 1 - F_DP(s)/F_DP(peak): falling with
    # slip, 0 at and past the peak
    assert r[0] > r[1] > 0.0
    expected = 1.0 - dp[np.searchsorted(SLIP_GRID, 0.2)] / dp.max()
    assert r[1] == pytest.approx(expected, abs=0.02)
    assert r[2] == 0.0 and r[3] == 0.0
    assert np.isnan(traction_reserve(WHEEL, PRIOR, [np.nan, 0.1], [60.0, 0.0])).all()


def test_the_tracker_signs_torques_thins_instants_and_skips_pitching() -> None:
    from slipctl.core.health import Level
    from slipctl.core.soil.tracking import SoilTracker, TrackingSettings, traction_status

    est = LiveSoilEstimator(WHEEL, PRIOR, LOADS, JOINTS, LiveSettings(min_instants=1))
    tr = SoilTracker(est, TrackingSettings(sample_period=0.1))
    level = np.eye(3)
    ok = [True] * 4
    # 0.05 s apart at 0.2 m/s: every second one is held (sample_period 0.1 s)
    for i in range(10):
        tr.add(0.05 * i, level, (0.2, 0.0, 0.0), [0.1] * 4, [-0.1, 0.1, 0.1, 0.1], ok,
               [2.0] * 4)
    assert est.instants == 5
    assert tr.distance == pytest.approx(0.2 * 0.45)           # 9 steps of 0.05 s
    drive = est.window_samples()
    assert drive is not None
    # a wheel turning backwards drives with the effort's opposite sign
    assert drive.torque[0].tolist() == [-2.0, 2.0, 2.0, 2.0]
    # pitching 5 deg in 0.15 s after the instant at 0.4 s: held, but bag soil's rule
    # (the central difference of the slopes) leaves it and the one before it unfitted:
    # at 0.55 s the one-sided 5 deg / 0.15 s = 33 deg/s, at 0.4 s (neighbours 0.1 s
    # before and 0.15 s after) 0.1^2 * 5 deg / (0.1 * 0.15 * 0.25 s^2) = 13 deg/s, both
    # over 1 deg/s; at 0.3 s the neighbours are level: 0
    c, s = np.cos(np.radians(5.0)), np.sin(np.radians(5.0))
    pitched = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])   # nose up
    assert tr.add(0.55, pitched, (0.2, 0.0, 0.0), [0.1] * 4, [0.1] * 4, ok, [2.0] * 4)
    drive = est.window_samples()
    assert drive is not None and est.instants == 6
    assert drive.kept.all(axis=1).tolist() == [True] * 4 + [False] * 2
    assert tr.unsteady == 2
    assert np.isfinite(tr.reserve(PRIOR)).all()
    assert traction_status(JOINTS, [0.5, 0.1, np.nan, 0.6], 0.2, False)[0] is Level.WARN
    assert traction_status(JOINTS, [np.nan] * 4, 0.2, True)[0] is Level.OK


def test_loads_shared_within_a_slip_cell_stay_within_a_tenth_of_a_percent() -> None:
    from dataclasses import replace as dc_replace

    rng = np.random.default_rng(3)
    slope = np.radians(rng.uniform(0.0, 12.0, 200))
    slip = np.repeat(rng.uniform(0.05, 0.8, (200, 1)), 4, axis=1)
    exact = LOADS.wheel_loads(JOINTS, slope, slip)
    shared = dc_replace(LOADS, slip_cell=0.002).wheel_loads(JOINTS, slope, slip)
    # a slip moved by at most 0.001 (half the cell) shifts the drawbar pulls and so the
    # load transfer between the axles by a small fraction of a wheel's ~60-120 N
    assert np.allclose(shared, exact, rtol=1e-3)


def test_a_soil_change_forgets_the_older_instants() -> None:
    from slipctl.core.soil.tracking import SoilTracker

    other = replace(PRIOR, phi=PRIOR.phi * 1.12, K=PRIOR.K * 0.7, name="other")
    est = LiveSoilEstimator(WHEEL, PRIOR, LOADS, JOINTS, LiveSettings(window=1e3))
    tr = SoilTracker(est)
    rng = np.random.default_rng(4)
    _feed(est, rng.choice([0.04, 0.1, 0.2, 0.3], 300), np.radians(9.0))   # 1.5 m
    e = est.estimate()
    assert e.identified, e.message
    assert tr.after_change(e) is e                     # the same soil: no change
    _feed(est, rng.choice([0.04, 0.1, 0.2, 0.3], 80), np.radians(9.0), soil=other,
          t0=30.0)                                     # 8 s, 0.4 m on the other soil
    # phi +12 % and K -30 % against the identified soil: its torques misfit the last
    # 0.3 m by over 15 %: a change, the older instants forgotten
    e2 = tr.after_change(e)
    assert not e2.identified and "soil change" in e2.message
    assert tr.changes == 1
    # the instants since the change are all kept (80, 0.4 m: more than the last 0.3 m
    # that showed it), the older ones up to the search's resolution: stretches of
    # change_distance / 3 = 0.1 m walked back, 20 instants at 0.005 m each
    assert 80 <= est.instants <= 80 + 20
    window = est.recent(1e3)
    assert window is not None and window.distance is not None
    assert window.distance[-1] - window.distance[0] == pytest.approx(0.4, abs=0.1)


def test_level_ground_is_not_rough_and_keeps_the_planar_path():
    """With the odometry and the joint samples held (``rover`` given) a drive on one
    plane is not rough: every wheel's travel is along the ground (elevation 0 on level
    ground), the spread over the wheels 0 < ROUGH_SPREAD (2 deg), so the window keeps
    the live slips and the planar loads (bag soil's rule)."""
    from slipctl.core.soil.live import LiveWindow, rover_loads

    table = ROVER.joint_table()
    est = LiveSoilEstimator(ROVER.wheel, ROVER.soil, rover_loads(ROVER), JOINTS,
                            LiveSettings(min_instants=10), ROVER)
    q = np.zeros(table.n_joints)
    for i in range(40):
        # 0.2 m/s straight on level ground, the wheels' surface at 0.25 m/s: slip 0.2
        est.add_joints(table.names, q, [0.25 / ROVER.wheel.r_s] * table.n_joints, 0.01 * i)
        est.add(0.01 * i, 0.0, [0.2] * 4, [1.0] * 4, [True] * 4, 0.002 * i,
                (np.eye(3), (0.2, 0.0, 0.0), (0.0, 0.0, 0.0)))
    win = est.window_samples()
    assert isinstance(win, LiveWindow) and win.motion is not None
    assert len(win.joint_rows) == 40
    assert est.rough_drive(win) is None
    assert est.rough == pytest.approx(0.0, abs=1e-9)


def test_chain_inputs_are_bag_soils_local_line_over_every_joint_sample() -> None:
    """The chain's inputs at the instants come from every joint sample, as ``bag soil``
    takes them: joints turning at constant rates give those rates exactly (a local line
    through points on a line), a wheel sending speeds its speed, one sending none its
    angle's slope; r_s * spin * omega the surface speed; NaN outside the samples and in
    a gap wider than max_gap."""
    from slipctl.core.soil.live import JointSeries, chain_inputs

    t = np.arange(0.0, 2.0, 0.01)
    t = np.concatenate([t[t < 1.0], t[t >= 1.3]])           # a 0.31 s gap at 1.0 s
    rates = np.array([0.1, -0.2, 2.0, 3.0])                 # joints 2, 3: the wheels
    q = 0.05 + t[:, None] * rates[None, :]
    speed = np.column_stack([np.full(len(t), 2.0), np.full(len(t), np.nan)])
    wheels = np.array([2, 3])
    spin = np.array([1.0, -1.0])
    at = np.array([-0.5, 0.5, 1.1, 1.6])
    qi, qdi, surf = chain_inputs(JointSeries(t, q, speed), at, wheels, 0.1, spin, 0.2, 0.1)
    assert np.all(np.isnan(qi[[0, 2]])) and np.all(np.isnan(surf[[0, 2]]))
    assert qdi[1] == pytest.approx(rates, abs=1e-9)
    assert qi[3] == pytest.approx(0.05 + 1.6 * rates, abs=1e-9)
    # wheel 0 sends 2 rad/s: 0.1 m * 2 rad/s = 0.2 m/s; wheel 1 none: its angle's
    # slope 3 rad/s, spin -1: -0.3 m/s
    assert surf[1] == pytest.approx([0.2, -0.3], abs=1e-9)


def test_joint_samples_merge_by_name_and_stay_bounded() -> None:
    """``add_joints`` maps a message's names onto the joint table (a joint it leaves
    out keeps its last value), refuses a stamp that does not increase, and holds the
    joint samples only as far back as the oldest instant's local line (0.2 s)."""
    from slipctl.core.soil.live import rover_loads

    table = ROVER.joint_table()
    est = LiveSoilEstimator(ROVER.wheel, ROVER.soil, rover_loads(ROVER), JOINTS,
                            LiveSettings(window=1.0, min_instants=1), ROVER, 2.0)
    names = list(table.names)
    assert est.add_joints(names, np.arange(len(names), dtype=float), [1.0] * len(names), 0.0)
    wheel = names[int(table.wheels[0])]
    assert est.add_joints([names[0], wheel], [9.0, 7.0], [0.0, 0.5], 0.01)
    assert not est.add_joints(names, [0.0] * len(names), [0.0] * len(names), 0.01)
    assert not est.add_joints(names, [0.0], [0.0], 0.02)              # one position short
    _, q, speed = est._rows[-1]
    expect = np.arange(len(names), dtype=float)
    expect[[0, int(table.wheels[0])]] = [9.0, 7.0]
    assert q == pytest.approx(expect)
    # speed factor 2: the first wheel's 0.5 is 1 rad/s, the others' last 1 is 2 rad/s
    assert speed == pytest.approx([1.0, 2.0, 2.0, 2.0])
    for i in range(2, 400):                                 # 4 s of 100 Hz samples
        est.add_joints(names, [0.0] * len(names), [1.0] * len(names), 0.01 * i)
        est.add(0.01 * i, 0.0, [0.1] * 4, [1.0] * 4)
    # the window is 1 s: instants from 2.99 s, joint samples from 2.79 s (the line)
    assert est.instants == 101
    assert est.joint_samples == 121


def test_after_a_change_each_wheel_counts_from_where_it_reached_it() -> None:
    from slipctl.core.soil.live import wheel_lags

    # El-Dorado II: front wheels (1, 4) lead, the rear ones (2, 3) are one wheelbase
    # (0.5 m in its URDF) behind them along the body's x
    lag = wheel_lags(ROVER, JOINTS)
    rear = [i for i in range(4) if i not in FRONT]
    np.testing.assert_allclose(lag[FRONT], 0.0, atol=1e-12)
    np.testing.assert_allclose(lag[rear], 0.5, atol=0.01)
    est = LiveSoilEstimator(WHEEL, PRIOR, LOADS, JOINTS, LiveSettings(min_instants=1),
                            ROVER)
    _feed(est, np.full(400, 0.2), 0.0)           # 40 s at 0.05 m/s: 0 to 2.0 m driven
    est.keep_recent(1.0)                         # a change 1.0 m back: at 1.0 m driven
    drive = est.recent(10.0)
    assert drive is not None and drive.distance is not None
    d = drive.distance
    # every wheel's samples before the change are gone; the front wheels count from it,
    # the rear ones from 0.5 m further on, where they reach the same ground
    assert d.min() >= 1.0 - 1e-9
    assert np.all(drive.kept[:, FRONT])
    np.testing.assert_array_equal(drive.kept[:, rear[0]], d >= 1.0 + lag[rear[0]])
    est.reset()
    assert est.change_at == -np.inf
