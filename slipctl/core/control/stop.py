"""When the wheels must stop: the one rule of docs/safety.md, as pure functions.

:func:`stop_reasons` is the one place that decides whether the wheel command law may
run now: an e-stop, a commanded standstill (:func:`asks_standstill`), a ROS clock
that stepped back (:class:`ClockStepWatch`), an input the law needs gone stale
(:func:`staleness`, the clock rules), or a simulated clock fallen behind the
driver's stamps.  The wheel command mux gathers these facts from its clocks and
topics and calls it at every targets message, every ``/cmd_vel`` and every
watchdog tick; it stops the wheels when the answer is not empty: zeros at once, no
ramp, except for a commanded standstill alone (:func:`decelerates`), which winds the
wheels down within a deceleration limit (:class:`Deceleration`), as ros2_control's
diff_drive_controller limits a zero command too.  Nothing here reads a clock: ages
and times come in as seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipctl.core.validation import check_range

#: A step back of the ROS clock up to this [s] is jitter, not a jump.
CLOCK_JITTER = 1e-3
#: A simulated clock that has not moved for this long [s] of steady time stands (a
#: paused simulator that still publishes): a commanded standstill's wind-down then
#: counts the steady clock (:class:`Deceleration`).  A lockstep simulator slower than
#: this a period (under 0.04 of real time at 100 Hz) is taken for a standing one.
CLOCK_STANDS = 0.25


def asks_standstill(v_d: float, yaw_rate: float) -> bool:
    """Whether a body command (``v_d`` [m/s], ``yaw_rate`` [rad/s]) asks the rover to
    stand: both exactly zero (a stopped teleop, Nav2's stop, the path follower's end of
    path).  A turn on the spot (``v_d = 0``, ``yaw_rate != 0``) is not a stop."""
    return v_d == 0.0 and yaw_rate == 0.0


@dataclass(frozen=True)
class Arrival:
    """How long ago an input last arrived: ``steady`` [s] on the steady clock and
    ``ros`` [s] on the ROS clock; both None before the first message."""

    steady: float | None
    ros: float | None


def staleness(arrival: Arrival, timeout: float, *, sim_time: bool,
              clock_gone: Callable[[], bool] | None = None) -> str:
    """Why an input is stale after ``timeout`` [s] (empty string: it is fresh).

    On a real rover (``sim_time`` false) the steady clock judges.  Under simulated time
    the simulated clock judges (a lockstep simulator pauses clock and sensors
    together), and the steady clock only once ``clock_gone()`` says the simulator is
    gone (asked only then: it may be costly).  A non-finite age, or a negative one
    beyond :data:`CLOCK_JITTER` (the clock stepped back past the arrival, so its
    freshness is unknown), is stale.
    """
    check_range("input_timeout", timeout, 0.0, None, lo_open=True)
    steady, ros = arrival.steady, arrival.ros
    if steady is None or ros is None:
        return "never received"
    age = ros if sim_time else steady
    if not math.isfinite(age):
        return f"of unknown age ({age!r} s)"
    if age < -CLOCK_JITTER:
        return f"from {-age:.2f} s in the future of the clock (it stepped back)"
    if not sim_time:
        return f"not received for {steady:.2f} s" if steady > timeout else ""
    if ros > timeout:
        return f"{ros:.2f} s old on the simulated clock"
    if steady > timeout and clock_gone is not None and clock_gone():
        return f"not received for {steady:.2f} s (the simulator's /clock is gone)"
    return ""


class ClockStepWatch:
    """Latches a step back of the ROS clock (a looping bag, a restarted simulator)
    until the clock moves forward again; :meth:`update` with each reading [s]."""

    def __init__(self, now: float) -> None:
        self._last = float(now)
        self.fault = ""

    def update(self, now: float) -> str:
        """The fault while latched (empty string: the clock is healthy)."""
        if now < self._last - CLOCK_JITTER:
            self.fault = f"ROS clock jumped back from {self._last:.3f} s to {now:.3f} s"
        elif now > self._last:
            self.fault = ""
        self._last = float(now)
        return self.fault


@dataclass(frozen=True)
class StopInputs:
    """What the stop rule looks at, gathered by the mux at one instant.

    Attributes
    ----------
    timeout : float
        ``input_timeout`` [s].
    estop : bool
        The e-stop is engaged.
    standstill : bool
        The latest body command asks the rover to stand (:func:`asks_standstill`).
    clock_fault : str
        A latched step back of the ROS clock (:class:`ClockStepWatch`), or empty.
    stale : mapping of str to str
        For each input the law needs now, why it is stale (:func:`staleness`; empty
        when fresh).
    no_targets : str
        Why the inverse kinematics sent no targets (empty: it did, or none is judged).
    lead : float or None
        How far [s] the driver's latest stamp runs ahead of the simulated clock (None:
        not judged, i.e. not under simulated time or no stamp yet).
    """

    timeout: float
    estop: bool = False
    standstill: bool = False
    clock_fault: str = ""
    stale: Mapping[str, str] = field(default_factory=dict)
    no_targets: str = ""
    lead: float | None = None


def stop_reasons(s: StopInputs) -> tuple[str, ...]:
    """Why the wheels must stop now, one phrase per reason (empty: the law may run)."""
    out = []
    if s.estop:
        out.append("e-stop")
    if s.standstill:
        out.append(STANDSTILL)
    if s.clock_fault:
        out.append(s.clock_fault)
    for name, why in s.stale.items():
        if why:
            out.append(f"no {name} yet" if why == "never received" else f"{name} {why}")
    if s.no_targets:
        out.append(s.no_targets)
    if s.lead is not None and (not math.isfinite(s.lead) or s.lead > s.timeout):
        out.append(f"the simulated clock stopped: it is {s.lead:.2f} s behind the "
                   "driver's stamps")
    return tuple(out)


#: The stop reason of a standstill ``/cmd_vel`` (:func:`asks_standstill`).
STANDSTILL = "/cmd_vel asks for a standstill"
#: The reasons that are commands, not faults (logged as information, not warnings).
COMMANDED = ("e-stop", STANDSTILL)


def decelerates(reasons: tuple[str, ...]) -> bool:
    """Whether the stop for ``reasons`` (:func:`stop_reasons`) winds the wheels down
    (:class:`Deceleration`) instead of zeros at once: only a commanded standstill
    alone.  An e-stop, a stale input, a clock fault, no targets, a deactivation or any
    of them beside the standstill: zeros at once."""
    return reasons == (STANDSTILL,)


class Deceleration:
    """A commanded standstill's wind-down of the wheel command ``omega0`` [rad/s].

    The command is scaled down linearly, its fastest wheel at ``rate`` [rad/s^2]
    (every wheel keeps its ratio to the others, so the rover stops along the path it
    was on), to zeros after :attr:`duration` = ``max|omega0| / rate`` [s] of elapsed
    time.  Elapsed time is counted twice, and the further count rules:

    * by the targets' stamps (:meth:`step`, the lockstep answer of each period);
    * by the watchdog's ticks (:meth:`tick`): on a real rover the steady clock's
      advance; under ``use_sim_time`` the simulated clock's advance, and once that has
      stood still for :data:`CLOCK_STANDS` of steady time (a paused simulator that
      still publishes), the whole steady time it has stood.

    So the wheels reach zero within ``max(duration, CLOCK_STANDS)`` plus one watchdog
    period of steady time when no targets come or their stamps stand still (on a real
    rover within ``duration`` plus one period), and a lockstep run whose periods take
    less than :data:`CLOCK_STANDS` of wall time ramps by the simulated clock alone:
    the same on a loaded machine.
    """

    def __init__(self, omega0: ArrayLike, rate: float) -> None:
        check_range("stop_deceleration", rate, 0.0, None, lo_open=True)
        self._omega0: NDArray[np.float64] = np.array(omega0, dtype=float)
        peak = float(np.max(np.abs(self._omega0), initial=0.0))
        #: time [s] from ``omega0`` to zeros
        self.duration = peak / float(rate)
        self._by_stamps = self._by_ticks = 0.0
        self._last_tick: tuple[float, float | None] | None = None
        self._stands_since = 0.0         # steady time [s] the simulated clock last moved
        self._stood = 0.0                # steady time [s] of its standing counted

    def step(self, dt: float) -> None:
        """``dt`` [s] more by the targets' stamps (a non-positive one counts nothing)."""
        if math.isfinite(dt) and dt > 0.0:
            self._by_stamps += dt

    def tick(self, steady: float, clock: float | None) -> None:
        """A watchdog tick at ``steady`` [s] of the steady clock and ``clock`` [s] of the
        simulated clock (None: a real rover); the first only sets the origin."""
        if self._last_tick is None:
            self._stands_since = float(steady)
        else:
            steady0, clock0 = self._last_tick
            if clock is None or clock0 is None:
                self._by_ticks += max(steady - steady0, 0.0)
            elif clock > clock0:
                self._by_ticks += clock - clock0
                self._stands_since, self._stood = float(steady), 0.0
            elif steady - self._stands_since >= CLOCK_STANDS:
                stood = steady - self._stands_since
                self._by_ticks += stood - self._stood
                self._stood = stood
        self._last_tick = (float(steady), clock)

    @property
    def elapsed(self) -> float:
        """Time [s] since the wind-down began: the further of the two counts."""
        return max(self._by_stamps, self._by_ticks)

    @property
    def done(self) -> bool:
        """The command is zeros (within 1 ns: sums of stamp steps round)."""
        return self.elapsed >= self.duration - 1e-9

    def command(self) -> NDArray[np.float64]:
        """The wheel command [rad/s] now."""
        if self.done:
            return np.zeros_like(self._omega0)
        return self._omega0 * (1.0 - self.elapsed / self.duration)
