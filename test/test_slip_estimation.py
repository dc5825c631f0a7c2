"""Slip ratio and slip angle estimation through the kinematic tree."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import ArrayLike

from slipctl.core.control.slip_estimation import (
    ChainSlipEstimator,
    SlipEstimate,
    SlipEstimatorParams,
)
from slipctl.core.kinematics.general import ChainKinematics, ChainTargets
from slipctl.core.kinematics.rotations import rotation_from_rpy
from slipctl.core.validation import ParameterError
from test.geom import on_plane
from test.support.joint_tables import eldorado_table

# El-Dorado II (config/rovers/eldorado2.urdf): l, d, h = 0.25, 0.22, 0.20 m.  Since
# issue 27 the four-wheel SlipEstimator is gone: these tests drive the one estimator
# (ChainSlipEstimator over El-Dorado's joint table) with the same expected values.
H = 0.20
R_S = 0.1
KIN = ChainKinematics(eldorado_table())


class _FourWheel:
    """El-Dorado II's estimator called with rocker angles (2,), steering (4,) and rocker
    rates (2,): the table order is rockers, steering, wheels."""

    def __init__(self, params: SlipEstimatorParams) -> None:
        self.est = ChainSlipEstimator(KIN, params)

    def update(self, *, q: ArrayLike, delta: ArrayLike, q_dot: ArrayLike | None = None,
               **kw: object) -> SlipEstimate:
        full = np.zeros(10)
        try:
            full[:2], full[2:6] = q, delta
        except ValueError:
            full[:] = np.nan
        rates = np.zeros(10)
        if q_dot is not None:
            rates[:2] = q_dot
        return self.est.update(q=full, q_dot=rates, **kw)  # type: ignore[arg-type]


def _est(**kw: object) -> _FourWheel:
    return _FourWheel(SlipEstimatorParams(r_s=R_S, **kw))  # type: ignore[arg-type]


def _ik(R: np.ndarray, v: float, yaw: float, beta: ArrayLike | None = None) -> ChainTargets:
    """Eq. 14-18 of El-Dorado II at zero joints for the body command (v, yaw)."""
    return KIN.command(R, np.zeros(10), v, yaw, beta=beta)


def test_driving_and_skid_branches_on_flat_ground() -> None:
    # v = 0.1 m/s straight; r_s*omega = 0.125 -> s = (0.125 - 0.1)/0.125 = 0.2 (driving);
    # r_s*omega = 0.08 -> s = (0.08 - 0.1)/0.1 = -0.2 (skid)
    est = _est(tau=0.0)
    omega = np.array([1.25, 1.25, 0.8, 0.8])
    e = est.update(R=np.eye(3), v_body=[0.1, 0, 0], omega_body=[0, 0, 0], q=(0.0, 0.0),
                   delta=np.zeros(4), omega_wheels=omega, dt=0.02)
    np.testing.assert_allclose(e.slip, [0.2, 0.2, -0.2, -0.2], atol=1e-12)
    np.testing.assert_allclose(e.slip_angle, 0.0, atol=1e-12)
    assert e.valid.all() and e.updated


def test_slip_on_tilted_plane_while_turning() -> None:
    # Body parallel to a tilted plane, turning: wheels steered by the IK and driven at
    # omega_i = v_i / [r_s (1 - s_i)] must be estimated at exactly s_i, beta = 0.
    n = np.array([0.25, -0.2, 0.95])
    R = on_plane(n / np.linalg.norm(n), 1.0)
    ik = _ik(R, 0.12, 0.25)
    v0, w0 = 0.12 * R[:, 0], 0.25 * R[:, 2]           # the commanded twist in odom
    s_true = np.array([0.1, 0.3, 0.05, 0.2])
    est = _est(tau=0.0)
    e = est.update(R=R, v_body=R.T @ v0, omega_body=R.T @ w0, q=(0.0, 0.0), delta=ik.delta,
                   omega_wheels=ik.v / (R_S * (1 - s_true)), dt=0.02)
    np.testing.assert_allclose(e.slip, s_true, atol=1e-9)
    np.testing.assert_allclose(e.slip_angle, 0.0, atol=1e-9)
    np.testing.assert_allclose(e.v_lon, ik.v, atol=1e-12)


def test_slip_angle_sign() -> None:
    # Straight at 0.1 m/s with every wheel steered 0.05 rad left: the velocity is 0.05
    # rad right of the heading -> beta = -0.05; v_lon = 0.1 cos(0.05)
    est = _est(tau=0.0)
    e = est.update(R=np.eye(3), v_body=[0.1, 0, 0], omega_body=[0, 0, 0], q=(0.0, 0.0),
                   delta=np.full(4, 0.05), omega_wheels=np.full(4, 1.0), dt=0.02)
    np.testing.assert_allclose(e.slip_angle, -0.05, atol=1e-12)
    np.testing.assert_allclose(e.v_lon, 0.1 * np.cos(0.05), atol=1e-12)
    # reverse with the same steering: beta = arctan(v_lat/v_lon) stays small (not
    # +-pi); v_lon = -0.1 cos 0.05, v_lat = +0.1 sin 0.05 -> beta = -0.05, and the IK
    # fed with this beta steers back to 0 - (-0.05) = 0.05 (Eq. 18 uses arctan too)
    e = est.update(R=np.eye(3), v_body=[-0.1, 0, 0], omega_body=[0, 0, 0], q=(0.0, 0.0),
                   delta=np.full(4, 0.05), omega_wheels=np.full(4, -1.0), dt=0.02)
    np.testing.assert_allclose(e.slip_angle, -0.05, atol=1e-12)
    ik = _ik(np.eye(3), -0.1, 0.0, beta=e.slip_angle)
    np.testing.assert_allclose(ik.delta, 0.05, atol=1e-12)


def test_rocker_rate_enters_through_the_tree() -> None:
    # Body at rest, left rocker turning at q_dot = 1 rad/s at q = 0: wheel 1 centre
    # (l, 0, -h) from the pivot moves at y x (l, 0, -h) = (-h, 0, -l) -> v_lon = -h
    est = _est(tau=0.0)          # (flat, level: the triangle normals are the body z)
    e = est.update(R=np.eye(3), v_body=[0, 0, 0], omega_body=[0, 0, 0], q=(0.0, 0.0),
                   q_dot=(1.0, 0.0), delta=np.zeros(4), omega_wheels=np.zeros(4), dt=0.02)
    np.testing.assert_allclose(e.v_lon, [-H, -H, 0.0, 0.0], atol=1e-12)


def test_standstill_is_defined() -> None:
    est = _est(tau=0.0)
    e = est.update(R=np.eye(3), v_body=[1e-4, 0, 0], omega_body=[0, 0, 0], q=(0.0, 0.0),
                   delta=np.zeros(4), omega_wheels=np.zeros(4), dt=0.02)
    assert np.all(e.slip == 0.0) and np.all(e.slip_angle == 0.0) and not e.valid.any()
    hold = _est(tau=0.0, hold_at_standstill=True)
    hold.update(R=np.eye(3), v_body=[0.1, 0, 0], omega_body=[0, 0, 0], q=(0.0, 0.0),
                delta=np.zeros(4), omega_wheels=np.full(4, 1.25), dt=0.02)
    e = hold.update(R=np.eye(3), v_body=[0, 0, 0], omega_body=[0, 0, 0], q=(0.0, 0.0),
                    delta=np.zeros(4), omega_wheels=np.zeros(4), dt=0.02)
    np.testing.assert_allclose(e.slip, 0.2)
    assert not e.valid.any()


def test_bad_inputs_keep_the_last_estimate() -> None:
    est = _est(tau=0.0)
    good = est.update(R=np.eye(3), v_body=[0.1, 0, 0], omega_body=[0, 0, 0], q=(0.0, 0.0),
                      delta=np.zeros(4), omega_wheels=np.full(4, 1.25), dt=0.02)
    for kw in ({"v_body": [np.nan, 0, 0]}, {"omega_wheels": [1.0, 2.0]}, {"dt": 0.0},
               {"dt": float("inf")}):
        args = {"R": np.eye(3), "v_body": [0.1, 0, 0], "omega_body": [0, 0, 0],
                "q": (0.0, 0.0), "delta": np.zeros(4), "omega_wheels": np.full(4, 1.0),
                "dt": 0.02}
        args.update(kw)
        e = est.update(**args)  # type: ignore[arg-type]
        assert not e.updated
        np.testing.assert_allclose(e.slip, good.slip)


def _noisy_run(tau: float, seed: int = 3) -> np.ndarray:
    """Errors of the slip estimate (true s = 0.2, v = 0.1 m/s) under noisy odometry.

    Noise at 50 Hz: 0.02 m/s on each twist component, 0.02 rad/s on the gyro,
    0.05 rad/s on the encoders, 0.01 rad on roll/pitch."""
    rng = np.random.default_rng(seed)
    est = _est(tau=tau)
    errs = []
    for k in range(500):
        R = rotation_from_rpy(*rng.normal(0.0, 0.01, 2), 0.0)
        e = est.update(R=R, v_body=R.T @ [0.1, 0, 0] + rng.normal(0, 0.02, 3),
                       omega_body=rng.normal(0, 0.02, 3), q=(0.0, 0.0), delta=np.zeros(4),
                       omega_wheels=1.25 + rng.normal(0, 0.05, 4), dt=0.02)
        if k >= 150:            # 3 s = 6 tau settling
            errs.append(e.slip - 0.2)
            assert np.all(np.isfinite(e.slip)) and np.all(np.abs(e.slip) <= 1.0)
    return np.array(errs)


def test_noise_robustness() -> None:
    # filtered velocity noise ~ 0.02*sqrt(dt/(2 tau)) = 0.0028 m/s -> slip error
    # ~ 0.0028/0.125 ~ 0.02 (1 sigma)
    err = _noisy_run(tau=0.5)
    assert np.sqrt(np.mean(err**2)) < 0.04
    assert np.max(np.abs(err)) < 0.12
    raw = _noisy_run(tau=0.0)    # the filter matters: raw errors are several times larger
    assert np.sqrt(np.mean(raw**2)) > 2 * np.sqrt(np.mean(err**2))


def test_params_validation() -> None:
    with pytest.raises(ParameterError, match="r_s"):
        SlipEstimatorParams(r_s=0.0)
    with pytest.raises(ParameterError, match="tau"):
        SlipEstimatorParams(r_s=0.1, tau=-1.0)
