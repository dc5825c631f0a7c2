"""The rocker angles and rates for one odometry sample: one rule for every node.

Both the inverse kinematics and the slip estimator evaluate the kinematic tree at
an odometry sample's attitude, so both need the rocker angles of that instant.
The rule (:func:`rockers_at`): each rocker joint's sample nearest the odometry
stamp, if within the sync tolerance [s] (the ``sync_tolerance`` parameter of both
nodes); every angle finite and within ``max_joint_angle``, else no state (the
message says which joints and why); the rates from the same samples when every
one is finite, else ``None`` (taken as 0 by the kinematics, and said), and
within ``max_joint_rate``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from slipctl.core.errors import DomainError
from slipctl.core.inputs.joints import JointHistory
from slipctl.core.inputs.plausibility import InputLimits, check_components


class RockerStateError(DomainError):
    """No usable rocker state for the stamp; the message says which joints and why."""


@dataclass(frozen=True)
class RockerState:
    """Rocker angles [rad] and rates [rad/s] (None: unavailable) at one stamp.

    ``missing_rates`` names the joints without a finite rate (empty if rates given).
    """

    angles: tuple[float, ...]
    rates: tuple[float, ...] | None
    missing_rates: tuple[str, ...] = ()


def rockers_at(joints: JointHistory, names: Sequence[str], stamp: float, tolerance: float,
               limits: InputLimits, what: str = "rocker") -> RockerState:
    """The rocker state at ``stamp`` [s] by the module's rule; RockerStateError if none.

    The same rule serves any rover's chain joints (steering, suspension): ``what``
    names them in the messages.
    """
    q = joints.pick(names, "position", at=stamp, tolerance=tolerance)
    if not q.complete:
        raise RockerStateError(f"{what} angles unavailable: {', '.join(q.unavailable(names))}"
                               f" (no finite position within {tolerance:g} s of the "
                               f"odometry stamp {stamp:.3f} s)")
    q_dot = joints.pick(names, "velocity", at=stamp, tolerance=tolerance)
    rates: tuple[float, ...] | None = q_dot.values if q_dot.complete else None
    check_components(f"{what} angles", q.values, limits.max_joint_angle, "rad")
    if rates is not None:
        check_components(f"{what} rates", rates, limits.max_joint_rate, "rad/s")
    return RockerState(q.values, rates, () if rates is not None else q_dot.unavailable(names))
