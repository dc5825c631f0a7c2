"""Fig. 8 feedforward + feedback velocity compensator."""

from __future__ import annotations

import numpy as np
import pytest

from slipctl.core.control.pid import PidParams, VelocityCompensator
from slipctl.core.validation import ParameterError


def _closed_loop(pid: VelocityCompensator, v_d: np.ndarray, slip: float, dt: float = 0.01,
                 t_plant: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Body speed as a first-order lag (t_plant [s]) of (1 - slip) * v_c."""
    v = 0.0
    vs, vcs = [], []
    for vd in v_d:
        vc = pid.update(float(vd), v, dt).v_c
        v += dt / t_plant * ((1.0 - slip) * vc - v)
        vs.append(v)
        vcs.append(vc)
    return np.array(vs), np.array(vcs)


def test_the_default_compensator_acts_with_the_papers_gains() -> None:
    # Sec. IV, M3: k_p = 10, k_d = 2, k_i = 0.  Driven with a known measurement, the
    # default compensator must give v_c = v_d + 10 e - 2 dv_m/dt (filtered), no integral
    pid = VelocityCompensator()
    dt, v_d = 0.01, 0.2
    # 10 s at a constant error e = 0.2 - 0.19 = 0.01 m/s: v_c = 0.2 + 10 * 0.01 = 0.3 at
    # the end (a k_i would add k_i * e * 10 s).  Issue 28: the start is bumpless, so the
    # first step is not 0.3 but the measured 0.19 plus one ramp step 0.5 * 0.01 = 0.005,
    # plus k_p times the reference filter's first move, a^2 * 0.005 (a = dt / 0.51)
    out = [pid.update(v_d, 0.19, dt) for _ in range(1000)]
    a = dt / (0.5 + dt)
    assert out[0].v_c == pytest.approx(0.195 + 10.0 * a * a * 0.005, abs=1e-12)
    assert out[-1].v_c == pytest.approx(0.3, abs=1e-8)   # the filter: 20 tau_m, e^-20 left
    # then the measurement rises at 0.05 m/s^2 for 100 steps (to 0.24 m/s).  The
    # default law steps on a low-passed measurement (issue 23; test_chatter.py and the
    # loop study check it); with that filter off and the derivative filter of before,
    # tau_d = 0.1 s, the terms have closed forms: the raw derivative is -0.05, filtered
    # with a = dt / (tau_d + dt): d = -2 * 0.05 * (1 - (1 - a)^100) = -0.1 m/s;
    # p = 10 (0.2 - 0.24) = -0.4 m/s
    pid = VelocityCompensator(PidParams(tau_m=0.0, tau_d=0.1, ramp_rate=0.0))
    pid.update(v_d, 0.19, dt)
    v_m = 0.19 + 0.05 * dt * np.arange(1, 101)
    last = [pid.update(v_d, float(v), dt) for v in v_m][-1]
    a = dt / (0.1 + dt)
    d = -2.0 * 0.05 * (1.0 - (1.0 - a) ** 100)
    assert last.d == pytest.approx(d, rel=1e-9)
    assert last.p == pytest.approx(10.0 * (v_d - 0.24), rel=1e-9)
    assert last.i == 0.0
    assert last.v_c == pytest.approx(v_d + 10.0 * (v_d - 0.24) + d, abs=1e-12)
    assert not last.saturated       # -0.3 m/s: inside the default +-0.5 m/s


def test_step_response_steady_state_with_slip() -> None:
    # k_i = 0, v_m = (1 - s) v_c at steady state: v_c = v_d + k_p (v_d - (1 - s) v_c)
    # => v_m / v_d = (1 - s)(1 + k_p)/(1 + k_p (1 - s)) = 0.8*11/9 = 0.97778 (s = 0.2)
    pid = VelocityCompensator(PidParams(v_min=-1.0, v_max=1.0))
    v, vc = _closed_loop(pid, np.full(1500, 0.1), slip=0.2)
    assert v[-1] == pytest.approx(0.1 * 0.8 * 11 / 9, rel=1e-3)
    assert vc[-1] == pytest.approx(0.1 * 11 / 9, rel=1e-3)
    # uncompensated (passthrough) the rover would settle at 0.08 m/s
    assert v[-1] > 0.097


def test_integral_removes_the_residual_error() -> None:
    pid = VelocityCompensator(PidParams(ki=5.0, v_min=-1.0, v_max=1.0))
    v, _ = _closed_loop(pid, np.full(2000, 0.1), slip=0.3)
    assert v[-1] == pytest.approx(0.1, rel=1e-3)


def test_no_derivative_kick_on_setpoint_step() -> None:
    # measurement constant at 0: after a step of v_d to 0.1 the output is exactly
    # v_d + k_p e = 0.1 + 10*0.1 = 1.1 (no k_d/dt spike), then saturates at v_max
    # (the derivative filter alone, no measurement filter and no ramp: the law before
    # issues 23 and 28; with the ramp the reference would move 0.5 * 0.01 a step)
    pid = VelocityCompensator(PidParams(tau_m=0.0, tau_d=0.1, v_min=-5.0, v_max=5.0,
                                        ramp_rate=0.0))
    pid.update(0.05, 0.0, 0.01)
    out = pid.update(0.1, 0.0, 0.01)
    assert out.v_c == pytest.approx(1.1)
    assert out.d == 0.0
    # a measurement step does give a derivative term: -k_d * a * dv/dt with
    # a = dt/(tau_d + dt) = 0.01/0.11: -2 * (0.01/0.11) * 0.02/0.01 = -0.3636
    out = pid.update(0.1, 0.02, 0.01)
    assert out.d == pytest.approx(-2.0 * (0.01 / 0.11) * 2.0)


def test_saturation_and_anti_windup() -> None:
    # an unreachable speed for 5 s, then a reachable one: with conditional integration
    # v_c leaves the limit at once; with a wound-up integrator it stays saturated
    dt, ki = 0.01, 5.0
    v_d = np.concatenate([np.full(500, 0.3), np.full(300, 0.05)])
    results = {}
    for aw in (True, False):
        # the law before issue 23 (no measurement filter, no ramp: the step of v_d
        # to 0.05 is at once): the integrator alone
        pid = VelocityCompensator(PidParams(ki=ki, tau_m=0.0, tau_d=0.1, v_min=0.0, v_max=0.2,
                                            anti_windup=aw, ramp_rate=0.0))
        v, vc = _closed_loop(pid, v_d, slip=0.2, dt=dt)
        assert np.all((vc >= 0.0) & (vc <= 0.2))
        results[aw] = (v, vc, pid.integral)
    assert results[True][1][499] == pytest.approx(0.2)          # saturated while unreachable
    # after the drop: with anti-windup v_c is below the limit within 0.1 s
    assert results[True][1][510] < 0.2
    assert results[False][1][510] == pytest.approx(0.2)
    err_aw = np.abs(results[True][0][600:] - 0.05).max()
    err_wu = np.abs(results[False][0][600:] - 0.05).max()
    assert err_aw < 0.005 < err_wu


@pytest.mark.parametrize(("t_plant", "stable"), [(0.25, True), (0.2, False)])
def test_discrete_stability_limit_of_the_proportional_loop(t_plant: float, stable: bool) -> None:
    # P only (k_d = 0), plant v+ = v + dt/T ((1 - s) v_c - v): the closed-loop pole is
    # 1 - dt/T (1 + k_p (1 - s)); with dt = 0.05, s = 0.2, k_p = 10 it is
    # 1 - 0.05*9/0.25 = -0.8 (stable) and 1 - 0.05*9/0.2 = -1.25 (unstable: a limit
    # cycle, bounded by the output limits)
    pid = VelocityCompensator(PidParams(kd=0.0, tau_m=0.0, v_min=-1.0, v_max=1.0))
    v, vc = _closed_loop(pid, np.full(400, 0.1), slip=0.2, dt=0.05, t_plant=t_plant)
    if stable:
        assert v[-1] == pytest.approx(0.1 * 0.8 * 11 / 9, rel=1e-3)
    else:
        assert np.ptp(vc[-20:]) > 1.0               # a limit cycle, bounded only by
        assert np.all(np.abs(vc) <= 1.0)            # the output saturation


def test_passthrough_and_stop() -> None:
    pid = VelocityCompensator(PidParams(v_max=0.3))
    pid.update(0.1, 0.0, 0.01)
    out = pid.update(0.1, 0.0, 0.01, enabled=False)
    assert out.v_c == pytest.approx(0.1) and out.p == 0.0
    assert pid.update(0.5, 0.0, 0.01, enabled=False).v_c == pytest.approx(0.3)   # saturated
    # stop command: zero output even while the rover still moves
    assert pid.update(0.0, 0.1, 0.01).v_c == 0.0


def test_bad_inputs_hold_the_last_output() -> None:
    pid = VelocityCompensator()
    good = pid.update(0.1, 0.09, 0.01)
    for args in ((float("nan"), 0.1, 0.01), (0.1, float("inf"), 0.01), (0.1, 0.1, 0.0),
                 (0.1, 0.1, -1.0)):
        out = pid.update(*args)
        assert not out.valid
        assert out.v_c == good.v_c


def test_noise_amplification_is_bounded_by_the_derivative_filter() -> None:
    # odometry noise sigma = 0.01 m/s at 50 Hz; v_c noise is dominated by k_p*sigma =
    # 0.1 m/s; without the filter the derivative adds k_d*sqrt(2)*sigma/dt = 1.4 m/s
    rng = np.random.default_rng(1)
    noise = rng.normal(0.0, 0.01, 2000)
    stds = {}
    for tau in (0.0, 0.1):
        pid = VelocityCompensator(PidParams(tau_d=tau, tau_m=0.0, v_min=-10.0, v_max=10.0))
        stds[tau] = np.std([pid.update(0.1, 0.1 + n, 0.02).v_c for n in noise][10:])
    assert stds[0.0] > 1.0
    assert stds[0.1] < 0.3


def test_params_validation() -> None:
    with pytest.raises(ParameterError, match="v_min"):
        PidParams(v_min=0.5, v_max=0.1)
    with pytest.raises(ParameterError, match=r"pid\.kp"):
        PidParams(kp=-1.0)


def test_an_implausible_measurement_spike_is_bounded_and_recovers_within_tau_d() -> None:
    # the paper's gains at 100 Hz, steady at v = v_d = 0.2 m/s, then one sample of
    # 1.9 m/s (inside the 2 m/s plausibility bound, so the node passes it on)
    p = PidParams(kp=10.0, kd=2.0, tau_d=0.1, tau_m=0.0, max_accel=20.0)
    pid = VelocityCompensator(p)
    dt = 0.01
    for _ in range(50):
        pid.update(0.2, 0.2, dt)
    a = dt / (p.tau_d + dt)
    spike = pid.update(0.2, 1.9, dt)
    # raw derivative clipped to -max_accel: the filter holds at most
    # a * kd * max_accel = (0.01 / 0.11) * 2 * 20 = 3.6 m/s of derivative term
    assert spike.d == pytest.approx(-a * p.kd * p.max_accel, rel=1e-9)
    # the return to 0.2 m/s is clipped too (+20): the filter is left at
    # -a*20 + a*(20 + a*20) = a^2 * 20 = 0.165, d = 0.33 m/s, which decays by (1 - a) a
    # step: after 5 tau_d (50 steps) 0.33 * (1 - a)^49 = 0.003 m/s
    out = [pid.update(0.2, 0.2, dt) for _ in range(50)]
    assert out[0].d == pytest.approx(p.kd * a * a * p.max_accel, rel=1e-9)
    assert abs(out[-1].d) < 0.004
    assert abs(out[-1].v_c - 0.2) < 0.004


def test_the_measurement_filter_keeps_the_steady_state_and_smooths_a_step() -> None:
    # two stages of a = dt/(tau_m + dt) = 0.01/0.51: after a step of v_m from 0.1 to 0
    # at v_d = 0.1 the first stage is 0.1 (1 - a), the second 0.1 - 0.1 a^2, so the
    # P term is k_p * 0.1 a^2 (the raw law would give k_p * 0.1 = 1.0 at once) ...
    p = PidParams(kd=0.0, v_min=-5.0, v_max=5.0)
    pid = VelocityCompensator(p)
    pid.update(0.1, 0.1, 0.01)
    a = 0.01 / (p.tau_m + 0.01)
    assert pid.update(0.1, 0.0, 0.01).p == pytest.approx(10.0 * 0.1 * a * a, rel=1e-9)
    # ... and after 20 tau_m the whole k_p * 0.1: the filter's DC gain is 1
    out = [pid.update(0.1, 0.0, 0.01) for _ in range(1000)]
    assert out[-1].p == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("t_plant", [0.01, 0.02, 0.1, 0.5])
def test_the_papers_gains_settle_with_a_one_period_delay(t_plant: float) -> None:
    # k_p = 10, k_d = 2 at 100 Hz; the plant answers v_c in the next period (its lag
    # t_plant from 0.01 s, a rover whose body follows its wheels within a period, to
    # 0.5 s).  Raw measurement and a first-order derivative filter (the law before
    # issue 23): for t_plant <= 0.1 s the loop gain at the Nyquist frequency,
    # (k_p + k_d/(tau_d + dt/2)) |P(-1)| = 29 * 0.8 a/(2 - a), a = dt/t_plant, is
    # above 1 and v_c cycles between its limits.  With the measurement filter the
    # loop settles to the steady state of test_step_response_steady_state_with_slip.
    settled = 0.1 * 0.8 * 11 / 9
    pid = VelocityCompensator(PidParams(v_min=-1.0, v_max=1.0))
    v, vc = _closed_loop(pid, np.full(2500, 0.1), slip=0.2, t_plant=t_plant)
    assert v[-1] == pytest.approx(settled, rel=1e-6)
    assert np.ptp(vc[-500:]) < 1e-6
    old = VelocityCompensator(PidParams(tau_m=0.0, tau_d=0.1, v_min=-1.0, v_max=1.0))
    _, vc_old = _closed_loop(old, np.full(1500, 0.1), slip=0.2, t_plant=t_plant)
    if t_plant <= 0.1:
        assert np.ptp(vc_old[-500:]) > 1.0          # a limit cycle between the limits


def test_a_spike_through_the_measurement_filter_is_spread_not_saturating() -> None:
    # defaults (tau_m = 0.5 s): one sample of 1.9 m/s at v = v_d = 0.2 m/s enters the
    # first stage as a * 1.7 = 0.033 m/s and the second one as a few mm/s at most
    # (measured: v_c dips by 0.146 m/s after 0.16 s, 0.008 m/s left after 2.5 s)
    pid = VelocityCompensator()
    for _ in range(50):
        pid.update(0.2, 0.2, 0.01)
    out = [pid.update(0.2, 1.9, 0.01)] + [pid.update(0.2, 0.2, 0.01) for _ in range(300)]
    dev = np.array([o.v_c - 0.2 for o in out])
    assert not any(o.saturated for o in out)
    assert np.abs(dev).max() < 0.16
    assert abs(dev[250]) < 0.01


# --------------------------------------------------------------- issue 28: a start without a lurch


def _lurch_plant(pid: VelocityCompensator, v_d: np.ndarray, dt: float = 0.01,
                 lag: float = 0.1, accel: float = 0.92, cap: float = 0.276
                 ) -> tuple[np.ndarray, np.ndarray]:
    """A rover from standstill with El-Dorado II's limits: the wheels follow v_c at most
    ``accel`` [m/s^2] (the mux's alpha_max r_s), up to ``cap`` [m/s] (omega_max r_s),
    the body the wheels with a first-order ``lag`` [s]; v_c acts one period later."""
    wheel = body = 0.0
    vs, vcs = [], []
    for vd in v_d:
        vc = pid.update(float(vd), body, dt).v_c
        wheel += min(max(min(vc, cap) - wheel, -accel * dt), accel * dt)
        body += dt / lag * (wheel - body)
        vs.append(body)
        vcs.append(vc)
    return np.array(vs), np.array(vcs)


def test_the_reference_ramps_from_the_measured_speed_at_the_rate() -> None:
    # ramp 0.5 m/s^2 at 100 Hz: 0.005 m/s a step.  From a measured 0.05 m/s the
    # reference is 0.05 + 0.005 k after k steps, and v_d = 0.2 after 30 steps
    pid = VelocityCompensator(PidParams(ramp_rate=0.5))
    refs = []
    for _ in range(40):
        pid.update(0.2, 0.05, 0.01)
        refs.append(pid.reference)
    assert refs[0] == pytest.approx(0.055, abs=1e-12)
    assert refs[9] == pytest.approx(0.1, abs=1e-12)
    assert refs[29] == pytest.approx(0.2, abs=1e-12)
    assert refs[-1] == pytest.approx(0.2, abs=1e-12)      # held at v_d, not past it
    # a step down moves it down at the same rate: 0.2 - 0.005 k towards 0.1
    down = []
    for _ in range(25):
        pid.update(0.1, 0.2, 0.01)
        down.append(pid.reference)
    assert down[9] == pytest.approx(0.15, abs=1e-12)
    assert down[-1] == pytest.approx(0.1, abs=1e-12)
    # without a ramp the reference is v_d at once
    flat = VelocityCompensator(PidParams(ramp_rate=0.0))
    flat.update(0.2, 0.05, 0.01)
    assert flat.reference == 0.2


def test_a_start_is_bumpless_from_the_measured_speed() -> None:
    # the rover already rolls at 0.15 m/s when the compensator starts (after a stop or a
    # restart) at v_d = 0.2 m/s; a = dt / (tau_m + dt) = 0.01 / 0.51
    a = 0.01 / 0.51
    # ramp: the reference starts at 0.15 and moves 0.005; both filters start at 0.15,
    # so the first P term is k_p (r_f - v_f) = 10 * a^2 * 0.005
    pid = VelocityCompensator()
    first = pid.update(0.2, 0.15, 0.01)
    assert first.v_c == pytest.approx(0.155 + 10.0 * a * a * 0.005, abs=1e-12)
    # no ramp: v_c = v_d + 10 * a^2 * 0.05 (the reference filter's first move)
    pid = VelocityCompensator(PidParams(ramp_rate=0.0))
    assert pid.update(0.2, 0.15, 0.01).v_c == pytest.approx(0.2 + 10.0 * a * a * 0.05,
                                                            abs=1e-12)
    # the law before issue 28 kicks: 0.2 + 10 (0.2 - 0.15) = 0.7, saturated at 0.5
    old = VelocityCompensator(PidParams(ramp_rate=0.0, filter_reference=False))
    out = old.update(0.2, 0.15, 0.01)
    assert out.v_c == pytest.approx(0.5) and out.saturated
    # and its feedforward is the v_d of now, not the one it last stepped on
    assert old.feedforward(0.3, 0.0) == pytest.approx(0.3)
    # without a measurement to step on yet, the feedforward is the measured speed
    # (ramp on), and the held reference once running; a stop resets to a new start
    pid = VelocityCompensator()
    assert pid.feedforward(0.2, 0.15) == pytest.approx(0.15)
    pid.update(0.2, 0.15, 0.01)
    assert pid.feedforward(0.2, 0.0) == pytest.approx(0.155)
    assert pid.update(0.0, 0.15, 0.01).v_c == 0.0
    assert pid.reference is None and pid.feedforward(0.2, 0.1) == pytest.approx(0.1)


def test_the_feedback_on_the_measurement_is_unchanged() -> None:
    # filtering the reference changes the path from v_d only: the response to the
    # measurement (the loop, its margins, the chatter) is the law of before, sample for
    # sample (the loop study's impulse response of -dv_c/dv_m)
    from slipctl.experiments.studies.loop import controller_impulse

    new = controller_impulse(PidParams(), n=400)
    old = controller_impulse(PidParams(filter_reference=False, ramp_rate=0.0), n=400)
    assert np.max(np.abs(new - old)) < 1e-9
    # at a constant v_d, once the reference filter has settled, the two laws give the
    # same v_c on the same noisy measurement
    rng = np.random.default_rng(3)
    v_m = 0.2 + rng.normal(0.0, 0.005, 1500)
    a, b = VelocityCompensator(), VelocityCompensator(PidParams(filter_reference=False))
    out_a = [a.update(0.2, float(v), 0.01).v_c for v in v_m]
    out_b = [b.update(0.2, float(v), 0.01).v_c for v in v_m]
    # the reference filter's start (0.2 - v_m[0], a few mm/s) decays as t e^(-t/tau_m):
    # after 15 s (30 tau_m) it is below 1e-9 m/s
    assert abs(out_a[-1] - out_b[-1]) < 1e-9


def test_no_windup_of_the_filter_while_the_wheels_are_at_their_limit() -> None:
    # From standstill at v_d = 0.2 m/s with El-Dorado II's limits (_lurch_plant).  The
    # law before issue 28 compares the raw v_d with the filtered speed: v_c sits on
    # v_max = 0.5 m/s while the filter lags (two stages of 0.5 s), the wheels run at
    # their cap 0.276 m/s, and the body gets there: peak 0.276 / 0.2 = 1.38, then it
    # dips below 0.85 v_d when the filter catches up.  The law now: peak at most
    # 1.05 v_d, and above 0.85 v_d once at 0.95 v_d (issue 28's targets).
    v_d = np.full(600, 0.2)
    old, old_vc = _lurch_plant(VelocityCompensator(
        PidParams(filter_reference=False, ramp_rate=0.0)), v_d)
    assert old.max() == pytest.approx(0.276, abs=0.002)
    assert old_vc[:50].min() == pytest.approx(0.5)              # saturated from the start
    new, new_vc = _lurch_plant(VelocityCompensator(), v_d)
    assert new.max() <= 1.05 * 0.2
    reached = int(np.flatnonzero(new >= 0.95 * 0.2)[0])
    assert new[reached:].min() >= 0.85 * 0.2
    assert new_vc.max() < 0.5                                   # never saturated
    assert new[-1] == pytest.approx(0.2, abs=1e-3)              # the same steady state
