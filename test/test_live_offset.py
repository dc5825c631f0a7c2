"""A clock offset live (issue 29 item 3): slipctl.core.control.live_offset (the offline
method over a sliding window: a known lag found, steady speeds where it does not matter,
unmatched speeds refused) and through the tracker on the constructed hold recording
(test/support/mocap_holds.py: the motion-capture clock 83 ms behind the encoders')."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from slipctl.core.control.live_offset import LiveClockOffset
from slipctl.core.health import Level
from slipctl.core.validation import ParameterError
from test.support import live_feed, mecanum, mocap_holds

R_S = 0.05
RATE = 100.0                                  # estimates a second


def _u(x: np.ndarray) -> np.ndarray:
    """Two wheels' ``r_s omega`` (n, 2) [m/s] at encoder times ``x``: varying over 3
    and 5 s."""
    return np.stack([0.3 + 0.1 * np.sin(2 * math.pi * x / 3.0),
                     0.3 + 0.1 * np.sin(2 * math.pi * x / 5.0 + 1.0)], axis=1)


def _run(est: LiveClockOffset, true: float, t: np.ndarray,
         v: np.ndarray | None = None) -> list:  # type: ignore[type-arg]
    """Feed ``est`` as the tracker does: at each stamp ``t`` (the encoders' clock)
    ``r_s omega = u(t)`` and the motion paired at the offset in force ``c``, which is
    ``true - c`` behind: ``v(t) = 0.97 u(t - (true - c))`` (slip 0.03); or ``v``
    given.  The fits."""
    fits = []
    for k in range(len(t)):
        tk = np.array([t[k]])
        vk = 0.97 * _u(tk - (true - est.offset))[0] if v is None else v[k]
        got = est.add(float(t[k]), vk, _u(tk)[0], R_S, 0.01)
        if got is not None:
            fits.append(got)
    return fits


def test_a_given_offset_is_never_estimated() -> None:
    est = LiveClockOffset(0.25)
    assert _run(est, 0.1, np.arange(0.0, 30.0, 1 / RATE)) == []
    assert (est.offset, est.state.source, est.state.known) == (0.25, "given", True)
    with pytest.raises(ParameterError, match="clock_offset_window"):
        LiveClockOffset(0.0, window=-1.0)


def test_a_known_lag_is_found_and_then_confirmed() -> None:
    est = LiveClockOffset(0.0, window=10.0)
    fits = _run(est, 0.15, np.arange(0.0, 40.0, 1 / RATE))
    # the first fit at 9.5 s of data (0.95 of the window): the lag 0.15 s, noise-free,
    # to the golden section's 1e-4 s (the 10 ms grid's linear interpolation of a 3 s
    # sine adds ~1e-5); the window then starts afresh at the new offset
    assert fits[0].source == "estimated" and fits[0].known
    assert fits[0].offset == pytest.approx(0.15, abs=2e-4)
    # the later fits, every window / 4 = 2.5 s, find a lag under RESOLUTION: confirmed
    assert len(fits) >= 4 and all(f.offset == fits[0].offset for f in fits[1:])
    assert all(f.correlation > 0.99 for f in fits) and est.state.fits == len(fits)


def test_steady_speeds_do_not_matter_and_unmatched_speeds_are_refused() -> None:
    t = np.arange(0.0, 25.0, 1 / RATE)
    est = LiveClockOffset(0.0, window=10.0)
    steady = np.full((len(t), 2), 0.3)
    fits = []
    for k in range(len(t)):
        got = est.add(float(t[k]), 0.97 * steady[k], steady[k], R_S, 0.01)
        if got is not None:
            fits.append(got)
    # no variation: no correlation at any lag, and the slip 0.03 at every lag: known
    assert fits and fits[0].source == "does not matter" and fits[0].known
    assert est.offset == 0.0 and "do not match" in fits[0].why
    rng = np.random.default_rng(1)
    est = LiveClockOffset(0.0, window=10.0)
    noise = np.abs(0.3 + 0.1 * rng.standard_normal((len(t), 2)))
    fits = _run(est, 0.0, t, v=noise)
    # the motion unrelated to the wheels: no lag fits (correlation ~0 < 0.8): refused,
    # whatever the medians do (a slip of unrelated speeds means nothing)
    assert fits and all(not f.known and f.source == "not found" for f in fits)
    assert "best correlation" in fits[-1].why


@pytest.mark.slow
def test_the_hold_recordings_offset_found_live() -> None:
    run = mocap_holds.run(4, 0.05)                        # 59 s
    settings = dataclasses.replace(live_feed.SETTINGS, clock_offset=0.0,
                                   offset_window=20.0)
    live = live_feed.feed(run, settings)
    c = live.tracker.clock_offset
    # bag slip finds -0.0837 s on these recordings (test_mocap_holds, within 5 ms); a
    # 20 s window of them fits within 1 ms of the truth, later windows within 8 ms
    # (RESOLUTION 10 ms: not chased)
    assert c.source == "estimated" and c.known
    assert c.offset == pytest.approx(mecanum.OFFSET, abs=5e-3)
    # said once, as information, when it changed from the 0 s it started at
    assert live.problems.get("clock-offset") == 1
    # nothing trusted before the first fit (0.95 x 20 s of 59 s: a third)
    excluded = dict(live.tracker.status.excluded)
    assert excluded["clock offset unknown"] == pytest.approx(19.0 / 59.0, abs=0.03)
    # the trusted medians as with the offset given (test_slip_rules: 3e-4 statistical)
    np.testing.assert_allclose(live.medians(), mecanum.SLIPS, atol=0.003)
    level, text = live.tracker.status.level()
    assert level == Level.OK
    assert "clock offset -0.08" in text and "(estimated)" in text


def test_a_tracker_says_an_offset_not_found_and_trusts_nothing() -> None:
    from slipctl.core.control.slip_estimation import SlipEstimate
    from slipctl.core.control.slip_tracking import SlipTracker, SlipTracking, trusted
    from slipctl.core.errors import Problem
    from slipctl.core.inputs.odometry import OdomSample
    from slipctl.core.inputs.plausibility import InputLimits
    from slipctl.core.rover.driven import DrivenRover
    from slipctl.core.rover.rover_file import default_rover

    rover = DrivenRover.from_model(default_rover())
    tracker = SlipTracker(rover, SlipTracking(
        tau=0.0, v_min=0.01, sync_tolerance=0.02, rate_window=0.1, restart_gap=0.5,
        offset_window=4.0), InputLimits(), joint_history=0.5)
    rng = np.random.default_rng(3)
    names = rover.wheel_joints + rover.chain_joints
    got: list[object] = []
    for k in range(600):                       # 50 Hz, 12 s
        t = 1.0 + 0.02 * k
        omega = (0.3 + 0.1 * math.sin(2 * math.pi * t / 3.0)) / rover.r_s
        got += tracker.add_joints(names, [0.0] * len(names),
                                  [omega] * 4 + [0.0] * len(rover.chain_joints), [], t)
        v = abs(0.3 + 0.1 * rng.standard_normal())        # unrelated to the wheels
        got += tracker.add_odometry(OdomSample(
            position=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.0, 1.0), R=np.eye(3),
            v_body=(v, 0.0, 0.0), w_body=(0.0, 0.0, 0.0), stamp=t, stamp_ns=round(t * 1e9)))
    said = [g for g in got if isinstance(g, Problem) and g.key == "clock-offset"]
    est = [g for g in got if isinstance(g, SlipEstimate)]
    # fits every 1 s from 3.8 s of data on: each one said (a warning; throttled by the
    # node's ProblemLog), and not one estimate trusted
    assert len(said) >= 5 and all(p.level == "warn" for p in said)
    assert "clock offset not found over the last 4 s" in said[0].text
    assert len(est) > 500 and all(np.isnan(trusted(e)).all() for e in est)
    level, text = tracker.status.level()
    assert level == Level.WARN and text.startswith("clock offset not found")
