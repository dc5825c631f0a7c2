"""Slip-blind odometry (issue 29 item 7): a body speed that is ``r * omega`` by
construction (wheel odometry) is found, offline in the trust of ``bag slip``'s
estimate and live by slipctl.core.inputs.slip_blind.SlipBlindCheck; a motion source
that sees the ground (the constructed motion-capture run) is not flagged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipctl.core.inputs.slip_blind import (
    MAX_RESIDUAL,
    SlipBlindCheck,
    relative_residual,
)
from slipctl.core.offline.trajectory import motion_from_poses, motion_from_twists
from slipctl.core.offline.wheel_slip import estimate_slip, wheel_travel
from slipctl.core.validation import ParameterError
from test.support import mecanum, mocap_holds


def _wheel_odometry(r_over_rs: float = 0.95) -> tuple[object, np.ndarray, np.ndarray,
                                                     object]:
    """A mecanum run whose motion is the wheels' own: a body twist (vx, vy, wz), the
    wheels turning at the travel velocity over r = ``r_over_rs`` r_s (so the slip
    reads 1 - r/r_s whatever the ground)."""
    desc = mecanum.description()
    t = np.arange(0.0, 60.0, 1 / 49.0)
    v = np.stack([0.3 + 0.1 * np.sin(t / 5), 0.1 * np.sin(t / 7), np.zeros_like(t)], axis=1)
    w = np.stack([np.zeros_like(t), np.zeros_like(t), 0.2 * np.sin(t / 9)], axis=1)
    v_lon = wheel_travel(v, w, desc.travel_positions, None, desc.drive_cotangents())
    omega = v_lon / (r_over_rs * desc.shearing_radius) * desc.spin_signs[None, :]
    motion = motion_from_twists(t, v, w, source="/odom")
    return desc, t, omega, motion


def test_wheel_odometry_is_found_offline() -> None:
    desc, t, omega, motion = _wheel_odometry()
    res = estimate_slip(desc, t, omega, motion)  # type: ignore[arg-type]
    for st in res.stats:
        assert st.median == pytest.approx(0.05, abs=1e-3)      # 1 - r / r_s
    tr = res.trust
    assert tr is not None and not tr.believable
    assert tr.blind_residual < MAX_RESIDUAL
    assert tr.slip_blind.startswith("/odom follows the wheel speeds with no residual")
    assert "\n" not in tr.slip_blind and "cannot see slip" in tr.slip_blind


def test_motion_capture_is_not_slip_blind() -> None:
    r = mocap_holds.run(1, 0.01)
    m = motion_from_poses(r["t_pose"], r["p"], r["q"], 0.2)  # type: ignore[arg-type]
    res = estimate_slip(mecanum.description(), r["t_enc"],  # type: ignore[arg-type]
                        r["enc"] / mecanum.GEAR, m)  # type: ignore[operator]
    assert res.trust is not None and res.trust.slip_blind == ""
    # the tracker's noise alone leaves 0.6 %: three times the threshold
    assert res.trust.blind_residual > 2.5 * MAX_RESIDUAL


def test_the_live_check_agrees_with_the_batch_one() -> None:
    rng = np.random.default_rng(0)
    n, k = 2000, 4
    s = 0.4 + 0.1 * np.sin(np.arange(n) / 50.0)[:, None] * np.ones((1, k))
    blind = 0.95 * s
    # the same with a slip that wanders by 0.01 and 1 mm/s of sensor noise
    seen = s * (1 - 0.04 - 0.01 * np.sin(np.arange(n) / 300.0))[:, None] \
        + rng.normal(0, 1e-3, (n, k))
    for v, expect in ((blind, True), (seen, False)):
        chk = SlipBlindCheck(k, window=1e9)         # no forgetting: the batch sums
        for i in range(n):
            st = chk.update(v[i], s[i], 0.02)
        rel, m = relative_residual(v, s)
        assert m == n * k and st.residual == pytest.approx(rel, rel=1e-6, abs=1e-6)
        assert st.blind is expect, st
    # the slip's wander: RMS 0.01 / sqrt(2) of (1 - 0.04), about 0.7 %
    assert relative_residual(seen, s)[0] == pytest.approx(0.01 / math.sqrt(2) / 0.96,
                                                          rel=0.2)
    assert SlipBlindCheck(k).status.to_dict()["relative_residual"] == "n/a"
    with pytest.raises(ParameterError, match=r"slip_blind\.window"):
        SlipBlindCheck(k, window=0.0)
