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


def sync_tolerance_spec(default: float = 0.02) -> ParamSpec:
    """``sync_tolerance`` [s]: a joint's sample nearest an odometry stamp is used if
    within this (:meth:`slipctl.core.inputs.joints.JointHistory.pick`)."""
    return ParamSpec("sync_tolerance", default,
                     "each joint's sample nearest an odometry stamp is used if within this "
                     "[s] (half the encoder period or more)", lo=0.0, hi=1.0)
