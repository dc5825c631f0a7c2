"""The live slip estimator's core fed a constructed recording as the node would be.

:func:`feed` converts the arrays of :func:`test.support.mocap_holds.run` into what the
``slip_estimator`` node hands its :class:`~slipctl.core.inputs.odometry.PoseIntake` and
:class:`~slipctl.core.control.slip_tracking.SlipTracker` (the pose stamp in ns, its
position and quaternion; a joint state's names, positions, velocities and stamp), in
the order they arrive (the poses 2 ms after their stamp on the encoders' clock, as
:func:`~test.support.mocap_holds.write_bag` records them), optionally with the joint
states late by a random 0-``joint_delay`` s and a share ``drop`` of every message lost:
two such plays differ as two live plays of one bag do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slipctl.core.control.slip_estimation import SlipEstimate
from slipctl.core.control.slip_tracking import SlipTracker, SlipTracking, trusted
from slipctl.core.errors import Problem
from slipctl.core.inputs.odometry import PoseIntake
from slipctl.core.inputs.plausibility import InputLimits
from slipctl.core.inputs.pose_rate import PoseRateParams
from slipctl.core.offline.description_rover import rover_from_description
from slipctl.core.rover.driven import DrivenRover
from slipctl.ros.motion import motion_sample
from test.support import mecanum

ROVER = DrivenRover.from_model(rover_from_description(mecanum.description()))
#: The node's defaults (filter_time_constant 0.1 s, min_speed 0.01 m/s, ...), the
#: recording's unit (motor rad/min through 5:1) and its clock offset.
SETTINGS = SlipTracking(tau=0.1, v_min=0.01, sync_tolerance=0.05, rate_window=0.1,
                        restart_gap=0.5, speed_factor=1.0 / mecanum.GEAR,
                        clock_offset=mecanum.OFFSET)


@dataclass
class Fed:
    """What the tracker gave: the published slips (n, k), the trusted ones (NaN where
    excluded), the problems by key, and the tracker itself."""

    slip: np.ndarray
    trusted: np.ndarray
    problems: dict[str, int]
    tracker: SlipTracker

    def medians(self) -> np.ndarray:
        """Per wheel, the median of the trusted slips [-]."""
        return np.nanmedian(self.trusted, axis=0)


def feed(run: dict[str, object], settings: SlipTracking = SETTINGS, joint_delay: float = 0.0,
         drop: float = 0.0, seed: int = 0) -> Fed:
    """``run`` (:func:`test.support.mocap_holds.run`) into a fresh tracker (module
    docstring)."""
    rng = np.random.default_rng(seed)
    msgs: list[tuple[float, int, object]] = []
    t_enc, enc = np.asarray(run["t_enc"]), np.asarray(run["enc"])
    for t, row in zip(t_enc, enc, strict=True):
        arrival = float(t) + float(rng.uniform(0.0, joint_delay))
        msgs.append((arrival, 0, (list(mecanum.WHEELS), [0.0] * 4, list(row), [], float(t))))
    arrival = 0.0
    for t, p, q in zip(*(np.asarray(run[k]) for k in ("t_pose", "p", "q")), strict=True):
        arrival = max(arrival + 1e-6, float(t) - mecanum.OFFSET + 0.002)
        msgs.append((arrival, 1, (round(float(t) * 1e9), tuple(p), tuple(q))))
    msgs.sort(key=lambda e: e[0])
    keep = rng.uniform(size=len(msgs)) >= drop
    limits = InputLimits()
    tracker = SlipTracker(ROVER, settings, limits, joint_history=2.0)
    intake = PoseIntake(lambda m, _limits: m, motion_sample, limits, PoseRateParams())
    slips: list[np.ndarray] = []
    kept: list[np.ndarray] = []
    problems: dict[str, int] = {}

    def count(p: Problem) -> None:
        problems[p.key] = problems.get(p.key, 0) + 1

    for (_, kind, m), k in zip(msgs, keep, strict=True):
        if not k:
            continue
        if kind == 0:
            results = tracker.add_joints(*m)  # type: ignore[misc]
        else:
            got = intake.take(m, 0.0)
            if got.sample is None:
                if got.problem is not None:
                    count(got.problem)
                continue
            results = tracker.add_odometry(got.sample, got.held)
        for r in results:
            if isinstance(r, SlipEstimate):
                slips.append(r.slip.copy())
                kept.append(trusted(r))
            else:
                count(r)
    return Fed(np.array(slips), np.array(kept), problems, tracker)
