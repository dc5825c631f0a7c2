"""``slipctl bag enrich``: add transforms, robot description and terrain to a bag.

Reads any rosbag2 MCAP with /odom and /joint_states (ours, or one recorded on a real
rover: joint names and geometry come from the rover's URDF, any number of wheels,
:class:`slipctl.foxglove.rover_tree.RoverTree`) and writes a new bag with
every original message (schemas, QoS metadata and times kept) plus the derived
channels of :mod:`slipctl.foxglove.derived`:

* ``/tf`` -- one TFMessage per /odom message (odom -> base_link at the odometry
  stamp, every movable joint's transform of the latest /joint_states at its stamp),
  at the /odom message's log time;
* ``/tf_static`` -- the fixed joints and odom -> terrain, once, transient local (as
  tf2's static broadcaster offers it);
* ``/robot_description`` -- the URDF, once, transient local;
* ``/terrain/mesh`` -- the terrain preset as a TRIANGLE_LIST marker, once;
* ``/wheel_markers`` -- contact-force arrows and slip texts, when the bag has the
  /sim/wheel_wrench/wheel_1..n topics of the rover's n wheels.

The input is never modified; an existing output is refused unless ``overwrite``.
Malformed input messages are skipped and counted (:attr:`EnrichReport.skipped`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from slipctl.bag.analysis.describe import ROBOT_DESCRIPTION, robot_description_text
from slipctl.bag.container.reader import BagError, BagReader, ChannelInfo
from slipctl.bag.container.writer import INFINITE, BagWriter, QosProfile
from slipctl.bag.decoding.decode import DecodeError
from slipctl.core.errors import DomainError
from slipctl.core.terrain.heightfield import Heightfield
from slipctl.foxglove import derived as dv
from slipctl.foxglove.frames import FrameError
from slipctl.foxglove.rover_tree import (
    RoverSpecError,
    RoverTree,
    load_view_rover,
    tree_from_urdf_text,
)
from slipctl.foxglove.scene import SceneError
from slipctl.foxglove.tfmsg import TFCodecError

#: QoS of the latched channels: what tf2's static broadcaster and
#: robot_state_publisher offer (reliable, transient local, depth 1).
LATCHED_QOS = QosProfile(depth=1, reliability="reliable", durability="transient_local")
#: QoS of /tf (tf2's TransformBroadcaster: reliable, volatile, depth 100).
TF_QOS = QosProfile(depth=100)
MARKERS_QOS = QosProfile(depth=10)


class EnrichError(DomainError):
    """The bag cannot be enriched (no /odom or /joint_states, output exists, same file)."""


@dataclass
class EnrichReport:
    """What :func:`enrich` wrote."""

    output: Path
    copied: int = 0
    added: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    kept_existing: list[str] = field(default_factory=list)


def default_output(bag: Path) -> Path:
    """``NAME_enriched.mcap`` beside ``bag`` (a file, or a bag directory)."""
    b = Path(bag)
    stem = b.name if b.is_dir() else b.stem
    return b.parent / f"{stem}_enriched.mcap"


def _qos(channel: ChannelInfo) -> list[QosProfile]:
    """The channel's ``offered_qos_profiles`` metadata as QosProfiles ([] if unreadable)."""
    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        items = yaml.safe_load(text) or []
        out = []
        for d in items:
            def t(key: str, d: dict[str, Any] = d) -> tuple[int, int]:
                v = d.get(key) or {}
                return int(v.get("sec", INFINITE[0])), int(v.get("nsec", INFINITE[1]))
            out.append(QosProfile(
                history=d.get("history", "keep_last"), depth=int(d.get("depth", 10)),
                reliability=d.get("reliability", "reliable"),
                durability=d.get("durability", "volatile"), deadline=t("deadline"),
                lifespan=t("lifespan"), liveliness=d.get("liveliness", "automatic"),
                liveliness_lease_duration=t("liveliness_lease_duration"),
                avoid_ros_namespace_conventions=bool(
                    d.get("avoid_ros_namespace_conventions", False))))
        return out
    except (yaml.YAMLError, AttributeError, TypeError, ValueError):
        return []


def _check_paths(bag: Path, out: Path, overwrite: bool) -> None:
    if not bag.exists():
        raise EnrichError(f"bag {bag} does not exist")
    src = bag.resolve()
    dst = out.resolve()
    if dst == src or (src.is_dir() and src in dst.parents):
        raise EnrichError(f"output {out} would overwrite or sit inside the input {bag}")
    if out.exists() and not overwrite:
        raise EnrichError(f"output {out} exists (use --overwrite to replace it)")


def rover_for_bag(bag: str | Path, spec: str | None) -> RoverTree:
    """The rover ``--rover`` names for ``bag``: None (the bag's ``/robot_description``
    if it has one, else El-Dorado II), ``bag`` (the bag's, required), or what
    :func:`slipctl.foxglove.rover_tree.load_view_rover` takes.  Raises RoverSpecError."""
    if spec is not None and spec != "bag":
        return load_view_rover(spec)
    text = None
    if Path(bag).exists():
        with BagReader(Path(bag)) as reader:
            text = robot_description_text(reader)
    if text is not None:
        return tree_from_urdf_text(text, f"{ROBOT_DESCRIPTION} in {bag}")
    if spec == "bag":
        raise RoverSpecError(f"rover 'bag': {bag} has no {ROBOT_DESCRIPTION} "
                             "(std_msgs/String)")
    return load_view_rover(None)


def enrich(bag: str | Path, output: str | Path | None = None, *,
           rover: RoverTree,
           terrain: Heightfield | None = None, terrain_step: float = 0.1,
           overwrite: bool = False) -> EnrichReport:
    """Write ``output`` (default :func:`default_output`) = ``bag`` + the derived channels
    of ``rover`` (:func:`slipctl.foxglove.rover_tree.load_view_rover`).

    Raises
    ------
    EnrichError
        The input lacks /odom or /joint_states, the output exists (and not
        ``overwrite``) or is the input.
    BagError
        The input is not a readable bag.
    """
    src = Path(bag)
    out = Path(output) if output is not None else default_output(src)
    _check_paths(src, out, overwrite)
    tmp = out.with_name(f".{out.name}.part")
    d = dv.Derived(rover, terrain, terrain_step)
    with BagReader(src) as reader:
        topics = reader.topics()
        missing = [t for t in ("/odom", "/joint_states") if t not in topics]
        if missing:
            raise EnrichError(f"bag {src} has no {' or '.join(missing)}; topics: "
                              f"{', '.join(sorted(topics)) or 'none'}")
        report = EnrichReport(output=out)
        want_markers = all(t in topics for t in dv.wrench_topics(d.n_wheels))
        latched = d.latched_messages()          # /tf_static and the mesh need a terrain
        new = [dv.TF_TOPIC, *latched, *([dv.MARKERS_TOPIC] if want_markers else [])]
        report.kept_existing = [t for t in new if t in topics]
        new = [t for t in new if t not in topics]
        writer = BagWriter(tmp)
        try:
            for name, ch in topics.items():
                sch = reader.schemas.get(ch.schema_id)
                writer.add_topic(name, reader.type_of(ch), _qos(ch),
                                 definition=sch.data if sch is not None else None)
            qos = {dv.TF_TOPIC: TF_QOS, dv.MARKERS_TOPIC: MARKERS_QOS}
            for t in new:
                writer.add_topic(t, dv.TYPES[t], [qos.get(t, LATCHED_QOS)],
                                 definition=dv.definition(dv.TYPES[t]))
            _copy(reader, writer, d, new, latched, report)
        finally:
            writer.close()
    os.replace(tmp, out)
    return report


def _copy(reader: BagReader, writer: BagWriter, d: dv.Derived, new: list[str],
          latched: dict[str, bytes], report: EnrichReport) -> None:
    """Copy every message; add the latched channels at the first log time and /tf,
    /wheel_markers after each /odom."""
    inputs = set(d.inputs[dv.MARKERS_TOPIC])
    latched_done = False

    def add(topic: str, data: bytes | None, log_time: int) -> None:
        if data is not None and topic in new:
            writer.write(topic, data, log_time)
            report.added[topic] = report.added.get(topic, 0) + 1

    def skip(topic: str) -> None:
        report.skipped[topic] = report.skipped.get(topic, 0) + 1

    for m in reader.messages():
        writer.write(m.channel.topic, m.data, m.log_time, m.publish_time)
        report.copied += 1
        if not latched_done:
            latched_done = True
            for topic, data in latched.items():
                add(topic, data, m.log_time)
        topic = m.channel.topic
        if topic not in inputs:
            continue
        try:
            msg: Any = reader.decoder(m.channel)(m.data)
            d.feed(topic, msg)
            if topic == "/odom":
                add(dv.TF_TOPIC, d.tf_message(), m.log_time)
                if dv.MARKERS_TOPIC in new:
                    add(dv.MARKERS_TOPIC, d.wheel_markers_message(), m.log_time)
        except (DecodeError, FrameError, SceneError, TFCodecError, KeyError, TypeError):
            skip(topic)


__all__ = ["BagError", "EnrichError", "EnrichReport", "default_output", "enrich",
           "rover_for_bag"]
