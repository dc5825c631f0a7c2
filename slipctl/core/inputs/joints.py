"""Joint states merged by name, with per-joint stamps and a short history.

Real drivers split ``sensor_msgs/JointState`` (wheels in one message, steering in
another), order joints as they like, add joints the controller does not know and
may leave ``velocity`` empty or NaN for joints without a rate sensor.
:class:`JointHistory` folds every message in by name and answers "the value of
these joints at (nearest to) this stamp", so the nodes need neither one message
with every joint nor a fixed order, and can pair encoders with odometry stamped
tens of milliseconds earlier.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from itertools import repeat

from slipctl.core.errors import DomainError

#: Fields of a joint sample.
FIELDS = ("position", "velocity", "effort")
_NAN = float("nan")


class JointStateError(DomainError):
    """A joint-state message is malformed (duplicate names, arrays of the wrong length)."""


@dataclass(frozen=True)
class JointPick:
    """Values of named joints (in the asked order) at one lookup.

    Attributes
    ----------
    values : one float per joint (NaN where not available) [rad, rad/s or N*m]
    stamps : the stamp of each joint's sample [s] (NaN where missing)
    missing : names with no sample (or none within the tolerance)
    """

    values: tuple[float, ...]
    stamps: tuple[float, ...]
    missing: tuple[str, ...]

    @property
    def complete(self) -> bool:
        """Every joint has a finite value."""
        return not self.missing and all(map(math.isfinite, self.values))

    def unavailable(self, names: Sequence[str]) -> tuple[str, ...]:
        """Names (of ``names``, the asked order) whose value is missing or not finite."""
        return tuple(n for n, v in zip(names, self.values, strict=True) if not math.isfinite(v))


class JointHistory:
    """Latest samples per joint name, kept for ``horizon`` seconds.

    Parameters
    ----------
    horizon : float
        Samples older than the newest stamp minus this [s] are dropped.
    max_samples : int
        At most this many samples are kept per joint.
    """

    def __init__(self, horizon: float = 0.5, max_samples: int = 256) -> None:
        if not (math.isfinite(horizon) and horizon > 0.0):
            raise ValueError(f"horizon = {horizon!r} must be finite and > 0")
        self.horizon = float(horizon)
        self.max_samples = int(max_samples)
        self._histories: dict[str, deque[tuple[float, float, float, float]]] = {}
        self._key: tuple[str, ...] | None = None
        self._slots: list[deque[tuple[float, float, float, float]]] | None = None
        self._names: frozenset[str] | None = None      # frozenset(self._histories), kept
        self._velocity_at: dict[str, float] = {}    # the newest stamp with a finite velocity

    def clear(self) -> None:
        """Forget every sample."""
        self._histories.clear()
        self._velocity_at.clear()
        self._slots = None
        self._names = None

    @staticmethod
    def _check_names(names: Sequence[str]) -> tuple[str, ...]:
        key = tuple(names)
        if len(set(key)) != len(key):
            dup = sorted({n for n in key if key.count(n) > 1})
            raise JointStateError(f"joint_states names repeat {dup!r}: {list(key)!r}")
        return key

    def update(self, names: Sequence[str], position: Sequence[float],
               velocity: Sequence[float], effort: Sequence[float], stamp: float) -> None:
        """Fold one message in: joint ``names`` with their arrays (each empty or one
        value per name; NaN entries are kept as "not available") at ``stamp`` [s].

        Raises :class:`JointStateError` for repeated names, an array of another
        length than ``names`` or a non-finite stamp; nothing is stored then.
        """
        key = names if isinstance(names, tuple) and names == self._key else None
        if key is None:
            key = self._check_names(names)
            self._key, self._slots = key, None
        n = len(key)
        arrays = []
        for fld, arr in zip(FIELDS, (position, velocity, effort), strict=True):
            if len(arr) not in (0, n):
                raise JointStateError(f"joint_states.{fld} has {len(arr)} values for {n} "
                                      f"names {list(key)!r}")
            arrays.append(arr if len(arr) else repeat(_NAN, n))
        if not math.isfinite(stamp):
            raise JointStateError(f"joint_states stamp {stamp!r} is not finite")
        slots = self._slots
        if slots is None:               # the histories of these names, in their order
            slots = self._slots = [self._histories.setdefault(name, deque(maxlen=self.max_samples))
                                   for name in key]
            self._names = None
        cut = stamp - self.horizon
        vel_at = self._velocity_at
        for name, h, p, v, e in zip(key, slots, *arrays, strict=False):
            if h:
                last = h[-1][0]
                if stamp < last:
                    h.clear()                   # the source restarted: old samples are void
                    vel_at.pop(name, None)
                elif stamp == last:
                    h.pop()                     # a repeat replaces the sample
            fv = float(v)
            if fv - fv == 0.0:                  # finite (NaN and inf give NaN)
                vel_at[name] = stamp
            h.append((stamp, float(p), fv, float(e)))
            while h[0][0] < cut:
                h.popleft()

    @property
    def names(self) -> frozenset[str]:
        """Every joint name a sample was received for."""
        if self._names is None:
            self._names = frozenset(self._histories)
        return self._names

    def newest(self, names: Sequence[str]) -> float | None:
        """The oldest of the newest stamps [s] of ``names`` (None if one has no sample)."""
        out = math.inf
        for n in names:
            h = self._histories.get(n)
            if not h:
                return None
            out = min(out, h[-1][0])
        return out

    def has(self, name: str) -> bool:
        """Whether joint ``name`` has a sample kept."""
        return bool(self._histories.get(name))

    def sends(self, name: str, field: str) -> bool:
        """Whether any kept sample of joint ``name`` has a finite ``field`` (a driver
        that sends it; the offline tools' rule: a field NaN throughout is not sent)."""
        h = self._histories.get(name)
        if not h:
            return False
        if field == "velocity":                 # kept by update: no scan per estimate
            at = self._velocity_at.get(name)
            return at is not None and at >= h[0][0]
        k = FIELDS.index(field) + 1
        return any(math.isfinite(e[k]) for e in reversed(h))

    def pick(self, names: Sequence[str], field: str, at: float | None = None,
             tolerance: float = math.inf) -> JointPick:
        """``field`` of ``names`` from the latest samples (``at`` None) or from the sample
        nearest ``at`` [s] within ``tolerance`` [s]."""
        return self.picks(names, (field,), at, tolerance)[0]

    def picks(self, names: Sequence[str], fields: Sequence[str], at: float | None = None,
              tolerance: float = math.inf) -> tuple[JointPick, ...]:
        """:meth:`pick` of each of ``fields``, from the same samples (each looked up
        once)."""
        ks = [FIELDS.index(f) + 1 for f in fields]
        samples = []
        stamps: list[float] = []
        missing: list[str] = []
        for n in names:
            h = self._histories.get(n)
            s = None
            if h:
                s = h[-1] if at is None else _nearest(h, at, tolerance)
            if s is None:
                missing.append(n)
                stamps.append(_NAN)
            else:
                stamps.append(s[0])
            samples.append(s)
        got_stamps, got_missing = tuple(stamps), tuple(missing)
        return tuple(JointPick(tuple(_NAN if s is None else s[k] for s in samples),
                               got_stamps, got_missing) for k in ks)


    def slope(self, names: Sequence[str], at: float, half_window: float) -> JointPick:
        """The rate [unit/s] of each joint's *position* at ``at`` [s]: the slope of the
        least-squares line through its finite positions within ``+- half_window`` [s]
        (for encoders that give positions only: an empty or NaN velocity, as a
        ros2_control joint without a velocity interface gives).  NaN (and missing)
        unless the window holds samples on both sides of ``at`` (a one-sided slope
        lags the speed)."""
        values: list[float] = []
        stamps: list[float] = []
        missing: list[str] = []
        for n in names:
            pts: list[tuple[float, float]] = []
            for e in reversed(self._histories.get(n) or ()):
                if e[0] < at - half_window:
                    break                       # older samples are further away
                if e[0] <= at + half_window and math.isfinite(e[1]):
                    pts.append((e[0], e[1]))
            rate = _slope(pts) if pts and pts[0][0] > at > pts[-1][0] else None
            if rate is None:
                missing.append(n)
                values.append(_NAN)
                stamps.append(_NAN)
            else:
                values.append(rate)
                stamps.append(at)
        return JointPick(tuple(values), tuple(stamps), tuple(missing))


def _slope(pts: list[tuple[float, float]]) -> float | None:
    """Least-squares slope of (t, y) points, None without two distinct times."""
    if len(pts) < 2:
        return None
    tm = sum(t for t, _ in pts) / len(pts)
    ym = sum(y for _, y in pts) / len(pts)
    stt = sum((t - tm) ** 2 for t, _ in pts)
    if stt <= 1e-18:
        return None
    return sum((t - tm) * (y - ym) for t, y in pts) / stt


def _nearest(h: deque[tuple[float, float, float, float]], at: float, tolerance: float
             ) -> tuple[float, float, float, float] | None:
    """The sample of the time-ordered history ``h`` nearest ``at`` [s], if within
    ``tolerance`` [s]; searched from the newest back (the usual answer is near it)."""
    best, gap = None, math.inf
    for e in reversed(h):
        d = abs(e[0] - at)
        if d < gap:
            best, gap = e, d
        elif e[0] < at:
            break                         # older samples only get further away
    return best if gap <= tolerance else None


def joint_mismatch(required: Sequence[str], received: Iterable[str],
                   known: Iterable[str] = ()) -> str:
    """What is wrong with the joints a driver sends for a rover, or ``""``.

    ``required``: the rover's joints the controller reads; ``received``: the joint
    names of the driver's joint states; ``known``: the rover's other joints (fixed,
    held), which may come too.  The text names the missing joints and the unexpected
    ones (neither required nor known), sorted, so a user sees at once a driver of
    another rover or a renamed joint.
    """
    got = set(received)
    missing = [n for n in required if n not in got]
    if not missing:
        return ""
    expected = set(required) | set(known)
    unexpected = sorted(got - expected)
    text = f"missing joints {missing!r}"
    if unexpected:
        text += f", unexpected joints {unexpected!r}"
    return text
