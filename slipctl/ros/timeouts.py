"""The time parameters of the controller nodes, one meaning each (docs/safety.md).

* ``input_timeout``: the one stop rule's age (:func:`slipctl.core.control.stop.staleness`,
  the clock rules of :mod:`slipctl.ros.freshness`): an input older than this counts as
  missing.  The mux stops the wheels on it; the inverse kinematics and the compensator
  take v_d = 0 on a missing /cmd_vel.
* ``restart_gap``: a pause between two stamps of a filtered stream longer than this
  restarts the filter (:class:`slipctl.core.inputs.timing.SampleClock`: the PID, the
  slip filter, the mux's rate limiter).
* ``max_odom_lag`` (inverse kinematics): a compensated command stamped further than
  this after the odometry sample it is paired with gets no targets.
* ``joint_history`` (slip estimator): joint samples are kept this long, and odometry
  this far ahead of the encoders stops waiting for them.
* ``clock_lease_max`` (mux, under use_sim_time): the longest liveliness lease of a
  /clock publisher the simulator watch accepts (:class:`slipctl.ros.freshness.ClockLiveliness`).
* ``sync_tolerance``: a joint's sample is paired with an odometry stamp if within this.

The simulator has its own, ``command_timeout`` (:mod:`sim_bridge.params`).
"""

from __future__ import annotations

from slipctl.ros.freshness import CLOCK_LEASE
from slipctl.ros.paramspec import ParamSpec

#: Default input timeout [s]: 25 periods of a 100 Hz driver, 5 of 20 Hz odometry.
INPUT_TIMEOUT = 0.25
#: Default restart gap [s] (the input timeout's value before the two were told apart).
RESTART_GAP = 0.25


def input_timeout_spec(default: float = INPUT_TIMEOUT, what: str = "an input") -> ParamSpec:
    """``input_timeout`` [s]: ``what`` counts as missing after this long (the stop rule,
    :func:`slipctl.core.control.stop.staleness`)."""
    return ParamSpec("input_timeout", default,
                     f"{what} counts as missing after this long [s] (steady clock; simulated "
                     "clock under use_sim_time)", lo=0.001, hi=60.0)


def restart_gap_spec(what: str, default: float = RESTART_GAP) -> ParamSpec:
    """``restart_gap`` [s]: a longer pause between stamps restarts ``what``."""
    return ParamSpec("restart_gap", default,
                     f"a pause between stamps longer than this [s] restarts {what}",
                     lo=0.001, hi=60.0)


def clock_offset_specs() -> list[ParamSpec]:
    """``clock_offset`` [s] and ``clock_offset_window`` [s]: the motion's clock minus the
    encoders', given or estimated (:mod:`slipctl.core.control.live_offset`)."""
    return [ParamSpec("clock_offset", 0.0, "the motion's clock minus the encoders' [s] "
                      "(bag slip's --clock-offset): given with clock_offset_window 0, else "
                      "where the estimate starts", lo=-1e6, hi=1e6),
            ParamSpec("clock_offset_window", 0.0, "> 0: the clock offset is estimated over "
                      "a sliding window this long [s] by bag slip's method (the slip is "
                      "trusted once it is found, or shown not to matter; 20 s for motion "
                      "capture on its own clock); 0: clock_offset is given (one clock: the "
                      "estimates as before)", lo=0.0, hi=3600.0)]


def max_odom_lag_spec(default: float = INPUT_TIMEOUT) -> ParamSpec:
    """``max_odom_lag`` [s]: how far a command's stamp may run past its odometry sample."""
    return ParamSpec("max_odom_lag", default,
                     "a compensated command stamped further than this [s] after the "
                     "odometry sample it is paired with gets no targets", lo=0.001, hi=60.0)


def joint_history_spec(default: float = 1.0) -> ParamSpec:
    """``joint_history`` [s]: joint samples kept; odometry this far ahead stops waiting."""
    return ParamSpec("joint_history", default,
                     "joint samples are kept this long [s]; odometry this far ahead of the "
                     "encoders stops waiting for them (no estimate)", lo=0.01, hi=60.0,
                     read_only=True)


def clock_lease_spec(default: float = CLOCK_LEASE) -> ParamSpec:
    """``clock_lease_max`` [s]: the longest /clock liveliness lease accepted."""
    return ParamSpec("clock_lease_max", default,
                     "under use_sim_time: the longest liveliness lease [s] of a /clock "
                     "publisher accepted; a simulator is taken for gone once its lease "
                     "expires", lo=CLOCK_LEASE, hi=3600.0, read_only=True)


def sync_tolerance_spec(default: float = 0.02) -> ParamSpec:
    """``sync_tolerance`` [s]: a joint's sample nearest an odometry stamp is used if
    within this (:class:`slipctl.core.inputs.chain_joints.ChainJointReader`)."""
    return ParamSpec("sync_tolerance", default,
                     "each joint's sample nearest an odometry stamp is used if within this "
                     "[s] (half the encoder period or more)", lo=0.0, hi=1.0)
