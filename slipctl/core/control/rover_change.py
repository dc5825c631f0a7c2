"""The one rule for a new rover description under a running controller (issue 28
item 5): the rover in force never changes under a moving rover.

:func:`judge_description` says what a node does with a rover read from a new
``/robot_description`` (a second robot's robot_state_publisher in the same ROS domain
offers one too), from what the node knows (:class:`RoverFacts`):

* ``SAME``: it is driven exactly as the rover in force
  (:meth:`~slipctl.core.rover.driven.DrivenRover.drives_like`): nothing changes;
* ``REFUSE`` (with the reason): a description was taken already and the node does not
  follow new ones (``follow_robot_description``); or, following, its joints are not
  those of the rover in force; or its joints contradict the driver's joint states
  (:func:`~slipctl.core.inputs.joints.joint_mismatch`);
* ``WAIT``: the rover moves (:attr:`RoverFacts.stopped` is false); judged again once
  it stops;
* ``TAKE``: the node drives the new rover from now on.

Pure: no ROS.  The nodes' glue is :class:`slipctl.ros.rover_source.DescriptionWatch`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum

from slipctl.core.inputs.joints import JointHistory, joint_mismatch
from slipctl.core.rover.driven import DrivenRover
from slipctl.core.validation import check_range

#: [rad/s, m/s] a joint velocity below this (in magnitude) is at rest.
AT_REST = 0.01


class Verdict(Enum):
    """What a node does with a new description."""

    SAME = "same"
    TAKE = "take"
    WAIT = "wait"
    REFUSE = "refuse"


def at_rest(velocities: Iterable[float], tolerance: float = AT_REST) -> bool:
    """Whether every finite joint velocity [rad/s, m/s] is below ``tolerance`` in
    magnitude (a joint sent without a velocity, NaN, says nothing; none: at rest)."""
    return all(abs(v) < tolerance for v in velocities if math.isfinite(v))


def joints_at_rest(joints: JointHistory, rover: DrivenRover) -> bool:
    """:func:`at_rest` of the newest sample of ``rover``'s driven joints (its wheels and
    steering joints) in ``joints``.  The passive suspension is not asked: a rocker or a
    bogie settles and jitters while the rover stands (0.12 rad/s 3 s after an e-stop
    in the simulator)."""
    return at_rest(joints.pick([*rover.wheel_joints, *rover.steering_joints],
                               "velocity").values)


@dataclass(frozen=True)
class RoverFacts:
    """What a node knows when a description comes.

    taken : descriptions taken (or found to describe the rover in force) so far.
    follow : the node follows every new description (``follow_robot_description``).
    active : the node commands (a managed node's state is active).
    commanding : the node sends non-zero wheel commands (the mux; the others: false).
    joints_at_rest : the driver's joint states say the rover's wheels and steering
        stand (:func:`joints_at_rest`).
    joint_names : the joints of the driver's joint states (empty: none seen).
    """

    taken: int
    follow: bool
    active: bool
    commanding: bool
    joints_at_rest: bool
    joint_names: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        check_range("taken", self.taken, lo=0)

    @property
    def stopped(self) -> bool:
        """The rover may change: the node is inactive, or it commands nothing and the
        joints are at rest."""
        return not self.active or (not self.commanding and self.joints_at_rest)


def judge_description(new: DrivenRover, current: DrivenRover,
                      facts: RoverFacts) -> tuple[Verdict, str]:
    """The :class:`Verdict` on rover ``new`` (from a new description) for a node
    driving ``current``, and its reason (a refusal's says what to do)."""
    if new.drives_like(current):
        return Verdict.SAME, f"it describes the rover in force ({current.name})"
    if facts.taken and not facts.follow:
        return Verdict.REFUSE, ("a description was taken already (a second robot in "
                                "this ROS domain?); set follow_robot_description:=true "
                                "to follow a new one")
    if facts.taken and set(new.required_joints) != set(current.required_joints):
        return Verdict.REFUSE, (
            f"its joints are not those of the rover in force ({current.name}): "
            f"{joint_mismatch(current.required_joints, new.required_joints) or 'other joints'}")
    seen = facts.joint_names
    mismatch = joint_mismatch(new.required_joints, seen, new.other_joints) if seen else ""
    if mismatch:
        return Verdict.REFUSE, f"it contradicts the driver's /joint_states: {mismatch}"
    if not facts.stopped:
        return Verdict.WAIT, "the rover moves: it is taken once the rover is stopped"
    return Verdict.TAKE, "the rover is stopped"
