"""Chatter (issue 23): M3's wheel commands and efforts on a short flat run through the
whole ROS graph, read back from the bags (``RunMetrics.command_step_rms`` /
``effort_step_rms``, what ``bag summary`` and the experiment tables report)."""

from __future__ import annotations

import numpy as np
import pytest

from slipctl.bag.analysis.metrics import Window, step_rms
from slipctl.experiments.engine.cluster import EngineOptions, run_specs
from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec

#: Steady state: the window starts after the start-up (x = 0.6 m is t ~ 3 s at 0.2 m/s).
FLAT = {"terrain": "flat", "v_d": 0.2, "x_from": 0.6, "x_to": 1.1, "x_end": 1.15}
NOISE = 0.005           # m/s: the odometry-noise study's level


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, RunResult]:
    bags = tmp_path_factory.mktemp("bags")
    specs = [RunSpec(method="M1", bag=str(bags / "m1.mcap"), **FLAT),
             RunSpec(method="M3", bag=str(bags / "m3.mcap"), **FLAT),
             RunSpec(method="M3", odom_noise=NOISE, bag=str(bags / "m3n.mcap"), **FLAT)]
    out = run_specs(specs, options=EngineOptions(jobs=2))
    for r in out:
        assert r.ok, r
    return {"M1": out[0], "M3": out[1], "M3 noisy": out[2]}


@pytest.mark.slow
def test_m3_commands_are_steady_on_flat_ground(runs: dict[str, RunResult]) -> None:
    m1, m3 = runs["M1"].metrics, runs["M3"].metrics
    assert m1.command_step_rms is not None and m3.command_step_rms is not None
    # M1 commands v_d / r_s: the same value every period
    assert m1.command_step_rms < 1e-9
    # issue 23's bound; the limit cycle of the unfiltered law gave 0.1 rad/s (the mux's
    # acceleration limit, alpha_max dt = 10 rad/s^2 * 0.01 s, every period)
    assert m3.command_step_rms <= 0.01


@pytest.mark.slow
def test_m3_efforts_are_as_steady_as_m1s(runs: dict[str, RunResult]) -> None:
    m1, m3 = runs["M1"].metrics, runs["M3"].metrics
    assert m1.effort_step_rms is not None and m3.effort_step_rms is not None
    # at most 3x M1's (the limit cycle: 0.2 N m, 25x); 1 mN m is the floor where the
    # lugs' contact alone moves the efforts
    assert m3.effort_step_rms <= 3.0 * max(m1.effort_step_rms, 1e-3)


@pytest.mark.slow
def test_m3_commands_stay_steady_with_noisy_odometry(runs: dict[str, RunResult]) -> None:
    m = runs["M3 noisy"].metrics
    # k_p = 10 on white noise of 5 mm/s unfiltered would move v_c by 10 * sqrt(2) * 5 mm/s
    # = 0.07 m/s a period (0.7 rad/s at r_s = 0.097 m); issue 23's bound is 0.03 rad/s
    assert m.command_step_rms is not None and m.command_step_rms <= 0.03
    assert m.mean_speed == pytest.approx(0.2, rel=0.05)


def test_step_rms_of_an_alternating_signal() -> None:
    # +-a alternating: every step is 2a, so the RMS is 2a; a constant column gives 0;
    # samples outside the window and pairs with a NaN are left out
    t = np.arange(10) * 0.01
    v = np.column_stack([0.05 * (-1.0) ** np.arange(10), np.full(10, 3.0)])
    v[0, 1] = np.nan
    rms = step_rms(t, v, Window(0.015, 1.0))
    assert rms[0] == pytest.approx(0.1)
    assert rms[1] == 0.0
    assert step_rms(t, v, Window(0.5, 1.0)) == [None, None]


def test_the_loop_study_finds_the_limit_cycle_and_its_cure() -> None:
    # a plant that answers in the next period with a lag of 2 periods (y[n] = 1 - 0.5^n,
    # |P(-1)| = 0.5/1.5 = 1/3): before, the controller's Nyquist gain 29 gives |L| = 9.7
    # (-19.7 dB of gain margin); after, |L| there is far below 1 and the phase margin
    # positive
    from slipctl.core.control.pid import PidParams
    from slipctl.experiments.studies.loop import (
        BEFORE,
        controller_impulse,
        frequency_response,
        grid,
        margins,
    )

    n = np.arange(400)
    h = np.diff(np.concatenate([[0.0], 1.0 - 0.5 ** n]))
    theta = grid()
    P = frequency_response(h)
    K0 = frequency_response(controller_impulse(BEFORE))
    before = margins(K0 * P, K0, theta)
    assert before.gain_margin_db == pytest.approx(-20 * np.log10(29.048 / 3), abs=0.1)
    K1 = frequency_response(controller_impulse(PidParams()))
    after = margins(K1 * P, K1, theta)
    assert after.gain_margin_db > 20.0
    assert after.phase_margin_deg is not None and after.phase_margin_deg > 30.0
