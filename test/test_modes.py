"""Wheel command laws (M1, M2, M3, Eq. 12), limiter, non-finite guard, watchdog."""

from __future__ import annotations

import numpy as np
import pytest

from slipctl.core.control.modes import (
    M1Turn,
    Mode,
    NonFiniteGuard,
    RateLimiter,
    RateLimits,
    SlipLimits,
    TargetSet,
    command,
    m1_wheel_speeds,
    slip_ff_wheel_speeds,
    wheel_speeds,
)
from slipctl.core.terramechanics.slip import slip_ratio
from slipctl.core.validation import ParameterError

R_S = 0.1
V_ID = np.array([0.10, 0.12, 0.08, 0.09])
V_IC = np.array([0.15, 0.18, 0.12, 0.135])


@pytest.mark.parametrize(("text", "mode"), [("M1", Mode.M1), ("m2", Mode.M2),
                                            (" M3 ", Mode.M3), ("slip_ff", Mode.SLIP_FF)])
def test_mode_parse(text: str, mode: Mode) -> None:
    assert Mode.parse(text) is mode


def test_mode_parse_error_names_value_and_allowed() -> None:
    with pytest.raises(ValueError, match=r"'M4'.*M1, M2, M3, SLIP_FF"):
        Mode.parse("M4")


def test_m1_same_speed_for_all() -> None:
    # v_d / r_s = 0.1 / 0.1 = 1 rad/s, whatever the IK says
    np.testing.assert_allclose(wheel_speeds(Mode.M1, r_s=R_S, v_d=0.1, v_i_d=V_ID), 1.0)


def test_m2_and_m3_follow_their_ik() -> None:
    np.testing.assert_allclose(wheel_speeds(Mode.M2, r_s=R_S, v_d=0.1, v_i_d=V_ID,
                                            v_i_c=V_IC), V_ID / R_S)
    np.testing.assert_allclose(wheel_speeds(Mode.M3, r_s=R_S, v_d=0.1, v_i_d=V_ID,
                                            v_i_c=V_IC), V_IC / R_S)
    with pytest.raises(ValueError, match="v_i_c"):
        wheel_speeds(Mode.M3, r_s=R_S, v_d=0.1, v_i_d=V_ID)


def test_slip_ff_eq12_and_clipping() -> None:
    s = np.array([0.2, 0.0, 0.9, -0.2])
    w = wheel_speeds(Mode.SLIP_FF, r_s=R_S, v_d=0.1, v_i_d=V_ID, slips=s)
    # driving: v/[r_s (1 - s)]: 0.1/(0.1*0.8) = 1.25; s = 0.9 clipped to 0.6: 0.08/(0.1*0.4)
    assert w[0] == pytest.approx(1.25)
    assert w[1] == pytest.approx(1.2)
    assert w[2] == pytest.approx(2.0)
    # skid s = -0.2: consistent inverse of Eq. 3, omega = v (1 + s)/r_s = 0.09*0.8/0.1
    assert w[3] == pytest.approx(0.72)
    # the commanded speeds produce exactly the (unclipped) slips when v_i is achieved
    np.testing.assert_allclose(slip_ratio(V_ID[[0, 1, 3]], w[[0, 1, 3]], R_S), s[[0, 1, 3]])
    with pytest.raises(ValueError, match="slips"):
        wheel_speeds(Mode.SLIP_FF, r_s=R_S, v_d=0.1, v_i_d=V_ID)
    # non-finite slip: no feed-forward for that wheel
    assert slip_ff_wheel_speeds([0.1], [np.nan], R_S)[0] == pytest.approx(1.0)
    with pytest.raises(ParameterError, match="s_max"):
        SlipLimits(s_max=1.0)


def test_rate_limiter() -> None:
    lim = RateLimiter(RateLimits(omega_max=3.0, alpha_max=10.0))
    # from 0 towards 2 rad/s at dt = 0.05 s: steps of 10*0.05 = 0.5 rad/s
    outs = [lim.update(np.full(4, 2.0), 0.05)[0] for _ in range(6)]
    np.testing.assert_allclose(outs, [0.5, 1.0, 1.5, 2.0, 2.0, 2.0])
    # 5 more steps of at most 0.5: wheel 1 reaches the 3 rad/s clip after 2, wheel 2
    # goes 2 - 5*0.5 = -0.5 towards -3, wheel 4 (nan target) holds 2
    for _ in range(5):
        out = lim.update([10.0, -10.0, 2.0, np.nan], 0.05)
    np.testing.assert_allclose(out, [3.0, -0.5, 2.0, 2.0])
    np.testing.assert_allclose(lim.update(np.zeros(4), 0.0), out)  # dt = 0 holds
    lim.reset()
    np.testing.assert_allclose(lim.output, 0.0)


def test_non_finite_guard() -> None:
    g = NonFiniteGuard()
    assert g.update([1.0, 2.0, 3.0, 4.0]).ok
    r = g.update([1.0, np.inf, 3.0, 4.0])
    assert not r.ok
    np.testing.assert_allclose(r.command, [1.0, 2.0, 3.0, 4.0])   # holds last good
    assert not g.update([1.0, 2.0]).ok                            # wrong length
    z = NonFiniteGuard(fallback="zero")
    z.update([1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(z.update([np.nan] * 4).command, 0.0)
    with pytest.raises(ParameterError, match="'drop'"):
        NonFiniteGuard(fallback="drop")


def test_m1_of_a_skid_steer_steers_by_side() -> None:
    # wheels at y = +0.3 (left) and -0.3 m (right); v_d 0.2 m/s, yaw 0.5 rad/s to the
    # left: the left side at 0.2 - 0.5 * 0.3 = 0.05 m/s, the right at 0.35 m/s, / r_s
    w = m1_wheel_speeds(0.2, 0.1, 4, 0.5, [0.3, 0.3, -0.3, -0.3])
    np.testing.assert_allclose(w, [0.5, 0.5, 3.5, 3.5])
    # a steered rover's M1 (no lateral): the paper's equal speeds whatever the yaw
    np.testing.assert_allclose(m1_wheel_speeds(0.2, 0.1, 4, 0.5), 2.0)


def test_m1_turns_a_mirrored_wheel_backwards() -> None:
    # a wheel whose joint axis points along the body's -y rolls forward at a negative joint
    # speed: M1's v_d / r_s = 0.2 / 0.1 = 2 rad/s comes out as -2 rad/s on it, and the
    # skid-steer's side difference (v_d - yaw_rate * y) / r_s keeps its sign rule
    from slipctl.core.control.modes import m1_wheel_speeds
    spin = (1, 1, -1, -1)
    np.testing.assert_allclose(m1_wheel_speeds(0.2, 0.1, 4, spin=spin), [2.0, 2.0, -2.0, -2.0])
    y = (0.25, 0.25, -0.25, -0.25)
    # yaw 0.4 rad/s: left (0.2 - 0.1) / 0.1 = 1, right (0.2 + 0.1) / 0.1 = 3, then signed
    np.testing.assert_allclose(m1_wheel_speeds(0.2, 0.1, 4, 0.4, y, spin), [1.0, 1.0, -3.0, -3.0])


def test_m1_turns_a_skid_steer_by_its_wheel_speeds_and_signs_them() -> None:
    targets = TargetSet(v_nominal=V_ID, v_compensated=V_ID, delta_nominal=np.zeros(0),
                        delta_compensated=np.zeros(0), v_d=0.2)
    turn = M1Turn(yaw_rate=0.5, lateral=(0.3, -0.3, 0.3, -0.3), spin=(1, 1, -1, -1))
    omega, delta = command(Mode.M1, targets, r_s=R_S, turn=turn)
    # (v_d - yaw_rate * y_i) / r_s: (0.2 -+ 0.15) / 0.1 = 0.5 (left), 3.5 (right), signed
    np.testing.assert_allclose(omega, [0.5, 3.5, -0.5, -3.5], rtol=1e-12)
    assert delta.shape == (0,)
    # a steered rover (no lateral): every wheel at v_d / r_s whatever the yaw rate
    np.testing.assert_allclose(command(Mode.M1, targets, r_s=R_S,
                                       turn=M1Turn(yaw_rate=0.5))[0], [2.0] * 4)
