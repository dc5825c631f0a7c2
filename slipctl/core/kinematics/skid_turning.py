"""A skid-steer's effective track as a function of the path curvature.

A rover without steering joints turns by a left-right difference of wheel speeds.
The rigid-body Eq. 14 (``v_i = v - yaw_rate * y_i`` on flat ground) says the
difference ``Delta = yaw_rate * track`` turns it at ``yaw_rate``; a skid-steer's wheels
scrub sideways, so it turns at ``Delta / B_eff`` with an *effective track*
``B_eff > track``.  On soft soil ``B_eff`` is not one number: it grows with the path
curvature ``kappa = |yaw_rate / v|`` [1/m] (measured on the simulated skid4 in closed
loop at 0.1 m/s from 1.55 m at 0.37 1/m to 5.9 m at 0.94 1/m; at one curvature it does
not change with the speed: docs/rovers.md "Skid-steer turning").

:class:`TurningTracks` is that function, a table of ``(kappa, B_eff)`` pairs plus an
optional value for turning in place, read from a rover file's
``effective_track_by_curvature`` (docs/rovers.md).  Between entries it interpolates
linearly in the *turn share* ``sigma = kappa / (kappa0 + kappa)`` (``kappa0`` = 1
1/m): 0 driving straight, 1 turning in place, so the in-place value joins the table
as its last point; outside the table it holds the end value.  Every tool takes the
same function: the inverse kinematics scales the commanded yaw rate by
``B_eff(kappa) / track`` (:meth:`slipctl.core.rover.driven.DrivenRover.yaw_gain_at`),
the bag tools scale the wheels' lateral offsets by it at each sample's measured
curvature (docs/bags.md "Skid-steer"), and ``slipctl rover calibrate`` fits it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipctl.core.errors import DomainError

FloatArray = NDArray[np.float64]

#: The key of the in-place value in a rover file's table.
IN_PLACE = "in_place"
#: Below this forward speed [m/s] a command turns in place.
STANDSTILL = 1e-3
#: The curvature scale of the turn share [1/m].
KAPPA0 = 1.0
#: Largest effective track accepted [m].
MAX_TRACK = 100.0


class TurningTableError(DomainError):
    """An effective-track table is malformed; the message names the entry."""


def turn_share(kappa: float | FloatArray) -> float | FloatArray:
    """``kappa / (KAPPA0 + kappa)`` of a curvature magnitude ``kappa`` [1/m] (inf: 1)."""
    k = np.abs(np.asarray(kappa, dtype=float))
    with np.errstate(invalid="ignore"):
        s = np.where(np.isinf(k), 1.0, k / (KAPPA0 + np.where(np.isinf(k), 0.0, k)))
    return float(s) if np.ndim(s) == 0 else s


def curvature_of(v: float | FloatArray, yaw_rate: float | FloatArray
                 ) -> float | FloatArray:
    """The curvature magnitude ``|yaw_rate / v|`` [1/m] of a twist (``v`` [m/s],
    ``yaw_rate`` [rad/s]); inf where ``|v|`` is below :data:`STANDSTILL`."""
    v_a, w_a = np.abs(np.asarray(v, float)), np.abs(np.asarray(yaw_rate, float))
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(v_a < STANDSTILL, math.inf, w_a / np.where(v_a < STANDSTILL, 1.0, v_a))
    return float(k) if np.ndim(k) == 0 else k


@dataclass(frozen=True)
class TurningTracks:
    """The effective track [m] of a skid-steer by path curvature (module docstring).

    Attributes
    ----------
    curvatures : path curvatures |yaw_rate / v| [1/m], strictly increasing, > 0.
    tracks : the effective track at each [m], in (0, 100).
    in_place : the effective track turning in place [m] (None: the last entry's).
    """

    curvatures: tuple[float, ...]
    tracks: tuple[float, ...]
    in_place: float | None = None

    def __post_init__(self) -> None:
        if len(self.curvatures) != len(self.tracks):
            raise TurningTableError(f"{len(self.curvatures)} curvatures for "
                                    f"{len(self.tracks)} effective tracks")
        if not self.curvatures and self.in_place is None:
            raise TurningTableError("an effective-track table needs at least one entry")
        for k in self.curvatures:
            if not _number(k) or not 0.0 < k < math.inf:
                raise TurningTableError(f"curvature {k!r} must be a finite number > 0 "
                                        "[1/m] (turning in place: the key 'in_place')")
        if any(b <= a for a, b in itertools.pairwise(self.curvatures)):
            raise TurningTableError(f"curvatures {list(self.curvatures)} must be strictly "
                                    "increasing")
        labels: tuple[object, ...] = (*self.curvatures, IN_PLACE)
        for label, b in zip(labels, (*self.tracks, self.in_place), strict=True):
            if b is None:
                continue
            if not _number(b) or not 0.0 < b < MAX_TRACK:
                raise TurningTableError(f"effective track {b!r} at curvature {label} must be "
                                        f"in (0, {MAX_TRACK:g}) m")

    @classmethod
    def from_mapping(cls, data: Any) -> TurningTracks:
        """The table of a rover file's mapping ``{kappa [1/m]: B_eff [m], ...,
        in_place: B_eff}``; :class:`TurningTableError` names a bad entry."""
        if not isinstance(data, Mapping) or not data:
            raise TurningTableError(f"{data!r} must be a non-empty mapping curvature "
                                    "[1/m] -> effective track [m] (and 'in_place')")
        pairs: list[tuple[float, Any]] = []
        in_place = None
        for key, value in data.items():
            if key == IN_PLACE:
                in_place = value
                continue
            if not _number(key):
                raise TurningTableError(f"key {key!r} must be a curvature [1/m] or "
                                        f"{IN_PLACE!r}")
            pairs.append((float(key), value))
        pairs.sort(key=lambda p: p[0])
        return cls(tuple(k for k, _ in pairs), tuple(b for _, b in pairs), in_place)

    def to_mapping(self) -> dict[Any, float]:
        """The rover file's mapping (:meth:`from_mapping`'s inverse)."""
        out: dict[Any, float] = {float(k): float(b)
                                 for k, b in zip(self.curvatures, self.tracks, strict=True)}
        if self.in_place is not None:
            out[IN_PLACE] = float(self.in_place)
        return out

    def _points(self) -> tuple[FloatArray, FloatArray]:
        share = [float(turn_share(k)) for k in self.curvatures]
        tracks = [float(b) for b in self.tracks]
        if self.in_place is not None:
            share.append(1.0)
            tracks.append(float(self.in_place))
        return np.array(share), np.array(tracks)

    def track_at(self, kappa: float | FloatArray) -> float | FloatArray:
        """The effective track [m] at curvature magnitude ``kappa`` [1/m] (inf: turning
        in place)."""
        share, tracks = self._points()
        b = np.interp(turn_share(kappa), share, tracks)
        return float(b) if np.ndim(b) == 0 else b

    def track_for(self, v: float, yaw_rate: float) -> float:
        """The effective track [m] for the command ``(v [m/s], yaw_rate [rad/s])``."""
        return float(self.track_at(curvature_of(v, yaw_rate)))


def _number(v: Any) -> bool:
    return (not isinstance(v, bool) and isinstance(v, int | float)
            and not (isinstance(v, float) and math.isnan(v)))
