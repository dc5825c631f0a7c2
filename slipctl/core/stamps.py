"""Stamps: the one conversion between a ROS time ``(sec, nanosec)`` and nanoseconds.

``builtin_interfaces/Time`` is a pair of integers, ``sec`` [s] and ``nanosec`` [ns] in
``[0, 1e9)``.  Every stamp of the project goes through these functions, so stamps of
different messages compare exactly and a rounding carry advances the second.
"""

from __future__ import annotations

import math

#: Nanoseconds in a second.
NS_PER_S = 1_000_000_000


class StampError(ValueError):
    """A value is not a time: non-finite, or out of the ``(sec, nanosec)`` ranges."""


def to_ns(sec: int, nanosec: int) -> int:
    """The stamp ``(sec [s], nanosec [ns])`` in integer nanoseconds [ns]."""
    return int(sec) * NS_PER_S + int(nanosec)


def from_ns(ns: int) -> tuple[int, int]:
    """``(sec [s], nanosec [ns])`` of ``ns`` [ns], ``nanosec`` in ``[0, 1e9)``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return sec, nanosec


def seconds(ns: int) -> float:
    """``ns`` [ns] in seconds [s]: ``ns * 1e-9``, the one float form of a stamp."""
    return ns * 1e-9


def ns_from_seconds(t: float) -> int:
    """The nearest integer nanosecond [ns] to ``t`` [s]; raises StampError if not finite."""
    if not math.isfinite(t):
        raise StampError(f"time {t!r} s is not finite")
    return round(t * NS_PER_S)


def from_seconds(t: float) -> tuple[int, int]:
    """``(sec [s], nanosec [ns])`` nearest to ``t`` [s]: a rounding that carries into the
    next second advances ``sec`` (``1.9999999999 s`` is ``(2, 0)``, not ``(1, 0)``)."""
    return from_ns(ns_from_seconds(t))
