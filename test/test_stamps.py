"""The one stamp conversion (slipctl.core.stamps) and its rounding carry."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from slipctl.core import stamps

NS = st.integers(min_value=0, max_value=2**31 * stamps.NS_PER_S - 1)


@given(NS)
def test_ns_round_trips_through_the_pair(ns: int) -> None:
    sec, nanosec = stamps.from_ns(ns)
    assert 0 <= nanosec < stamps.NS_PER_S
    assert stamps.to_ns(sec, nanosec) == ns


@given(st.integers(min_value=0, max_value=2**31 - 2),
       st.integers(min_value=1, max_value=499))
def test_a_rounding_carry_advances_the_second(sec: int, below_ns: int) -> None:
    # A time within half a nanosecond of the next second, (sec + 1) - below * 1e-12 s,
    # rounds to the whole second sec + 1: the pair must be (sec + 1, 0).  Before the
    # fix, the test run's stamps wrapped nanosec to 0 and kept sec: 1 s back.
    t = (sec + 1) - below_ns * 1e-12
    assume(t < sec + 1)  # representable below the second
    got = stamps.from_seconds(t)
    want_ns = round(t * 1e9)
    assert got == divmod(want_ns, stamps.NS_PER_S)
    assert stamps.to_ns(*got) == want_ns
    # never a stamp behind the time it stands for by more than half a nanosecond
    assert stamps.to_ns(*got) >= t * 1e9 - 0.5 - 1e-6 * t


@given(st.floats(min_value=0.0, max_value=1e6, allow_nan=False))
def test_seconds_from_the_pair_is_within_a_nanosecond(t: float) -> None:
    ns = stamps.ns_from_seconds(t)
    # |ns * 1e-9 - t| <= 0.5 ns of rounding plus float error of the products
    assert abs(stamps.seconds(ns) - t) <= 0.5e-9 + 4 * math.ulp(t) + 1e-15


def test_the_synthetic_run_stamps_carry() -> None:
    # 1.9999999999 s rounds to 2 s: (2, 0); the old code of the synthetic run gave (1, 0)
    from test.support.synthetic import SynthRun
    clock = SynthRun().message("/clock", 1.9999999999).clock
    assert (clock.sec, clock.nanosec) == (2, 0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_time_is_refused_with_its_value(bad: float) -> None:
    with pytest.raises(stamps.StampError, match=repr(bad)):
        stamps.from_seconds(bad)
