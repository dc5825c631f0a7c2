"""The recorded signals a run's analysis needs, from any rover's bag (no rclpy).

:func:`load_run` picks the topics (or takes them from :class:`BagInputs`):

* joint states: ``--joint-states TOPIC``, else ``/joint_states``, else the one
  ``sensor_msgs/msg/JointState`` topic holding the description's wheel joints;
  merged by joint name (drivers that split wheels and steering over several
  messages), wheel speeds scaled to rad/s (:class:`WheelSpeedScale`) or
  differentiated from the positions;
* motion: ``--motion TOPIC``, else ``/odom``, else the one topic of a motion type
  (Odometry, PoseStamped, PoseWithCovarianceStamped, TransformStamped,
  tf2_msgs/TFMessage with ``motion_frame``, TwistStamped, NavSatFix); poses are
  differentiated (:mod:`slipctl.core.offline.trajectory`, glitches rejected),
  fixes put in a local plane and smoothed by their noise
  (:mod:`slipctl.bag.analysis.gnss`);
* ``/cmd_vel`` (v_d), the wheel velocity commands (``BagInputs.wheel_commands``,
  ros2_control's ``/wheel_velocity_controller/commands``: Float64MultiArray, the first
  k values taken as wheels 1..k), a recorded slip topic, ``/sim/effective_work``,
  ``/clock``.

Time, one rule per topic, stated in the report (``Run.time_rules``): the header
stamps when at least 90 % of the topic's messages have a non-zero one (the
others, e.g. a first message stamped 0 at a simulation's start, take their
receive time); else (no stamps, or few: two clocks in one stream) the receive
time of every message, mapped through ``/clock`` when the bag has it (the simulator
may run faster than real time).  The timing of each stream (median interval, bunched
samples, repeats, out of order, gaps) is measured (``Run.timing``,
:mod:`slipctl.core.offline.stamps`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from slipctl.bag.analysis.describe import description_for_bag
from slipctl.bag.analysis.gnss import NAVSATFIX, gnss_motion
from slipctl.bag.container.reader import BagReader
from slipctl.bag.decoding.decode import Decoded, DecodeError, stamp_seconds
from slipctl.core import stamps
from slipctl.core.inputs.holds import HoldError
from slipctl.core.inputs.wheel_speed import WheelSpeedScale
from slipctl.core.offline.description import RoverDescription
from slipctl.core.offline.gnss import GnssTrack
from slipctl.core.offline.stamps import StampStats, stamp_stats
from slipctl.core.offline.trajectory import (
    GlitchFilter,
    Motion,
    TrajectoryError,
    motion_from_poses,
    motion_from_twists,
)

SLIP_TOPICS = ("/slip_estimator/slip", "/sim/slip")
SIM_WORK_TOPIC = "/sim/effective_work"
#: The wheel velocity command topic of a ros2_control rover (and of ours).
WHEEL_COMMANDS = "/wheel_velocity_controller/commands"
JOINT_STATE = "sensor_msgs/msg/JointState"
#: Motion message types, most preferred first.
MOTION_TYPES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped",
                "geometry_msgs/msg/PoseWithCovarianceStamped",
                "geometry_msgs/msg/TransformStamped", "tf2_msgs/msg/TFMessage",
                "geometry_msgs/msg/TwistStamped", "sensor_msgs/msg/NavSatFix")


class SignalError(DecodeError):
    """The bag lacks what an analysis needs, or a topic choice is wrong."""


@dataclass(frozen=True)
class BagInputs:
    """Where a bag's signals are and how to read them (defaults: our own bags).

    ``description`` None: the bag's ``/robot_description`` if any, else El-Dorado II's.
    ``window`` [s]: local-line width for differentiating poses.
    ``clock_offset`` [s]: motion clock minus encoder clock, if known.
    """

    description: RoverDescription | None = None
    joint_states: str | None = None
    motion: str | None = None
    motion_frame: str | None = None
    wheel_speed: WheelSpeedScale = field(default_factory=WheelSpeedScale)
    wheel_speed_from: str = "velocity"
    window: float = 0.2
    glitch: GlitchFilter = field(default_factory=GlitchFilter)
    clock_offset: float | None = None
    wheel_commands: str = WHEEL_COMMANDS


@dataclass
class Series:
    """A time series: times [s] and values (n,) or (n, k)."""

    t: np.ndarray
    v: np.ndarray

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass
class Run:
    """The recorded signals the metrics and plots need (absent ones are None)."""

    path: str
    time_source: str
    wheel_joints: tuple[str, ...]
    description: RoverDescription | None = None
    joint_topic: str | None = None
    effort: Series | None = None       # (n, k) [N*m]
    velocity: Series | None = None     # (n, k) [rad/s]
    steering: Series | None = None     # (n, k) [rad]
    motion_topic: str | None = None
    motion_type: str | None = None
    motion: Motion | None = None
    x: Series | None = None            # motion position x [m]
    v_body: Series | None = None       # body forward velocity [m/s]
    v_d: Series | None = None          # /cmd_vel linear.x [m/s]
    command: Series | None = None      # (n, k) wheel velocity commands [rad/s]
    slip: Series | None = None         # (n, k) [-]
    slip_topic: str | None = None
    sim_work: Series | None = None     # cumulative [J]
    notes: list[str] = field(default_factory=list)
    time_rules: dict[str, str] = field(default_factory=dict)   # topic -> time source
    timing: dict[str, StampStats] = field(default_factory=dict)
    gnss: GnssTrack | None = None


class _Clock:
    """Receive time [ns] -> sim time [s] through the bag's /clock messages."""

    def __init__(self, log_ns: list[int], sim_s: list[float]) -> None:
        self.log = np.asarray(log_ns, dtype=float)
        self.sim = np.asarray(sim_s, dtype=float)

    def __call__(self, log_ns: int) -> float:
        if self.log.size < 2:
            return stamps.seconds(log_ns)
        return float(np.interp(float(log_ns), self.log, self.sim))


def _typed(reader: BagReader, types: Iterable[str]) -> dict[str, str]:
    want = set(types)
    return {t: reader.type_of(c) for t, c in reader.topics().items()
            if reader.type_of(c) in want}


def pick_joint_topic(reader: BagReader, requested: str | None,
                     wheel_joints: tuple[str, ...]) -> str | None:
    """The joint-state topic (see the module docstring); SignalError if ambiguous."""
    js = _typed(reader, [JOINT_STATE])
    if requested is not None:
        if requested not in reader.topics():
            raise SignalError(f"--joint-states {requested}: no such topic (JointState "
                              f"topics: {', '.join(sorted(js)) or 'none'})")
        if requested not in js:
            raise SignalError(f"--joint-states {requested}: type "
                              f"{reader.type_of(reader.topics()[requested])}, not {JOINT_STATE}")
        return requested
    if "/joint_states" in js or not js:
        return "/joint_states" if js else None
    if len(js) == 1:
        return next(iter(js))
    holding = [t for t in sorted(js) if _names_on(reader, t) & set(wheel_joints)]
    if len(holding) == 1:
        return holding[0]
    raise SignalError("several JointState topics (" + ", ".join(sorted(js))
                      + "): choose one with --joint-states")


def _names_on(reader: BagReader, topic: str, limit: int = 20) -> set[str]:
    names: set[str] = set()
    for n, (_, msg) in enumerate(reader.decoded([topic])):
        names.update(msg.get("name", []))
        if n >= limit:
            break
    return names


def pick_motion_topic(reader: BagReader, requested: str | None) -> str | None:
    """The motion topic (see the module docstring); SignalError if ambiguous."""
    mt = _typed(reader, MOTION_TYPES)
    if requested is not None:
        if requested not in mt:
            have = reader.topics()
            why = ("no such topic" if requested not in have else
                   f"type {reader.type_of(have[requested])} is not a motion type")
            raise SignalError(f"--motion {requested}: {why} (motion topics: "
                              f"{', '.join(sorted(mt)) or 'none'})")
        return requested
    if "/odom" in mt and mt["/odom"] == MOTION_TYPES[0]:
        return "/odom"
    for ty in MOTION_TYPES:
        cands = sorted(t for t, tt in mt.items() if tt == ty and t != "/tf_static")
        if len(cands) == 1:
            return cands[0]
        if len(cands) > 1:
            raise SignalError(f"several {ty} topics ({', '.join(cands)}): choose one with "
                              "--motion")
    return None


def _vec(d: Decoded, *keys: str) -> list[float]:
    return [float(d[k]) for k in keys]


def _pose_of(ty: str, m: Decoded) -> tuple[list[float], list[float]]:
    """(position, quaternion x y z w) of a pose-carrying message."""
    if ty == "geometry_msgs/msg/TransformStamped":
        tf = m["transform"]
        return _vec(tf["translation"], "x", "y", "z"), _vec(tf["rotation"], "x", "y", "z", "w")
    p = m["pose"] if ty == "geometry_msgs/msg/PoseStamped" else m["pose"]["pose"]
    return _vec(p["position"], "x", "y", "z"), _vec(p["orientation"], "x", "y", "z", "w")


def _merge(t: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique times; duplicate rows averaged; each column's gaps interpolated."""
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    if t.size > 1 and np.any(np.diff(t) == 0.0):
        ut, inv = np.unique(t, return_inverse=True)
        acc = np.zeros((ut.size, v.shape[1]))
        cnt = np.zeros_like(acc)
        ok = np.isfinite(v)
        np.add.at(acc, inv, np.where(ok, v, 0.0))
        np.add.at(cnt, inv, ok)
        with np.errstate(invalid="ignore"):
            t, v = ut, np.where(cnt > 0, acc / np.where(cnt > 0, cnt, 1), np.nan)
    for j in range(v.shape[1]):
        bad = ~np.isfinite(v[:, j])
        if bad.any() and (~bad).sum() >= 2:
            v[bad, j] = np.interp(t[bad], t[~bad], v[~bad, j])
    return t, v


def load_run(reader: BagReader, inputs: BagInputs | None = None,
             wheel_joints: tuple[str, ...] | None = None) -> Run:
    """Decode the run's topics into time series (see the module docstring).

    ``wheel_joints`` overrides the description's names (work and plots only).
    Raises SignalError for an ambiguous or wrong topic choice.
    """
    inp = inputs or BagInputs()
    desc = inp.description or description_for_bag(reader, None)
    joints = tuple(wheel_joints) if wheel_joints else desc.wheel_joints
    have = reader.topics()
    jtopic = pick_joint_topic(reader, inp.joint_states, joints)
    mtopic = pick_motion_topic(reader, inp.motion)
    slip_topic = next((t for t in SLIP_TOPICS if t in have), None)
    wanted = [t for t in (jtopic, mtopic, "/cmd_vel", "/clock", SIM_WORK_TOPIC, slip_topic,
                          inp.wheel_commands) if t is not None and t in have]
    clock_log: list[int] = []
    clock_sim: list[float] = []
    buf: dict[str, list[tuple[int, float | None, Decoded]]] = {t: [] for t in wanted}
    for raw, msg in reader.decoded(wanted):
        topic = raw.channel.topic
        if topic == "/clock":
            c = msg["clock"]
            clock_log.append(raw.log_time)
            clock_sim.append(stamps.seconds(stamps.to_ns(c["sec"], c["nanosec"])))
            continue
        stamp = stamp_seconds(msg)
        buf[topic].append((raw.log_time, stamp or None, msg))
    clock = _Clock(clock_log, clock_sim)
    src = "header stamps; unstamped topics: " + (
        "receive time mapped through /clock" if len(clock_log) >= 2 else "receive time")
    run = Run(str(reader.path), src, joints, desc, jtopic, slip_topic=slip_topic,
              motion_topic=mtopic, motion_type=reader.type_of(have[mtopic]) if mtopic else None)

    unstamped = "receive time" + (" mapped through /clock" if len(clock_log) >= 2 else "")

    def times(items: list[tuple[int, float | None, Decoded]],
              topic: str | None = None) -> np.ndarray:
        stamped = sum(s is not None for _, s, _ in items)
        if stamped == len(items):
            rule = "header stamps"
        elif stamped >= 0.9 * len(items):
            rule = (f"header stamps ({len(items) - stamped} unstamped messages: their "
                    f"{unstamped})")
        else:
            rule = unstamped + (f" ({stamped} of {len(items)} messages stamped: one clock "
                                "for all)" if stamped else " (no header stamps)")
        t = np.array([s if s is not None and stamped >= 0.9 * len(items) else clock(lt)
                      for lt, s, _ in items], dtype=float)
        if topic is not None:
            run.time_rules[topic] = rule
            run.timing[topic] = stamp_stats(t)
        return t

    if jtopic and buf.get(jtopic):
        _joints(run, times(buf[jtopic], jtopic), [m for *_, m in buf[jtopic]], inp)
    elif jtopic is None:
        run.notes.append("no JointState topic: no wheel speeds or efforts")
    if mtopic and buf.get(mtopic):
        _motion(run, times(buf[mtopic], mtopic), [m for *_, m in buf[mtopic]], inp)
    elif mtopic is None:
        run.notes.append("no motion topic (" + ", ".join(t.rsplit("/", 1)[-1]
                                                         for t in MOTION_TYPES) + ")")
    cv = buf.get("/cmd_vel", [])
    if cv:  # geometry_msgs/Twist, or TwistStamped
        run.v_d = Series(times(cv), np.array([m.get("twist", m)["linear"]["x"]
                                              for *_, m in cv]))
    wc = buf.get(inp.wheel_commands, []) if inp.wheel_commands != jtopic else []
    wc = [(lt, _answered(m) or s, m) for lt, s, m in wc
          if len(m.get("data", ())) >= len(joints)]
    if wc:
        run.command = Series(times(wc), np.array([list(m["data"])[:len(joints)]
                                                  for *_, m in wc], dtype=float))
    if slip_topic and buf.get(slip_topic):
        items = buf[slip_topic]
        arr = [np.asarray(m.get("data", []), float) for *_, m in items]
        k = len(joints)
        good = [i for i, a in enumerate(arr) if a.size >= k]
        if good:
            run.slip = Series(times([items[i] for i in good]),
                              np.stack([arr[i][:k] for i in good]))
    sw = buf.get(SIM_WORK_TOPIC, [])
    if sw:
        run.sim_work = Series(times(sw), np.array([m["data"] for *_, m in sw], float))
    return run


_ANSWERS = re.compile(r";answers=(\d+)\.(\d{9})$")


def _answered(msg: Decoded) -> float | None:
    """The sample stamp [s] a wheel command answers (our mux's layout label
    ``wheel;answers=SEC.NANOSEC``), else None (then the receive time is used)."""
    dims = (msg.get("layout") or {}).get("dim") or []
    m = _ANSWERS.search(str(dims[0].get("label", ""))) if dims else None
    return stamps.seconds(stamps.to_ns(int(m.group(1)), int(m.group(2)))) if m else None


def _joints(run: Run, t: np.ndarray, msgs: list[Decoded], inp: BagInputs) -> None:
    joints = run.wheel_joints
    desc = run.description
    steer = [s for s in desc.steering_joints] if desc and len(desc.wheels) == len(joints) \
        else [None] * len(joints)
    n, k = len(msgs), len(joints)
    eff = np.full((n, k), np.nan)
    vel = np.full_like(eff, np.nan)
    pos = np.full_like(eff, np.nan)
    st = np.full_like(eff, np.nan)
    for i, m in enumerate(msgs):
        names = list(m.get("name", []))
        e, v, p = m.get("effort", ()), m.get("velocity", ()), m.get("position", ())
        index = {nm: c for c, nm in enumerate(names)}
        for j, jn in enumerate(joints):
            c = index.get(jn)
            if c is not None:
                if c < len(e):
                    eff[i, j] = e[c]
                if c < len(v):
                    vel[i, j] = v[c]
                if c < len(p):
                    pos[i, j] = p[c]
            sj = steer[j]
            if sj is not None and sj in index and index[sj] < len(p):
                st[i, j] = p[index[sj]]
    seen = [jn for j, jn in enumerate(joints)
            if not (np.all(np.isnan(eff[:, j])) and np.all(np.isnan(vel[:, j]))
                    and np.all(np.isnan(pos[:, j])))]
    if not seen:
        names = sorted({nm for m in msgs[:50] for nm in m.get("name", [])})
        run.notes.append(f"{run.joint_topic} has none of the wheel joints "
                         f"{', '.join(joints)} (joints there: {', '.join(names) or 'none'}); "
                         "give the rover description with --description")
        return
    te, eff = _merge(t, eff)
    run.effort = Series(te, eff)
    missing = [jn for j, jn in enumerate(joints) if np.all(np.isnan(eff[:, j]))]
    if missing and len(missing) < k:
        run.notes.append(f"{run.joint_topic} lacks efforts of " + ", ".join(missing))
    scale = inp.wheel_speed.factor
    tv, vel = _merge(t, vel * scale)
    no_vel = [j for j in range(k) if np.all(np.isnan(vel[:, j]))]
    if inp.wheel_speed_from == "position" or no_vel:
        from slipctl.core.offline.trajectory import local_linear

        tp, pos_m = _merge(t, pos * scale)
        _, dpos = local_linear(tp, pos_m, inp.window)
        cols = range(k) if inp.wheel_speed_from == "position" else no_vel
        for j in cols:
            vel[:, j] = np.interp(tv, tp, dpos[:, j])
        if inp.wheel_speed_from != "position":
            run.notes.append("no velocities for " + ", ".join(joints[j] for j in no_vel)
                             + ": wheel speeds differentiated from the positions")
    run.velocity = Series(tv, vel)
    if any(s is not None for s in steer):
        ts, st = _merge(t, st)
        lost = [joints[j] for j in range(k) if steer[j] and np.all(np.isnan(st[:, j]))]
        if lost:
            run.notes.append("steering angles missing for " + ", ".join(lost)
                             + ": taken as 0")
        run.steering = Series(ts, np.nan_to_num(st))


def _motion(run: Run, t: np.ndarray, msgs: list[Decoded], inp: BagInputs) -> None:
    ty = run.motion_type or ""
    if ty == "tf2_msgs/msg/TFMessage":
        t, msgs = _tf_samples(run, t, msgs, inp.motion_frame)
        ty = "geometry_msgs/msg/TransformStamped"
        if not msgs:
            return
    order = np.argsort(t, kind="stable")
    t = t[order]
    msgs = [msgs[i] for i in order]
    if ty in ("geometry_msgs/msg/TwistStamped", "nav_msgs/msg/Odometry"):
        keep = np.concatenate([[True], np.diff(t) > 0.0])
        if not keep.all():
            run.notes.append(f"{run.motion_topic}: {int((~keep).sum())} samples with a "
                             "repeated stamp dropped")
            t = t[keep]
            msgs = [m for m, k in zip(msgs, keep, strict=True) if k]
    try:
        if ty == NAVSATFIX:
            run.motion, run.gnss = gnss_motion(t, msgs, run.motion_topic or "")
            run.notes.append(f"{run.motion_topic}: {run.gnss.describe()}")
            return
        if ty == "geometry_msgs/msg/TwistStamped":
            v = np.array([_vec(m["twist"]["linear"], "x", "y", "z") for m in msgs])
            w = np.array([_vec(m["twist"]["angular"], "x", "y", "z") for m in msgs])
            run.motion = motion_from_twists(t, v, w, source=run.motion_topic or "")
        else:
            poses = [_pose_of(ty, m) for m in msgs]
            p = np.array([a for a, _ in poses], dtype=float)
            q = np.array([b for _, b in poses], dtype=float)
            if ty == "nav_msgs/msg/Odometry":
                v = np.array([_vec(m["twist"]["twist"]["linear"], "x", "y", "z")
                              for m in msgs])
                w = np.array([_vec(m["twist"]["twist"]["angular"], "x", "y", "z")
                              for m in msgs])
                moved = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
                if not np.any(v) and not np.any(w) and moved > 0.05:
                    run.notes.append(f"{run.motion_topic}: the twist is all zero: the body "
                                     "velocity is differentiated from the pose")
                    # an odometry pose integrates: it repeats at rest, never holds
                    run.motion = motion_from_poses(t, p, q, inp.window, None,
                                                   run.motion_topic or "", None)
                else:
                    run.motion = motion_from_twists(t, v, w, p, None, run.motion_topic or "")
            else:
                run.motion = motion_from_poses(t, p, q, inp.window, inp.glitch,
                                               run.motion_topic or "")
    except (TrajectoryError, HoldError) as exc:
        run.notes.append(f"{run.motion_topic}: no usable motion ({exc})")
        return
    m = run.motion
    if m.position is not None:
        run.x = Series(m.t, m.position[:, 0])
    run.v_body = Series(m.t, m.v_body[:, 0])
    run.notes += [f"{run.motion_topic}: {found.describe()}"
                  for found in (m.holds, m.glitches) if found is not None and found.count]


def _tf_samples(run: Run, t: np.ndarray, msgs: list[Decoded], frame: str | None
                ) -> tuple[np.ndarray, list[Decoded]]:
    frames = sorted({tf["child_frame_id"] for m in msgs for tf in m["transforms"]})
    if frame is None:
        if len(frames) != 1:
            run.notes.append(f"{run.motion_topic}: transforms of several frames "
                             f"({', '.join(frames)}): choose one with --motion-frame")
            return t[:0], []
        frame = frames[0]
    out_t, out = [], []
    for m in msgs:
        for tf in m["transforms"]:
            if tf["child_frame_id"] == frame:
                st = stamp_seconds(tf)
                if st:
                    out_t.append(st)
                    out.append(tf)
    if not out:
        run.notes.append(f"{run.motion_topic}: no transform of frame {frame!r} "
                         f"(frames: {', '.join(frames)})")
    return np.asarray(out_t, float), out
