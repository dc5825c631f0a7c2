"""The simulated driver's command rules (sim_bridge.lockstep), without rclpy or pybullet."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bridge.lockstep import (
    CommandHold,
    DriverCommands,
    LockstepAnswer,
    Offer,
    Pacer,
    PeriodWait,
    wait_for_answer,
)
from slipctl.core.errors import DomainError

WATCHDOG = -1


def test_the_answer_is_the_periods_tag_an_untagged_command_or_a_refused_one() -> None:
    a = LockstepAnswer(WATCHDOG)
    a.open(100)
    assert a.offer(90) is Offer.LATE and not a.answered and a.late == 1
    assert a.offer(WATCHDOG) is Offer.APPLY and not a.answered
    assert a.offer(100) is Offer.ANSWER and a.answered
    a.open(110)
    assert a.offer(None) is Offer.ANSWER and a.answered     # a foreign controller
    a.open(120)
    a.refused()
    assert a.answered


def test_the_wait_ends_on_the_answer_or_after_draining_at_the_deadline() -> None:
    t = [0.0]
    spins: list[float] = []

    def spin(timeout: float) -> None:
        spins.append(timeout)
        t[0] += timeout

    assert not wait_for_answer(lambda: False, spin, 1.0, clock=lambda: t[0], drain=3)
    assert spins == [1.0, 0.0, 0.0, 0.0]            # one wait, then three drains
    # the answer arrives during the wait: one spin
    arrives = iter([False, True])
    spins.clear()
    assert wait_for_answer(lambda: next(arrives), spin, 1.0, clock=lambda: t[0])
    assert spins == [1.0]
    # the answer was queued at the deadline: the first drain takes it, no timeout
    queued = iter([False, False, True])
    spins.clear()
    assert wait_for_answer(lambda: next(queued), spin, 1.0, clock=lambda: t[0])
    assert spins == [1.0, 0.0]


def test_a_held_command_times_out_on_the_simulated_clock() -> None:
    h = CommandHold(2, 0.5)
    assert h.at(0.0)[0].tolist() == [0.0, 0.0]      # nothing yet: zeros, no news
    h.take([1.0, 2.0], 1.0)
    assert h.at(1.5)[0].tolist() == [1.0, 2.0]      # 0.5 s old: still held
    omega, why = h.at(1.51)
    assert omega.tolist() == [0.0, 0.0] and "0.510 s old" in why
    assert h.at(1.6)[1] == ""                       # said once
    with pytest.raises(ValueError, match="command timeout"):
        CommandHold(2, 0.0)


def decode(msg: object) -> tuple[int | None, list[float]]:
    if not isinstance(msg, tuple):
        raise DomainError(f"truncated command {msg!r}")
    return msg


def test_driver_commands_validate_saturate_and_report() -> None:
    d = DriverCommands(2, 1, omega_max=3.0, steering_limit=0.5, command_timeout=0.5,
                       watchdog_tag=WATCHDOG, decode=decode, clock=lambda: 0.0)
    d.answer.open(10)
    assert d.wheels((10, [5.0, -1.0])) is None and d.answer.answered
    wheels, steer, why = d.changes(0.0)
    assert wheels is not None and wheels.tolist() == [3.0, -1.0]   # saturated to 3 rad/s
    assert steer is None and why == ""
    assert d.changes(0.01)[0] is None                # unchanged: not handed again
    assert d.steer((None, [0.9])) is None and d.steering.tolist() == [0.5]
    p = d.wheels((10, [math.nan, 0.0]))
    assert p is not None and p.key == "refused-wheel" and d.rejected == 1
    p = d.wheels(b"xx")
    assert p is not None and "truncated" in p.text and d.rejected == 2
    late = d.wheels((3, [0.0, 0.0]))
    assert late is not None and late.key == "late" and d.answer.late == 1
    assert d.hold.count == 1
    assert np.array_equal(d.applied, [3.0, -1.0])


def test_the_pacer_resynchronises_when_behind() -> None:
    p = Pacer()
    assert p.next(0.01, 5.0) == (5.01, False)
    assert p.next(0.01, 5.005) == pytest.approx((5.02, False))
    deadline, behind = p.next(0.01, 6.0)             # a second behind: start again
    assert behind and deadline == pytest.approx(6.01)


class _WallClock:
    """A wall clock [s] that a spin advances by its timeout."""

    def __init__(self) -> None:
        self.now = 0.0
        self.spins: list[float] = []

    def spin(self, timeout: float) -> None:
        self.spins.append(timeout)
        self.now += timeout


def test_the_period_wait_counts_lockstep_timeouts_and_says_them() -> None:
    wall = _WallClock()
    answer = LockstepAnswer(WATCHDOG)
    wait = PeriodWait(answer, "LOCKSTEP", 0.5, 1.0, clock=lambda: wall.now)
    assert wait.mode == "lockstep"                        # any case
    answer.open(100)
    problem = wait.wait(0.01, wall.spin, 2.0)
    assert problem is not None and problem.key == "lockstep-timeout"
    assert "within 0.5 s (wall) at sim time 2.000 s" in problem.text
    assert wait.timeouts == 1 and wall.spins[0] == 0.5    # then the drain spins
    answer.open(110)
    answer.offer(110)                                     # answered before the wait
    assert wait.wait(0.01, wall.spin, 2.01) is None and wait.timeouts == 1


def test_the_period_wait_paces_realtime_at_the_rate_factor() -> None:
    wall = _WallClock()
    wait = PeriodWait(LockstepAnswer(WATCHDOG), "realtime", 0.5, 2.0, clock=lambda: wall.now)
    # a 0.01 s period at twice real time: 0.005 s of wall time per period
    assert wait.wait(0.01, wall.spin, 0.0) is None
    assert wall.now == pytest.approx(0.005)
    assert wait.wait(0.01, wall.spin, 0.01) is None
    assert wall.now == pytest.approx(0.010)
    wall.now += 1.0                                       # the process stalled a second
    problem = wait.wait(0.01, wall.spin, 0.02)
    assert problem is not None and problem.key == "realtime"
    assert wall.now == pytest.approx(1.015)               # resynchronised from the stall
    wait.configure("realtime", 0.5, 4.0)                  # a new factor: pacing restarts
    start = wall.now
    assert wait.wait(0.01, wall.spin, 0.03) is None
    assert wall.now - start == pytest.approx(0.0025)
