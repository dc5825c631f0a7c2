"""The live slip estimate of one rover: odometry and joint samples in, estimates out.

What the ``slip_estimator`` node does between its subscriptions and its publishers, in
one object with no ROS in it (the node converts the messages and publishes what
:class:`SlipTracker` hands back):

1. every odometry sample waits until each joint the rover needs has a sample at or
   after its stamp (:class:`slipctl.core.inputs.chain_joints.OdometryWait`; position-only
   encoders: its stamp plus half ``rate_window``), or is given up with the reason once
   the odometry runs the joint history's horizon [s] ahead of it (a bound in time; the
   memory bound :data:`~slipctl.core.inputs.chain_joints.MAX_WAITING` samples): every
   sample dropped is said and counted (:attr:`SlipTracker.status`, a warning while
   any was dropped in the last :data:`~slipctl.core.control.slip_rules.DROP_WINDOW` s);
2. at a sample whose joint samples are in: the wheel speeds and the chain state at its
   stamp (:class:`~slipctl.core.inputs.chain_joints.ChainJointReader`: within the sync
   tolerance [s], position-only encoders differentiated over ``rate_window`` [s], scaled
   by ``speed_factor`` to rad/s);
3. the step since the previous odometry stamp (:class:`slipctl.core.inputs.timing.SampleClock`):
   a repeated stamp is skipped, a stamp that went back or a pause over
   ``restart_gap`` [s] restarts the slip filter (with a warning);
4. the filter and Eq. 3
   (:class:`slipctl.core.control.slip_estimation.ChainSlipEstimator`);
5. whether the odometry sees slip at all
   (:class:`slipctl.core.inputs.slip_blind.SlipBlindCheck` on the filtered travel and
   surface speeds, ``blind_window`` [s]): wheel odometry is said once, as a problem
   keyed ``slip-blind``, and :attr:`SlipTracker.blind` holds the figures;
6. the offline estimator's exclusions (:class:`slipctl.core.control.slip_rules.SlipRules`:
   standstill, turning in place, motion gaps): an excluded wheel is not ``kept``
   (:func:`trusted`: its slip NaN; ``valid`` stays the filter's standstill rule);
   :attr:`SlipTracker.status` is the trust record for /diagnostics.  A mecanum or
   omni wheel's slip is that of its driven speed ``v_lon + cot(gamma) v_lat``, as
   offline;
7. the clock offset between the motion and the encoders, given or estimated over a
   sliding window by the offline method
   (:class:`slipctl.core.control.live_offset.LiveClockOffset`): a changed offset
   restarts the filter and is said (information); until it is known no estimate is
   ``kept``; a fit that fails while it matters is said (a warning).

Every reason there is no estimate comes back as a
:class:`~slipctl.core.errors.Problem`, in order with the estimates.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from slipctl.core.control.live_offset import LiveClockOffset, OffsetState
from slipctl.core.control.slip_estimation import (
    ChainSlipEstimator,
    SlipEstimate,
    SlipEstimatorParams,
)
from slipctl.core.control.slip_rules import DROP_WINDOW, SlipRules, SlipStatus
from slipctl.core.errors import DomainError, Problem
from slipctl.core.inputs.chain_joints import (
    MAX_WAITING,
    ChainJointReader,
    ChainState,
    OdometryWait,
)
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.odometry import OdomSample
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.inputs.slip_blind import SlipBlindCheck, SlipBlindStatus, describe
from slipctl.core.inputs.timing import SampleClock, StepKind
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.terramechanics.slip import slip_ratio

#: Joint samples kept per joint, at most (a memory bound: the joint history's horizon
#: is the bound in time; 4096 are 4 s of a 1 kHz driver, 80 s at 49 Hz).
MAX_JOINT_SAMPLES = 4096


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
    clock_offset : the motion's clock minus the encoders' [s] (as ``bag slip``'s
        ``--clock-offset``): an odometry stamp ``t`` is paired with the joint samples
        at ``t - clock_offset``; the start of the estimate with ``offset_window``.
    offset_window : > 0: the offset is estimated over a sliding window this long [s]
        (:class:`slipctl.core.control.live_offset.LiveClockOffset`, the offline method;
        the estimates are trusted once it is known); 0: ``clock_offset`` is given.
    max_offset : the estimated offset's search range +- [s].
    max_rate : > 0: odometry samples are estimated at most this often [Hz] of their
        stamps (one taken, those within ``1 / max_rate`` [s] of it skipped before they
        wait; the motion intake still sees every pose): a fast motion-capture stream
        (169 Hz at 100 Hz: half the estimates) costs the node about a fifth less, by
        the stamps, not by the load;
        0: every sample.
    """

    tau: float
    v_min: float
    sync_tolerance: float
    rate_window: float
    restart_gap: float
    speed_factor: float = 1.0
    clock_offset: float = 0.0
    offset_window: float = 0.0
    max_offset: float = 1.0
    max_rate: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_rate) and self.max_rate >= 0.0):
            raise DomainError(f"max_rate {self.max_rate!r} Hz must be finite and >= 0")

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
    max_waiting : odometry samples that may wait at once (a memory bound, module
        docstring step 1).
    """

    _offset: LiveClockOffset
    _held = False
    #: odometry samples not estimated for ``max_rate`` (SlipTracking)
    skipped = 0

    def __init__(self, rover: DrivenRover, settings: SlipTracking, limits: InputLimits,
                 joint_history: float, max_waiting: int = MAX_WAITING) -> None:
        self.joints = JointHistory(horizon=joint_history, max_samples=MAX_JOINT_SAMPLES)
        self._pending = OdometryWait(max_waiting)
        self._newest = -math.inf          # the newest odometry stamp queued [s]
        self.rover = rover
        #: the odometry sample of the estimate just handed back (its stamp and attitude)
        self.last_odometry: OdomSample | None = None
        #: the joint values and rates of that estimate (the kinematics' full vectors)
        self.last_state: ChainState | None = None
        self.configure(settings, limits)

    @property
    def pending(self) -> int:
        """How many odometry samples wait for their joint samples."""
        return len(self._pending)

    def configure(self, settings: SlipTracking, limits: InputLimits) -> None:
        """New settings and bounds: a fresh filter, the next stamp a start (the clock
        offset found so far kept unless its settings changed); raises a DomainError,
        before anything changes, for settings the filter or the offset refuse."""
        estimator = settings.estimator(self.rover)
        old = getattr(self, "settings", None)
        offset = LiveClockOffset(settings.clock_offset, settings.offset_window,
                                 settings.max_offset)
        if old is not None and _offset_settings(old) == _offset_settings(settings):
            offset = self._offset
        self.settings, self.limits, self._estimator = settings, limits, estimator
        self._reader = ChainJointReader.of(self.rover, settings.sync_tolerance, limits)
        self._stamps = SampleClock(settings.restart_gap)
        self._blind = SlipBlindCheck(self.rover.kinematics.table.n_wheels)
        self._blind_said = False
        self._rules = _rules(self.rover, settings)
        self._roller_cot = _Rollers(self.rover)
        self._offset = offset
        self._min_step = 1.0 / settings.max_rate if settings.max_rate > 0.0 else 0.0
        self._taken: float | None = None          # the last odometry stamp queued [s]

    @property
    def status(self) -> SlipStatus:
        """The trust of the estimates so far (module docstring, steps 6-7)."""
        wait = self._pending
        return replace(self._rules.status, clock=self._offset.state,
                       dropped=tuple(wait.dropped.items()),
                       dropped_recent=wait.recent(self._newest, DROP_WINDOW))

    @property
    def clock_offset(self) -> OffsetState:
        """The clock offset in force and its source (module docstring, step 7)."""
        return self._offset.state

    @property
    def blind(self) -> SlipBlindStatus:
        """Whether the odometry follows the wheel speeds with no residual (module
        docstring, step 5)."""
        return self._blind.status

    def use_rover(self, rover: DrivenRover) -> None:
        """Estimate for ``rover`` from now on: a fresh filter, the samples forgotten."""
        self.rover = rover
        self._estimator = self.settings.estimator(rover)
        self._reader = ChainJointReader.of(rover, self.settings.sync_tolerance, self.limits)
        self._blind = SlipBlindCheck(rover.kinematics.table.n_wheels)
        self._blind_said = False
        self._rules = _rules(rover, self.settings)
        self._roller_cot = _Rollers(rover)
        self.joints.clear()
        self._pending.clear()

    def add_odometry(self, sample: OdomSample, held: bool = False
                     ) -> Iterator[SlipEstimate | Problem]:
        """Queue ``sample`` for its joint samples; what is estimated now (:meth:`ready`).
        ``held``: the pose stream it came from is mostly held lately
        (:attr:`slipctl.core.inputs.odometry.Intake.held`): the estimates judged from
        now until a sample that is not are not trusted (reason ``pose held``)."""
        self._held = held
        step, last = self._min_step, self._taken
        if step and last is not None and 0.0 <= sample.stamp - last < step:
            self.skipped += 1                     # max_rate: not estimated, not a drop
            return iter(())
        self._taken = sample.stamp
        off = self._offset.offset
        if off:
            sample = replace(sample, stamp=sample.stamp - off,
                             stamp_ns=sample.stamp_ns - round(off * 1e9))
        self._newest = sample.stamp
        dropped = self._pending.add(sample)
        if dropped is None:
            return self.ready()
        return itertools.chain((_no_estimate(dropped),), self.ready())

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
        joints = self.joints
        lead = 0.5 * self.settings.rate_window if reader.differentiated(joints) else 0.0
        for got in self._pending.ready(joints, reader.required, self.rover.name,
                                       self.rover.other_joints, reader.tolerance, lead):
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
        off_before = self._offset.offset
        step = self._stamps.advance(odom.stamp)
        if step.kind is StepKind.REPEAT:
            return
        if step.kind in (StepKind.BACK, StepKind.GAP):
            yield Problem(f"restart-{step.kind.value}", "odometry stamp "
                          + ("went back" if step.kind is StepKind.BACK else "paused")
                          + f" (now {odom.stamp:.6f} s): slip filter restarted")
        if step.restart:
            self._estimator.reset()
            self._rules.reset()
        try:
            estimate = self._estimator.update(
                R=odom.R, v_body=odom.v_body, omega_body=odom.w_body, q=state.q,
                omega_wheels=speeds, dt=step.dt, q_dot=state.q_dot)
        except DomainError as exc:     # KinematicsError: e.g. the rover on its side
            yield Problem("kinematics", f"no slip estimate: {exc}")
            return
        if estimate.updated:
            estimate = _rollers(estimate, self._roller_cot, self.rover.r_s,
                                self.settings.v_min)
            status = self._blind.update(estimate.v_lon, estimate.surface_speed, step.dt)
            if status.blind and not self._blind_said:
                self._blind_said = True
                yield Problem("slip-blind", describe(status.residual, "the odometry"))
            verdict = self._rules.judge(odom.stamp, odom.v_body, odom.w_body, estimate.slip,
                                        estimate.v_lon, estimate.surface_speed, status.blind,
                                        "clock offset unknown" if not self._offset.state.known
                                        else "pose held" if self._held else "")
            fit = self._offset.add(odom.stamp, estimate.v_lon, estimate.surface_speed,
                                   self.rover.r_s, self.settings.v_min)
            self.last_odometry, self.last_state = odom, state
            yield replace(estimate, kept=verdict.kept)
            if fit is not None:
                yield from self._offset_fitted(fit, off_before)

    def _offset_fitted(self, fit: OffsetState, before: float) -> Iterator[Problem]:
        """After a fit of the clock offset: a changed offset restarts the filter (its
        samples were paired at the old one) and is said; a failure that matters too."""
        if fit.offset != before:
            self._estimator.reset()
            self._rules.reset()
            self._stamps = SampleClock(self.settings.restart_gap)
            yield Problem("clock-offset", f"clock offset {fit.offset:+.4f} s (motion minus "
                          f"encoders; was {before:+.4f} s), estimated over the last "
                          f"{self.settings.offset_window:g} s, correlation "
                          f"{fit.correlation:.3f}: slip filter restarted", "info")
        elif not fit.known:
            yield Problem("clock-offset", f"clock offset not found over the last "
                          f"{self.settings.offset_window:g} s: {fit.why}; the slip is not "
                          "trusted until it is (give clock_offset with "
                          "clock_offset_window 0 if it is known)")


def trusted(estimate: SlipEstimate) -> np.ndarray:
    """``estimate``'s slip [-] where the offline rules keep it (``kept``; not judged:
    ``valid``), NaN where they exclude it: what ``~/slip_trusted`` publishes (the
    controller's ``~/slip`` stays finite: the mux needs a value at standstill too)."""
    kept = estimate.valid if estimate.kept is None else estimate.kept
    return np.where(kept, estimate.slip, np.nan)


class _Rollers:
    """Each wheel's ``cot(gamma)`` of ``rover`` (:attr:`DrivenRover.roller_cot`), made
    into arrays once per rover, not once per estimate."""

    def __init__(self, rover: DrivenRover) -> None:
        self.cot = np.asarray(rover.roller_cot, float)
        self.any = bool(self.cot.size) and bool(np.any(self.cot))
        self.on = self.cot != 0.0


def _rollers(estimate: SlipEstimate, rollers: _Rollers, r_s: float, v_min: float
             ) -> SlipEstimate:
    """``estimate`` of a rover with mecanum or omni wheels (``rollers``): each such wheel
    driven by ``v_lon + cot(gamma) v_lat`` (the offline rule,
    :func:`~slipctl.core.offline.wheel_slip.wheel_travel`), its slip Eq. 3 of that, where
    that speed or ``r_s omega`` reaches ``v_min`` [m/s] (else the filter's standstill
    answer); standard wheels as they are.  ``r_s`` [m]: the shearing radius."""
    if not rollers.any:
        return estimate
    v = estimate.v_lon + rollers.cot * estimate.v_lat
    u = estimate.surface_speed
    s = slip_ratio(v, u / r_s, r_s, v_min)
    moving = (np.maximum(np.abs(v), np.abs(u)) >= v_min) & rollers.on
    return replace(estimate, v_lon=np.where(rollers.on, v, estimate.v_lon),
                   slip=np.where(moving, s, estimate.slip))


def _rules(rover: DrivenRover, settings: SlipTracking) -> SlipRules:
    """The exclusions of ``rover``'s estimates: the half track from the wheels' y."""
    half = max((abs(y) for y in rover.lateral), default=0.0)
    return SlipRules(rover.kinematics.table.n_wheels, half, max(settings.v_min, 0.02))


def _offset_settings(s: SlipTracking) -> tuple[float, float, float]:
    """The settings of the clock offset in ``s``."""
    return s.clock_offset, s.offset_window, s.max_offset


def _no_estimate(problem: Problem) -> Problem:
    """``problem`` said as the reason there is no slip estimate."""
    return Problem(problem.key, f"no slip estimate: {problem.text}", problem.level)
