"""The live slip estimate of one rover: odometry and joint samples in, estimates out.

What the ``slip_estimator`` node does between its subscriptions and its publishers, in
one object with no ROS in it (the node converts the messages and publishes what
:class:`SlipTracker` hands back):

1. every odometry sample waits until each joint the rover needs has a sample at or
   after its stamp (:class:`slipctl.core.inputs.chain_joints.OdometryWait`), or is
   given up with the reason;
2. at a sample whose joint samples are in: the wheel speeds and the chain state at its
   stamp (:class:`~slipctl.core.inputs.chain_joints.ChainJointReader`: within the sync
   tolerance [s], position-only encoders differentiated over ``rate_window`` [s], scaled
   by ``speed_factor`` to rad/s);
3. the step since the previous odometry stamp (:class:`slipctl.core.inputs.timing.SampleClock`):
   a repeated stamp is skipped, a stamp that went back or a pause over
   ``restart_gap`` [s] restarts the slip filter (with a warning);
4. the filter and Eq. 3
   (:class:`slipctl.core.control.slip_estimation.ChainSlipEstimator`).

Every reason there is no estimate comes back as a
:class:`~slipctl.core.errors.Problem`, in order with the estimates.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from slipctl.core.control.slip_estimation import (
    ChainSlipEstimator,
    SlipEstimate,
    SlipEstimatorParams,
)
from slipctl.core.errors import DomainError, Problem
from slipctl.core.inputs.chain_joints import ChainJointReader, OdometryWait
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.odometry import OdomSample
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.inputs.timing import SampleClock, StepKind
from slipctl.core.rover.driven import DrivenRover

#: Odometry samples waiting for their joint samples, at most.
MAX_PENDING = 64


@dataclass(frozen=True, kw_only=True)
class SlipTracking:
    """The settings of a :class:`SlipTracker` (the node's parameters).

    Attributes
    ----------
    tau : the slip filter's time constant [s] (:class:`SlipEstimatorParams`).
    v_min : the standstill speed [m/s] (:class:`SlipEstimatorParams`).
    sync_tolerance : a joint sample is used if within this of the odometry stamp [s].
    rate_window : position-only encoders: their speed is the slope over this [s].
    restart_gap : a longer pause between odometry stamps restarts the filter [s].
    speed_factor : the encoders' velocity unit in rad/s [rad/s per unit].
    """

    tau: float
    v_min: float
    sync_tolerance: float
    rate_window: float
    restart_gap: float
    speed_factor: float = 1.0

    def estimator(self, rover: DrivenRover) -> ChainSlipEstimator:
        """A fresh slip filter for ``rover`` (raises a DomainError for bad settings)."""
        return ChainSlipEstimator(rover.kinematics, SlipEstimatorParams(
            r_s=rover.r_s, tau=self.tau, v_min=self.v_min))


class SlipTracker:
    """The slip estimates of ``rover`` from its odometry and joint samples (module
    docstring).

    Parameters
    ----------
    rover : the rover estimated (any chain, the general Eq. 14-17).
    settings : the node's settings.
    limits : the plausibility bounds of the joint samples.
    joint_history : joint samples are kept this long [s]; the odometry waits for its
        joint samples at most this far ahead of them.
    """

    def __init__(self, rover: DrivenRover, settings: SlipTracking, limits: InputLimits,
                 joint_history: float) -> None:
        self.joints = JointHistory(horizon=joint_history)
        self._pending = OdometryWait(MAX_PENDING)
        self.rover = rover
        #: the odometry sample of the estimate just handed back (its stamp and attitude)
        self.last_odometry: OdomSample | None = None
        self.configure(settings, limits)

    @property
    def pending(self) -> int:
        """How many odometry samples wait for their joint samples."""
        return len(self._pending)

    def configure(self, settings: SlipTracking, limits: InputLimits) -> None:
        """New settings and bounds: a fresh filter, the next stamp a start; raises a
        DomainError, before anything changes, for settings the filter refuses."""
        estimator = settings.estimator(self.rover)
        self.settings, self.limits, self._estimator = settings, limits, estimator
        self._reader = ChainJointReader.of(self.rover, settings.sync_tolerance, limits)
        self._stamps = SampleClock(settings.restart_gap)

    def use_rover(self, rover: DrivenRover) -> None:
        """Estimate for ``rover`` from now on: a fresh filter, the samples forgotten."""
        self.rover = rover
        self._estimator = self.settings.estimator(rover)
        self._reader = ChainJointReader.of(rover, self.settings.sync_tolerance, self.limits)
        self.joints.clear()
        self._pending.clear()

    def add_odometry(self, sample: OdomSample) -> Iterator[SlipEstimate | Problem]:
        """Queue ``sample`` for its joint samples; what is estimated now (:meth:`ready`)."""
        self._pending.add(sample)
        return self.ready()

    def add_joints(self, names: Sequence[str], position: Sequence[float],
                   velocity: Sequence[float], effort: Sequence[float], stamp: float
                   ) -> Iterator[SlipEstimate | Problem]:
        """Merge one joint-state message, ``stamp`` [s]
        (:meth:`slipctl.core.inputs.joints.JointHistory.update`: a DomainError for a
        malformed one, at once); what is estimated now (:meth:`ready`)."""
        self.joints.update(names, position, velocity, effort, stamp)
        return self.ready()

    def ready(self) -> Iterator[SlipEstimate | Problem]:
        """The estimates of every waiting odometry sample whose joint samples are all
        in, oldest first, and the reasons for those that give none."""
        reader = self._reader
        for got in self._pending.ready(self.joints, reader.required, self.rover.name,
                                       self.rover.other_joints, reader.tolerance):
            if isinstance(got, Problem):
                yield _no_estimate(got)
            else:
                yield from self._estimate(got)

    def _estimate(self, odom: OdomSample) -> Iterator[SlipEstimate | Problem]:
        """The estimate at ``odom``, its joint samples all in (nothing for a repeated
        stamp or an update the filter does not take)."""
        reader, joints = self._reader, self.joints
        speeds = reader.wheel_speeds(joints, odom.stamp, self.settings.rate_window,
                                     self.settings.speed_factor)
        if isinstance(speeds, Problem):
            yield _no_estimate(speeds)
            return
        state = reader.state(joints, odom.stamp)
        if isinstance(state, Problem):
            yield _no_estimate(state)
            return
        step = self._stamps.advance(odom.stamp)
        if step.kind is StepKind.REPEAT:
            return
        if step.kind in (StepKind.BACK, StepKind.GAP):
            yield Problem(f"restart-{step.kind.value}", "odometry stamp "
                          + ("went back" if step.kind is StepKind.BACK else "paused")
                          + f" (now {odom.stamp:.6f} s): slip filter restarted")
        if step.restart:
            self._estimator.reset()
        try:
            estimate = self._estimator.update(
                R=odom.R, v_body=odom.v_body, omega_body=odom.w_body, q=state.q,
                omega_wheels=speeds, dt=step.dt, q_dot=state.q_dot)
        except DomainError as exc:     # KinematicsError: e.g. the rover on its side
            yield Problem("kinematics", f"no slip estimate: {exc}")
            return
        if estimate.updated:
            self.last_odometry = odom
            yield estimate


def _no_estimate(problem: Problem) -> Problem:
    """``problem`` said as the reason there is no slip estimate."""
    return Problem(problem.key, f"no slip estimate: {problem.text}", problem.level)
