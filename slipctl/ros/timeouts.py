"""The one input-timeout parameter every controller node declares (docs/safety.md)."""

from __future__ import annotations

from slipctl.ros.paramspec import ParamSpec

#: Default input timeout [s]: 25 periods of a 100 Hz driver, 5 of 20 Hz odometry.
INPUT_TIMEOUT = 0.25


def input_timeout_spec(default: float = INPUT_TIMEOUT, what: str = "an input") -> ParamSpec:
    """``input_timeout`` [s]: ``what`` counts as missing after this long (the clock
    rules of :mod:`slipctl.ros.freshness`)."""
    return ParamSpec("input_timeout", default,
                     f"{what} counts as missing after this long [s] (steady clock; simulated "
                     "clock under use_sim_time)", lo=0.001, hi=60.0)
