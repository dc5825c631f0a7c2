"""``bag soil``: the soil parameters a recorded drive determines (docs/soil.md).

Inputs from the bag: the wheel efforts (JointState effort [N*m], the motor torque), the
wheel speeds and the motion; the slips are ``bag slip``'s
(:func:`slipctl.bag.analysis.wheel_slip.estimate_run`: its kept samples only, so its
exclusions - standstill, turning in place, gaps - hold here too).  Each wheel's load
comes from the rover file's planar quasi-static model at the measured pitch and slips
(:class:`slipctl.core.soil.loads.AxleLoads`).  The fit is
:func:`slipctl.core.soil.fit.fit_soil`, the rover file's soil its prior.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from slipctl.bag.analysis.signals import Run, SignalError
from slipctl.bag.analysis.wheel_slip import estimate_run
from slipctl.bag.container.reader import BagReader
from slipctl.bag.decoding.decode import stamp_seconds
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.offline.chain_slip import ChainTravel, chain_travel
from slipctl.core.offline.chain_slip import chain_slips as core_chain_slips
from slipctl.core.offline.trajectory import local_linear, rotations
from slipctl.core.offline.wheel_slip import OfflineSlip, SlipSettings
from slipctl.core.rover.rover_file import RoverModel
from slipctl.core.soil.chain_loads import (
    ROUGH_SPREAD,
    ChainLoads,
    ContactGeometry,
    contact_geometry,
    ground_normals,
    rough_spread,
)
from slipctl.core.soil.fit import FitSettings, SoilFit
from slipctl.core.soil.identify import DriveSamples, Identification, identify_drive
from slipctl.core.soil.live import EFFORT_UNITS as LIVE_EFFORT_UNITS
from slipctl.core.soil.live import EffortUnitError, rover_loads, wheel_torque_limit
from slipctl.core.soil.live import effort_factor as live_effort_factor
from slipctl.core.soil.loads import AxleLoads, side_slopes, slope_of, suspension_pitch
from slipctl.core.soil.samples import TorqueSamples
from slipctl.core.soil.tracking import MAX_PITCH_RATE, MAX_SUSPENSION_RATE
from slipctl.core.terrain.heightfield import Heightfield

#: The soils.yaml keys an entry written by ``--write-soil`` carries, in file order.
SOIL_KEYS = ("k_c", "k_phi", "n0", "n1", "c", "phi", "K", "c1", "c2", "c3")


@dataclass(frozen=True)
class SoilInputs:
    """The fit's samples of one bag and how they were made (``samples``: with the prior
    soil's loads; ``drive``: before the loads, which :func:`fit_inputs` solves in turn
    with the fit)."""

    samples: TorqueSamples
    slip: OfflineSlip
    rover: RoverModel
    t_max: float | None          # wheel torque limit [N*m]
    notes: tuple[str, ...]
    drive: DriveSamples
    loads: AxleLoads | ChainLoads


#: The units ``bag soil --effort-unit`` takes: the wheel torque, or the motor current.
EFFORT_UNITS = LIVE_EFFORT_UNITS


def effort_factor(unit: str, torque_constant: float | None, gear_ratio: float) -> float:
    """Wheel torque [N*m] per unit of a recorded effort
    (:func:`slipctl.core.soil.live.effort_factor`, the node's too), SignalError (one
    line, naming the option) for a bad unit, constant or ratio."""
    try:
        return live_effort_factor(unit, torque_constant, gear_ratio)
    except EffortUnitError as exc:
        raise SignalError(f"--effort-unit, --torque-constant, --gear-ratio: {exc}"
                          ) from None


def scaled_efforts(run: Run, factor: float) -> Run:
    """``run`` with its efforts times ``factor`` (:func:`effort_factor`)."""
    if run.effort is None or factor == 1.0:
        return run
    return replace(run, effort=replace(run.effort, v=run.effort.v * factor))


def has_efforts(run: Run) -> bool:
    """Whether the run recorded wheel efforts (finite and not all zero)."""
    e = run.effort
    if e is None or e.v.size == 0:
        return False
    finite = np.isfinite(e.v)
    return bool(np.any(finite) and np.any(e.v[finite] != 0.0))


def motion_attitude(reader: BagReader, run: Run) -> tuple[np.ndarray, np.ndarray] | None:
    """(times [s], (n, 3, 3) rotations) of the motion topic's orientations, or None.

    The bag tools' motion keeps an Odometry's twist, not its orientation; the loads need
    the pitch, read here from the same messages (header stamps; None when unstamped).
    """
    topic, ty = run.motion_topic, run.motion_type or ""
    if topic is None or ty not in ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped",
                                   "geometry_msgs/msg/PoseWithCovarianceStamped"):
        return None
    t: list[float] = []
    q: list[list[float]] = []
    for _, msg in reader.decoded([topic]):
        stamp = stamp_seconds(msg)
        pose = msg["pose"]["pose"] if ty != "geometry_msgs/msg/PoseStamped" else msg["pose"]
        o = pose["orientation"]
        if stamp:
            t.append(stamp)
            q.append([o["x"], o["y"], o["z"], o["w"]])
    if len(t) < 2:
        return None
    ta, qa = np.asarray(t, float), np.asarray(q, float)
    order = np.argsort(ta, kind="stable")
    ta, qa = ta[order], qa[order]
    good = np.concatenate([[True], np.diff(ta) > 0.0]) & (np.linalg.norm(qa, axis=1) > 0.5)
    return ta[good], rotations(qa[good])


def suspension_motion(reader: BagReader, run: Run, rover: RoverModel
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(times [s], (n, m) angles [rad] of the rover's m passive joints, largest |rate|
    [rad/s] among them) from the joint states' header stamps and positions (the local
    line of 0.2 s, as the slips'), or None (no passive joint, no stamps, none recorded)."""
    passive = tuple(rover.roles.passive_joints)
    if not passive or run.joint_topic is None:
        return None
    t: list[float] = []
    q: list[list[float]] = []
    for _, msg in reader.decoded([run.joint_topic]):
        names, pos, stamp = list(msg["name"]), list(msg["position"]), stamp_seconds(msg)
        if stamp and len(pos) == len(names) and all(j in names for j in passive):
            t.append(stamp)
            q.append([float(pos[names.index(j)]) for j in passive])
    if len(t) < 3:
        return None
    ta, qa = np.asarray(t, float), np.asarray(q, float)
    order = np.argsort(ta, kind="stable")
    ta, qa = ta[order], qa[order]
    good = np.concatenate([[True], np.diff(ta) > 0.0])
    _, rate = local_linear(ta[good], qa[good], 0.2)
    return ta[good], qa[good], np.max(np.abs(rate), axis=1)


def chain_motion(reader: BagReader, run: Run, rover: RoverModel
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """(times [s], (n, J) values [rad or m]) of the rover's joint table's J joints from
    the joint states' header stamps and positions (a joint not recorded: 0, as a steering
    joint of a rover that never steers), or None (no stamps, no passive joint recorded)."""
    table = rover.joint_table()
    if run.joint_topic is None:
        return None
    t: list[float] = []
    q: list[list[float]] = []
    seen: set[str] = set()
    for _, msg in reader.decoded([run.joint_topic]):
        names, pos, stamp = list(msg["name"]), list(msg["position"]), stamp_seconds(msg)
        if not stamp or len(pos) != len(names):
            continue
        seen.update(names)
        t.append(stamp)
        q.append([float(pos[names.index(j)]) if j in names else 0.0 for j in table.names])
    passive = set(rover.roles.passive_joints)
    if len(t) < 3 or not passive <= seen:
        return None
    ta, qa = np.asarray(t, float), np.asarray(q, float)
    order = np.argsort(ta, kind="stable")
    ta, qa = ta[order], qa[order]
    good = np.concatenate([[True], np.diff(ta) > 0.0])
    return ta[good], qa[good]


def chain_slips(res: OfflineSlip, run: Run, rover: RoverModel, rot: np.ndarray,
                chain: tuple[np.ndarray, np.ndarray], window: float
                ) -> tuple[np.ndarray, ChainTravel]:
    """(n, k) slips of ``res``'s samples through the joint chain
    (:mod:`slipctl.core.offline.chain_slip`: the travel speed across the axle from the
    body twist and the joint rates, the spin the encoder's plus the parent link's), NaN
    where ``bag slip`` computed none; ``rot`` (n, 3, 3) the attitude at the samples,
    ``chain`` :func:`chain_motion`'s, smoothed by the local line of ``window`` [s]."""
    desc, motion = run.description, run.motion
    assert desc is not None and motion is not None
    table = rover.joint_table()
    wheel_names = [table.names[int(j)] for j in table.wheels]
    if list(wheel_names) != list(desc.wheel_joints):
        raise SignalError(f"{run.path}: the joint table's wheels {wheel_names} are not the "
                          f"bag's {list(desc.wheel_joints)}")
    at = res.t + res.clock_offset
    v = np.stack([np.interp(at, motion.t, motion.v_body[:, k]) for k in range(3)], axis=1)
    w = np.stack([np.interp(at, motion.t, motion.w_body[:, k]) for k in range(3)], axis=1)
    t_q, q = chain
    _, q_dot = local_linear(t_q, q, window)
    qi = np.stack([np.interp(res.t, t_q, q[:, j]) for j in range(q.shape[1])], axis=1)
    qdi = np.stack([np.interp(res.t, t_q, q_dot[:, j]) for j in range(q.shape[1])], axis=1)
    travel = chain_travel(ChainKinematics(table), _orthonormal(rot), v, w, qi, qdi)
    slip = core_chain_slips(travel, res.surface_speed, desc.spin_signs, desc.shearing_radius)
    return np.where(np.isfinite(res.slip), slip, np.nan), travel


def _rough_ground(res: OfflineSlip, run: Run, rover: RoverModel, rot: np.ndarray,
                  chain: tuple[np.ndarray, np.ndarray], window: float,
                  terrain: Heightfield | None = None
                  ) -> tuple[np.ndarray, ContactGeometry | None, str]:
    """(slips, 3D geometry, note) where the wheels' contact angles spread by more than
    ROUGH_SPREAD (the chain's slips, :func:`chain_slips`), else (``res``'s slips, None,
    ""); ``terrain``: a map in the odometry's frame whose normals under the wheels the
    balance takes (:func:`~slipctl.core.soil.chain_loads.ground_normals`)."""
    desc = run.description
    assert desc is not None
    chain_slip, travel = chain_slips(res, run, rover, rot, chain, window)
    median = rough_spread(travel.travel_dir, np.any(res.kept, axis=1))
    if not median > ROUGH_SPREAD:
        return res.slip, None, ""
    t_q, q_all = chain
    q_at = np.stack([np.interp(res.t, t_q, q_all[:, j]) for j in range(q_all.shape[1])],
                    axis=1)
    normals, on_map = None, ""
    motion = run.motion
    if terrain is not None and motion is not None and motion.position is not None:
        at = res.t + res.clock_offset
        pos = np.stack([np.interp(at, motion.t, motion.position[:, k]) for k in range(3)],
                       axis=1)
        normals = ground_normals(rover, terrain, pos, rot, q_at)
        on_map = (f", the ground's normals under the wheels from the terrain map "
                  f"{terrain.name or '(unnamed)'} at the odometry's pose")
    geometry = contact_geometry(rover, rot, q_at, travel.travel_dir, desc.spin_signs,
                                ground_normals=normals)
    return chain_slip, geometry, (
        f"rough ground (the wheels' contact angles spread by {math.degrees(median):.1f} "
        "deg, median): slips through the joint chain (the travel speed across each axle "
        "from the body twist and the joint rates, the spin with the suspension's), loads "
        "from the 3D quasi-static balance at the measured attitude and joint angles"
        + on_map)


def _orthonormal(R: np.ndarray) -> np.ndarray:
    """The nearest rotations to (n, 3, 3) matrices (interpolated ones drift off)."""
    u, _, vt = np.linalg.svd(R)
    return np.asarray(u @ vt, float)


# the drive's optional measurements (attitude, suspension, chain, terrain map) are each a
# keyword of their own, by design: callers pass the ones the bag has
def soil_inputs(run: Run, rover: RoverModel, settings: SlipSettings,  # noqa: PLR0913
                attitude: tuple[np.ndarray, np.ndarray] | None = None,
                max_pitch_rate: float = MAX_PITCH_RATE,
                suspension: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                max_suspension_rate: float = MAX_SUSPENSION_RATE,
                chain: tuple[np.ndarray, np.ndarray] | None = None,
                terrain: Heightfield | None = None) -> SoilInputs:
    """The fit's samples of a loaded run; SignalError (one line) when it has no efforts,
    no slip or wheels the rover file does not know.  ``attitude``: (times, rotations)
    when the run's motion has none (:func:`motion_attitude`); instants pitching faster
    than ``max_pitch_rate`` [rad/s] are left out (not steady), and counted in the notes;
    so are those with a passive joint turning faster than ``max_suspension_rate``
    [rad/s] (``suspension``: :func:`suspension_motion`; the slips do not see it),
    unless the slips are the chain's.  With
    ``suspension`` and an attitude, the loads take each side's slope and the roll
    (:mod:`slipctl.core.soil.loads`).  With ``chain`` (:func:`chain_motion`) and an
    attitude, where the wheels' contact angles spread by more than
    :data:`~slipctl.core.soil.chain_loads.ROUGH_SPREAD` (median over the moving
    instants: rough ground), the slips are :func:`chain_slips`'s (the wheels' own
    motion), the loads the 3D balance's (:mod:`slipctl.core.soil.chain_loads`), and
    the suspension's rule is not applied (the chain's slips see the suspension turn);
    on one plane (a slope, flat ground) ``bag slip``'s slips and the planar loads stay
    (docs/soil.md says why).  ``terrain``: a terrain map in the odometry's frame; on
    rough ground the balance then stands each wheel on the map's normal under it (tilted
    across the axle too), not on the normal of its travel in its own plane."""
    if not has_efforts(run):
        raise SignalError(f"{run.path}: no wheel efforts (JointState effort of the wheel "
                          f"joints {list(run.wheel_joints)} is absent or all zero): the soil "
                          "cannot be identified without the wheel torques")
    res = estimate_run(run, settings)
    desc, effort, motion = run.description, run.effort, run.motion
    assert desc is not None and effort is not None and motion is not None
    notes: list[str] = []
    k = len(desc.wheel_joints)
    torque = np.stack([np.interp(res.t, effort.t, effort.v[:, i]) for i in range(k)], axis=1)
    raw_bad = ~np.isfinite(effort.v)
    if np.any(raw_bad):     # interp spreads a NaN over its neighbours: keep it one sample
        near = np.searchsorted(effort.t, res.t).clip(0, len(effort.t) - 1)
        torque[raw_bad[near]] = np.nan
    direction = np.sign(res.surface_speed)
    torque = torque * desc.spin_signs[None, :] * direction
    at = res.t + res.clock_offset
    att = (motion.t, motion.R) if motion.R is not None else attitude
    if att is not None:
        t_att, R_att = att
        rot = np.stack([np.stack([np.interp(at, t_att, R_att[:, a, b])
                                  for b in range(3)], axis=1) for a in range(3)], axis=1)
        slope = slope_of(rot)
        roll: np.ndarray | None = np.arctan2(rot[:, 2, 1], rot[:, 2, 2])
    else:
        slope, roll = np.zeros(len(at)), None
        notes.append(f"{run.motion_topic} has no attitude: the loads assume level ground")
    slip = res.slip
    geometry: ContactGeometry | None = None
    if chain is not None and att is not None:
        slip, geometry, note = _rough_ground(res, run, rover, _orthonormal(rot), chain,
                                             settings.window, terrain)
        notes += [note] if note else []
    speed = np.hypot(motion.v_body[:, 0], motion.v_body[:, 1])
    dist_m = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1])
                                              * np.diff(motion.t))])
    distance = np.interp(at, motion.t, dist_m)
    loads: AxleLoads | ChainLoads = (rover_loads(rover) if geometry is None
                                     else ChainLoads(rover.wheel, rover.soil))
    kept = np.asarray(res.kept, bool) & np.isfinite(slip)
    if len(at) > 1:
        unsteady = np.abs(np.gradient(slope, at)) > max_pitch_rate
        dropped = int(np.count_nonzero(kept & unsteady[:, None]))
        if dropped:
            kept = kept & ~unsteady[:, None]
            notes.append(f"{dropped} wheel samples left out while the body pitched faster "
                         f"than {math.degrees(max_pitch_rate):g} deg/s (not quasi-static)")
    side: np.ndarray | None = None
    if suspension is not None and geometry is None and len(at) > 1:
        t_q, q, q_rate = suspension
        rate = np.interp(at, t_q, np.nan_to_num(q_rate, nan=np.inf))
        names, coef = suspension_pitch(rover, tuple(desc.wheel_joints))
        q_at = np.stack([np.interp(at, t_q, q[:, m]) for m in range(len(names))], axis=1)
        side = side_slopes(slope, q_at, coef) if att is not None else None
        moving = ~(rate <= max_suspension_rate)
        dropped = int(np.count_nonzero(kept & moving[:, None]))
        if dropped:
            kept = kept & ~moving[:, None]
            notes.append(f"{dropped} wheel samples left out while a suspension joint turned "
                         f"faster than {max_suspension_rate:g} rad/s (the slips miss the "
                         "wheels' motion with it)")
    drive = DriveSamples(tuple(desc.wheel_joints), slope, slip, torque, kept, distance,
                         side, roll if side is not None else None, geometry)
    samples = drive.samples(drive.loads(loads))
    return SoilInputs(samples, res, rover, wheel_torque_limit(rover), tuple(notes), drive,
                      loads)


def soil_report(inputs: SoilInputs, fit: SoilFit) -> dict[str, Any]:
    """The JSON report of a fit (``parameters``: {name: {value, std, identified, ...}})."""
    def num(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    s = inputs.samples
    return {
        "parameters": {n: {"value": num(p.value), "std": num(p.std),
                           "identified": p.identified, "unit": p.unit, "reason": p.reason}
                       for n, p in fit.parameters.items()},
        "torque_rms_relative": num(fit.torque_rms_relative),
        "converged": fit.converged,
        "message": fit.message,
        "prior_soil": inputs.rover.soil.name,
        "samples": len(s),
        "ignored": fit.ignored,
        "cells": fit.cells,
        "excitation": {"distinct_slips": fit.excitation.distinct_slips,
                       "slip_spread": fit.excitation.slip_spread,
                       "load_spread": fit.excitation.load_spread},
        "distance_m": num(float(np.nanmax(s.distance))) if s.distance is not None and len(s)
        else None,
        "loads": ("3D quasi-static balance at the measured attitude and joint angles, the "
                  "contact angles from the wheels' travel (docs/soil.md)")
        if inputs.drive.geometry is not None else
        "planar quasi-static model at the measured pitch" + (
            ", each side at its suspension's slope, the roll's transfer across"
            if inputs.drive.side_slope is not None else "") + " (docs/soil.md)",
        "notes": list(inputs.notes),
    }


def format_soil(d: dict[str, Any]) -> str:
    """The report as a table."""
    lines = [f"prior soil:     {d['prior_soil']}",
             f"samples:        {d['samples']} kept wheel samples in {d['cells']} cells over "
             f"{d['distance_m'] or 0.0:.2f} m" + (
                 "; ignored: " + ", ".join(f"{v} {k}" for k, v in d["ignored"].items())
                 if d["ignored"] else ""),
             f"excitation:     {d['excitation']['distinct_slips']} distinct slips, slip "
             f"spread {d['excitation']['slip_spread']:.3f}, load spread "
             f"{100 * d['excitation']['load_spread']:.0f} %",
             f"fit:            {'converged' if d['converged'] else 'NOT CONVERGED'}: "
             f"{d['message']}",
             f"torque RMS:     {_pct(d['torque_rms_relative'])} of the measured RMS",
             f"{'parameter':<8} {'value':>12} {'std':>11} {'unit':<10} identified"]
    for name, p in d["parameters"].items():
        v = "n/a" if p["value"] is None else f"{p['value']:.5g}"
        sd = "n/a" if p["std"] is None else f"{p['std']:.3g}"
        lines.append(f"{name:<8} {v:>12} {sd:>11} {p['unit']:<10} "
                     + ("yes" if p["identified"] else "no: " + p["reason"]))
    lines += [f"note:           {n}" for n in d["notes"]]
    return "\n".join(lines)


def _pct(v: float | None) -> str:
    return "n/a" if v is None else f"{100 * v:.1f} %"


def soil_entry(fit: SoilFit, label: str) -> dict[str, Any]:
    """A config/soils.yaml entry of the fitted soil (``phi_deg`` beside ``phi``)."""
    entry: dict[str, Any] = {"label": label}
    for key in SOIL_KEYS:
        entry[key] = float(getattr(fit.soil, key))
        if key == "phi":
            entry["phi_deg"] = round(math.degrees(fit.soil.phi), 4)
    ident = fit.identified()
    entry["source"] = f"slipctl bag soil: {label}"
    entry["status"] = ("calibrated: " + ", ".join(ident) + " fitted to a recorded drive"
                       if ident else "assumption: nothing identified, the prior soil")
    entry["notes"] = "; ".join(f"{n}: {p.reason}" for n, p in fit.parameters.items()
                               if not p.identified)
    return entry


def write_soil(path: str | Path, name: str, entry: dict[str, Any]) -> Path:
    """Add (or replace) soil ``name`` in the soils file ``path`` (created if absent)."""
    p = Path(path)
    data: dict[str, Any] = {"soils": {}}
    if p.exists():
        try:
            loaded = yaml.safe_load(p.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise SignalError(f"--write-soil {p}: cannot read it ({exc})") from None
        if loaded is not None:
            if not isinstance(loaded, dict) or not isinstance(loaded.get("soils", {}), dict):
                raise SignalError(f"--write-soil {p}: not a soils file (needs a 'soils:' "
                                  "mapping); name a new file")
            data = loaded
            data.setdefault("soils", {})
    if not name or not name.replace("_", "").isalnum():
        raise SignalError(f"--write-soil NAME {name!r}: use letters, digits and '_'")
    data["soils"][name] = entry
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("# soils written by 'slipctl bag soil' (config/soils.yaml's format)\n"
                 + yaml.safe_dump(data, sort_keys=False))
    return p


def identify_inputs(inputs: SoilInputs, settings: FitSettings | None = None
                    ) -> Identification:
    """:func:`~slipctl.core.soil.identify.identify` of a bag's drive with the rover file's
    wheel, soil, load model and torque limit."""
    fs = settings or FitSettings(saturation_torque=inputs.t_max)
    return identify_drive(inputs.rover.wheel, inputs.rover.soil, rover_loads(inputs.rover),
                          inputs.loads, inputs.drive, fs)


def fit_inputs(inputs: SoilInputs, settings: FitSettings | None = None) -> SoilFit:
    """The fit of :func:`identify_inputs`."""
    return identify_inputs(inputs, settings).fit
