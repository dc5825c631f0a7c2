"""``rover calibrate``: a skid-steer's effective track from a recorded turning run.

The signals come from :func:`slipctl.bag.analysis.signals.load_run` (a JointState
topic with the wheel joints, and the body motion: odometry, poses or twists); the wheel
speeds are interpolated at the motion's sample times and the maths is
:func:`slipctl.core.offline.turning_fit.fit_turning` with the rover file's wheels
(lateral offsets at zero joints, spin signs) and shearing radius.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from slipctl.bag.analysis.signals import BagInputs, SignalError, load_run
from slipctl.bag.container.reader import BagReader
from slipctl.core.offline.turning_fit import TurnFit, TurnFitSettings, fit_turning
from slipctl.core.offline.urdf_wheels import rover_description
from slipctl.core.rover.rover_file import RoverModel


def calibrate_bag(reader: BagReader, model: RoverModel,
                  settings: TurnFitSettings | None = None) -> TurnFit:
    """The effective-track fit of a bag of ``model``'s rover (``settings`` None: the
    defaults); SignalError names what the bag lacks, TurnFitError a run that does not
    turn."""
    if model.steering_joints:
        raise SignalError(f"rover {model.name} has steering joints "
                          f"({', '.join(model.steering_joints)}): its steering turns it, "
                          "there is no effective track to calibrate")
    desc = rover_description(model)
    run = load_run(reader, BagInputs(description=desc))
    missing = [w for w, ok in (("wheel speeds (a JointState topic with the wheel joints "
                                + ", ".join(desc.wheel_joints) + ")",
                                run.velocity is not None),
                               ("body motion (Odometry, PoseStamped, TransformStamped or "
                                "TwistStamped)", run.motion is not None)) if not ok]
    if missing:
        raise SignalError(f"{reader.path}: no effective track: needs " + " and ".join(missing))
    assert run.velocity is not None and run.motion is not None
    m, vel = run.motion, run.velocity
    inside = (m.t >= vel.t[0]) & (m.t <= vel.t[-1])
    t = m.t[inside]
    omega = np.stack([np.interp(t, vel.t, vel.v[:, j]) for j in range(vel.v.shape[1])],
                     axis=1)
    return fit_turning(omega, m.v_body[inside, 0], m.w_body[inside, 2],
                       desc.positions[:, 1], desc.spin_signs, float(model.wheel.r_s),
                       settings or TurnFitSettings(), t=t)


def _num(v: float, fmt: str) -> str:
    return "-" if not math.isfinite(v) else format(v, fmt)


def format_fit(fit: TurnFit, rover: str, bag: str) -> str:
    """The fit as text: the one track, the table by curvature, residuals, the keys."""
    o = fit.overall
    lines = [f"rover {rover}, bag {bag}: {fit.turning_samples} turning samples of "
             f"{fit.samples}; geometric track {fit.track:.4f} m",
             f"one effective track: {o.effective_track:.4f} m (yaw rate over the "
             f"wheels' {o.yaw_ratio:.3f}; yaw residual RMS {o.yaw_rms:.4f} rad/s, speed factor "
             f"{_num(o.speed_factor, '.3f')}, speed residual RMS "
             f"{_num(o.speed_rms, '.4f')} m/s)",
             "by measured curvature:",
             "  curvature [1/m]  effective track [m]  speed factor  yaw RMS [rad/s]  "
             "speed RMS [m/s]  samples"]
    for b in fit.bins:
        k = "in place" if not math.isfinite(b.curvature) else f"{b.curvature:.3f}"
        lines.append(f"  {k:>15}  {b.effective_track:19.4f}  "
                     f"{_num(b.speed_factor, '12.3f')}  {b.yaw_rms:15.4f}  "
                     f"{_num(b.speed_rms, '15.4f')}  {b.samples:7d}")
    if fit.table is not None:
        lines.append(f"with the table: yaw residual RMS {fit.table_yaw_rms:.4f} rad/s "
                     f"(one track: {o.yaw_rms:.4f}); commands beyond "
                     f"{max(fit.table.curvatures, default=0.0):g} 1/m hold the last "
                     "value: keep them within the calibrated curvatures")
    lines += [f"note: {n}" for n in fit.notes]
    lines.append("rover-file keys:")
    lines += ["  " + ln for ln in rover_file_text(fit).splitlines()]
    return "\n".join(lines)


def rover_file_text(fit: TurnFit) -> str:
    """The rover-file keys of the fit as YAML lines (under ``rover:``)."""
    keys = fit.rover_file_keys()
    if "effective_track" in keys:
        return f"effective_track: {keys['effective_track']}   # [m] (slipctl rover calibrate)"
    out = ["effective_track_by_curvature:   # [m] by path curvature [1/m] "
           "(slipctl rover calibrate)"]
    for k, b in keys["effective_track_by_curvature"].items():
        out.append(f"  {k}: {b}")
    return "\n".join(out)


def fit_report(fit: TurnFit, rover: str, bag: str) -> dict[str, Any]:
    """The fit as a JSON-ready dict."""
    return {"rover": rover, "bag": bag, **fit.to_dict()}
