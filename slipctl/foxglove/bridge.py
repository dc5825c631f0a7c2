"""``foxglove_bridge`` node: the ROS graph on a Foxglove WebSocket (``slipctl view``).

``ros2 run slipctl foxglove_bridge [--ros-args -p port:=8765 ...]``.  Every topic of
the graph (or of the ``topics`` allow-list) is advertised with its complete ``ros2msg``
definition as soon as discovery sees it (every ``discovery_period``) and forwarded as
the raw CDR bytes (raw subscriptions, nothing deserialized).  A ROS subscription
exists only while a client subscribes to the channel, so an idle bridge costs the
graph nothing.

Derived channels (``derive``, see :mod:`slipctl.foxglove.derived`): ``/tf`` and
``/wheel_markers`` from /odom, /joint_states, /sim/wheel_wrench/*, /sim/contact_normals
and /slip_estimator/slip (computed at most ``derived_rate`` times per wall second), and
the latched ``/tf_static``, ``/robot_description`` and ``/terrain/mesh``, sent again to
every new subscriber.  The terrain is the preset named by ``terrain`` (``auto``: the
``terrain`` and ``seed`` parameters of the running ``sim_bridge`` node; ``none``: no
terrain).  The rover is the one named by ``rover``: a rover file or a shipped rover's name
(docs/rovers.md), whose URDF is the /robot_description and whose every joint is in /tf,
from /joint_states by name (``auto``: the ``rover`` parameter of the running
``sim_bridge``, or the graph's latched /robot_description (a real rover's driver);
El-Dorado II until one of them tells, or when the simulator plays its default rover).  With
/clock in the graph (``use_clock``) messages carry simulation time and the clients are
told it, so the app's clock is the simulator's.

Parameters (``param_nodes``, the controller's four nodes by default): Foxglove's
Parameters panel lists and sets ``/NODE.NAME``, through the nodes' own parameter
services (:mod:`slipctl.foxglove.params`).  Teleop (``allow_control``, off by
default): clients may publish on ``control_topics`` only (``/cmd_vel``, a Twist); a
client that leaves or is silent for ``input_timeout`` leaves a zero Twist
(:mod:`slipctl.foxglove.control`).  The protocol has no authentication: listen on
loopback (the default ``host``) or reach it through an SSH tunnel.

Malformed input on a topic is dropped with a throttled warning; it never stops the
bridge.  See docs/foxglove.md.
"""

from __future__ import annotations

import struct
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from slipctl.bag.decoding import msgdefs
from slipctl.bag.decoding.decode import DecodeError, decoder_for
from slipctl.bag.recording import adapt_qos, offered
from slipctl.core import stamps
from slipctl.core.terrain.heightfield import Heightfield, load_terrain
from slipctl.core.validation import ParameterError
from slipctl.foxglove import derived as dv
from slipctl.foxglove.bridge_params import param_specs
from slipctl.foxglove.control import (
    ClientControl,
    ControlSpecError,
    exposure_warning,
    parse_topics,
)
from slipctl.foxglove.frames import FrameError
from slipctl.foxglove.params import ParameterBroker
from slipctl.foxglove.rover_tree import (
    RoverSpecError,
    RoverTree,
    load_view_rover,
    tree_from_urdf_text,
)
from slipctl.foxglove.scene import SceneError
from slipctl.foxglove.server import FoxgloveServer, ServerError
from slipctl.foxglove.tfmsg import TFCodecError
from slipctl.ros.entry import run_nodes
from slipctl.ros.msgtypes import message_class
from slipctl.ros.paramspec import NodeParameterError, declare_parameters

SIM_NODE = "sim_bridge"
#: Longest watchdog period [s] of client publishing (the silence check).
WATCHDOG_PERIOD = 0.05
_CLOCK = struct.Struct("<iI")


class FoxgloveBridge(Node):
    """Serves the ROS graph to Foxglove over a WebSocket; see the module docstring.

    Raises NodeParameterError when a parameter is out of range or the server cannot
    bind its address.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("foxglove_bridge", **kwargs)
        self.settings = declare_parameters(self, param_specs(), on_change=self._on_change)
        self.selection = {t for t in self.settings["topics"] if t}
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # woken from the SDK threads (Timer.reset), cancelled when there is nothing to do
        self._wake_timer = self.create_timer(0.002, self._on_wake, clock=steady)
        self._wake_timer.cancel()
        self.params: ParameterBroker | None = None
        self.control: ClientControl | None = None
        self.watchdog_period = min(WATCHDOG_PERIOD, float(self.settings["input_timeout"]) / 2)
        nodes = [n for n in self.settings["param_nodes"] if n.strip("/ ")]
        if nodes:
            self.params = ParameterBroker(
                self, nodes, self._publish_parameters,
                self._error_status, self._wake_timer.reset)
        if self.settings["allow_control"]:
            try:
                allowed = parse_topics(self.settings["control_topics"])
            except ControlSpecError as exc:
                raise NodeParameterError(f"foxglove_bridge: {exc}") from None
            self.control = ClientControl(self, allowed, float(self.settings["input_timeout"]),
                                         self._status,
                                         self._wake_timer.reset)
            self._watchdog = self.create_timer(self.watchdog_period, self.control.watchdog,
                                               clock=steady)
        try:
            self.server = FoxgloveServer(self.settings["host"], int(self.settings["port"]),
                                         params=self.params, control=self.control,
                                         assets=self._asset)
        except ServerError as exc:
            raise NodeParameterError(f"foxglove_bridge: {exc}") from None
        spec = str(self.settings["rover"])
        try:
            rover = load_view_rover(None if spec == "auto" else spec, keep_package=True)
        except RoverSpecError as exc:
            raise NodeParameterError(f"foxglove_bridge: parameter 'rover' = {spec!r}: "
                                     f"{exc}") from None
        self.derived = dv.Derived(rover, None, float(self.settings["terrain_step"]),
                                  float(self.settings["force_scale"]))
        self._types: dict[str, str] = {}          # advertised graph topic -> type
        self._subs: dict[str, Any] = {}           # ROS topic -> raw subscription
        self._decoders: dict[str, Callable[[bytes], dict[str, Any]]] = {}
        self._latched: dict[str, bytes] = {}
        self._skipped: set[str] = set()
        self._clock_ns: int | None = None
        self._last_time_broadcast = 0.0
        self._last_derived = 0.0
        self._dropped = 0
        self._param_client: AsyncParameterClient | None = None
        self._terrain_future: Any = None
        if self.settings["derive"]:
            self._start_derived()
        self.discover()
        self._discovery = self.create_timer(float(self.settings["discovery_period"]), self.discover)
        self._sync_timer = self.create_timer(0.1, self.sync)
        self.get_logger().info(
            f"Foxglove WebSocket on ws://{self.settings['host']}:{self.server.port} "
            f"(subprotocol foxglove.sdk.v1), offering "
            f"{'all topics' if not self.selection else sorted(self.selection)}"
            + (f"; clients may publish {sorted(self.control.allowed)}" if self.control
               else "") + (f"; parameters of {', '.join(nodes)}" if nodes else ""))
        warning = exposure_warning(str(self.settings["host"]), self.server.port,
                                   self.control is not None, nodes)
        if warning is not None:
            self.get_logger().warning(warning)

    def _asset(self, uri: str) -> bytes | None:
        """A client's fetchAsset (SDK thread): the drawn rover's mesh ``uri``, only."""
        derived = getattr(self, "derived", None)
        return None if derived is None else derived.frames.asset(uri)

    # the server is made after the handlers that use it
    def _publish_parameters(self, params: list[Any]) -> None:
        self.server.publish_parameters(params)

    def _error_status(self, message: str) -> None:
        self.server.status("error", message)

    def _status(self, level: str, message: str) -> None:
        self.server.status(level, message)

    def _on_wake(self) -> None:
        """Handle what the SDK threads queued (parameter sets, client messages)."""
        self._wake_timer.cancel()
        if self.control is not None:
            self.control.process()
        if self.params is not None:
            self.params.process()
            if self.params.busy:            # waiting for a node's answer: look again
                self._wake_timer.reset()

    # ------------------------------------------------------------------ params
    def _on_change(self, changed: dict[str, Any]) -> None:
        self.settings.update(changed)
        if "discovery_period" in changed:
            self._discovery.cancel()
            self._discovery = self.create_timer(float(changed["discovery_period"]),
                                                self.discover)
        if "force_scale" in changed:
            self.derived.force_scale = float(changed["force_scale"])

    @property
    def port(self) -> int:
        """The WebSocket port."""
        return self.server.port

    # ----------------------------------------------------------------- derived
    def _start_derived(self) -> None:
        name = str(self.settings["terrain"])
        # all derived channels at once, before any client connects (the terrain's data
        # may come later, terrain = auto); with no terrain, only those it can fill
        for topic in dv.TYPES if name != "none" else dv.STREAMED:
            self._advertise_derived(topic)
        self._publish_latched()
        if name == "auto" or self.settings["rover"] == "auto":
            self._param_client = AsyncParameterClient(self, SIM_NODE)
        if name not in ("auto", "none"):
            seed = int(self.settings["seed"])
            self._use_terrain(name, None if seed < 0 else seed)

    def _use_terrain(self, name: str, seed: int | None) -> None:
        try:
            hf: Heightfield = load_terrain(name, seed)
        except ParameterError as exc:
            self.get_logger().warning(f"no terrain mesh: {exc}")
            return
        self.derived.terrain = hf
        self._publish_latched()
        self.get_logger().info(f"terrain {name} (seed {seed if seed is not None else '-'}) "
                               f"on {dv.TERRAIN_TOPIC}")

    def _advertise_derived(self, topic: str) -> None:
        self.server.advertise(topic, dv.TYPES[topic], dv.definition(dv.TYPES[topic]))

    def _publish_latched(self) -> None:
        """(Re)send every latched channel the derived state can fill; kept for new
        subscribers."""
        for topic, data in self.derived.latched_messages().items():
            self._advertise_derived(topic)
            self._latched[topic] = data
            self.server.log(topic, data, self._now())

    def _use_rover(self, rover: RoverTree) -> None:
        """Draw ``rover`` from now on (its description and fixed joints re-sent)."""
        self.derived = dv.Derived(rover, self.derived.terrain, self.derived.terrain_step,
                                  self.derived.force_scale)
        self._publish_latched()
        self.get_logger().info(f"rover {rover.name}: {rover.n_wheels} wheels, joints "
                               + ", ".join(rover.joints))

    def _follow_description(self, type_name: str) -> None:
        """rover = auto: draw the rover of the graph's /robot_description (a driver's,
        robot_state_publisher's), latched, each time it is published."""
        if type_name != "std_msgs/msg/String":
            return
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

        def on_description(msg: String) -> None:
            if msg.data == self.derived.frames.urdf:
                return
            try:
                self._use_rover(tree_from_urdf_text(
                    msg.data, f"the graph's {dv.DESCRIPTION_TOPIC}", keep_package=True))
            except RoverSpecError as exc:
                self.get_logger().warning(f"rover not drawn: {exc}")

        self._description_sub = self.create_subscription(String, dv.DESCRIPTION_TOPIC,
                                                         on_description, qos)

    def _poll_sim(self) -> None:
        """terrain or rover = auto: ask the sim_bridge node for its terrain, seed and
        rover."""
        client = self._param_client
        if client is None:
            return
        fut = self._terrain_future
        if fut is None:
            if client.services_are_ready():
                self._terrain_future = client.get_parameters(["terrain", "seed", "rover"])
            return
        if not fut.done():
            return
        self._param_client, self._terrain_future = None, None
        values = getattr(fut.result(), "values", None) or []
        if self.settings["rover"] == "auto" and len(values) == 3 and values[2].string_value:
            spec = values[2].string_value
            try:
                self._use_rover(load_view_rover(spec, keep_package=True))
            except RoverSpecError as exc:
                self.get_logger().warning(f"{SIM_NODE}'s rover not drawn: {exc}")
        if self.settings["terrain"] != "auto":
            return
        if len(values) < 2 or not values[0].string_value:
            self.get_logger().warning(f"{SIM_NODE} did not tell its terrain; no terrain mesh")
            return
        seed = int(values[1].integer_value)
        self._use_terrain(values[0].string_value, None if seed < 0 else seed)

    # ---------------------------------------------------------------- discovery
    def discover(self) -> None:
        """Advertise graph topics that appeared; drop those whose publishers all left;
        load the parameters of named nodes that appeared."""
        if self.params is not None:
            self.params.discover(set(self.get_node_names()))
            self.params.process()
        present: dict[str, str] = {}
        for topic, types in self.get_topic_names_and_types():
            if self.selection and topic not in self.selection:
                continue
            if not self.selection and any(part.startswith("_") for part in topic.split("/")):
                continue
            if self.count_publishers(topic) == 0:
                continue
            present[topic] = types[0]
        for topic, type_name in present.items():
            if topic in self._types or topic in self._skipped:
                continue
            if self.settings["derive"] and topic in dv.TYPES:
                self._skipped.add(topic)
                self.get_logger().warning(f"{topic} is derived here; the graph's {topic} "
                                          "is not forwarded (set derive:=false to get it)")
                if topic == dv.DESCRIPTION_TOPIC and self.settings["rover"] == "auto":
                    self._follow_description(type_name)
                continue
            try:
                definition = msgdefs.full_definition(type_name)
                message_class(type_name)
            except (msgdefs.MessageDefinitionError, ImportError, AttributeError,
                    ValueError) as exc:
                self._skipped.add(topic)
                self.get_logger().warning(f"{topic} [{type_name}] not offered: {exc}")
                continue
            self._types[topic] = type_name
            self.server.advertise(topic, type_name, definition)
        for topic in [t for t in self._types if t not in present]:
            del self._types[topic]
            self.server.unadvertise(topic)
            self._unsubscribe(topic)

    # ------------------------------------------------------------ subscriptions
    def _wanted(self) -> set[str]:
        """ROS topics to subscribe: what clients watch, and the derived channels' inputs."""
        watched = self.server.subscribed()
        wanted = {t for t in watched if t in self._types}
        for out, inputs in self.derived.inputs.items():
            if out in watched:
                wanted.update(inputs)
        if wanted and self.settings["use_clock"]:
            wanted.add("/clock")
        return wanted

    def sync(self) -> None:
        """Match the ROS subscriptions to the clients' subscriptions; resend latched
        channels to new subscribers; pick up the terrain (``auto``)."""
        self._poll_sim()
        if self.params is not None:
            self.params.process()
        if self.control is None and self.server.take_new_clients():
            self.server.status("info", "slipctl view: watching only; teleop and the stop "
                               "button need slipctl view --allow-control",
                               "slipctl.control")
        for topic in self.server.take_new_subscriptions():
            data = self._latched.get(topic)
            if data is not None:
                self.server.log(topic, data, self._now())
        wanted = self._wanted()
        for topic in list(self._subs):
            if topic not in wanted:
                self._unsubscribe(topic)
        names = None
        for topic in wanted - self._subs.keys():
            if names is None:
                names = dict(self.get_topic_names_and_types())
            types = names.get(topic)
            if types:
                self._subscribe(topic, types[0])

    def _subscribe(self, topic: str, type_name: str) -> None:
        try:
            cls = message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            return
        pubs = self.get_publishers_info_by_topic(topic)
        if not pubs:
            return
        offers = [offered(p.qos_profile) for p in pubs]
        qos = adapt_qos(offers, int(self.settings["queue_depth"]))
        if not self.settings["reliable"] and qos.durability != DurabilityPolicy.TRANSIENT_LOCAL:
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        self._subs[topic] = self.create_subscription(cls, topic, self._callback(topic, type_name),
                                                     qos, raw=True)

    def _unsubscribe(self, topic: str) -> None:
        sub = self._subs.pop(topic, None)
        if sub is not None:
            self.destroy_subscription(sub)

    def _callback(self, topic: str, type_name: str) -> Callable[[bytes], None]:
        forward = topic in self._types
        log = self.server.log
        is_clock = topic == "/clock" and self.settings["use_clock"]

        def on_message(data: bytes) -> None:
            if is_clock:
                self._on_clock(data)
            if forward:
                log(topic, data, self._now())
            if topic in self.derived.inputs[dv.MARKERS_TOPIC]:
                self._feed(topic, type_name, data)

        return on_message

    # ------------------------------------------------------------------- time
    def _now(self) -> int:
        return self._clock_ns if self._clock_ns is not None else time.time_ns()

    def _on_clock(self, data: bytes) -> None:
        if len(data) < 12:
            return
        sec, nsec = _CLOCK.unpack_from(data, 4)
        self._clock_ns = stamps.to_ns(sec, nsec)
        wall = time.monotonic()
        if wall - self._last_time_broadcast >= 0.02:
            self._last_time_broadcast = wall
            self.server.broadcast_time(self._clock_ns)

    # ---------------------------------------------------------------- deriving
    def _feed(self, topic: str, type_name: str, data: bytes) -> None:
        dec = self._decoders.get(topic)
        try:
            if dec is None:
                dec = decoder_for(type_name, msgdefs.full_definition(type_name))
                self._decoders[topic] = dec
            self.derived.feed(topic, dec(data))
            if topic == "/odom":
                self._emit_derived()
        except (DecodeError, FrameError, SceneError, TFCodecError,
                msgdefs.MessageDefinitionError) as exc:
            self._dropped += 1
            self.get_logger().warning(f"{topic}: message dropped: {exc}",
                                      throttle_duration_sec=2.0)

    def _emit_derived(self) -> None:
        rate = float(self.settings["derived_rate"])
        wall = time.monotonic()
        if rate > 0.0 and wall - self._last_derived < 1.0 / rate:
            return
        self._last_derived = wall
        watched = self.server.subscribed()
        stamp = self.derived.pose_stamp_ns
        if dv.TF_TOPIC in watched:
            tf = self.derived.tf_message()
            if tf is not None:
                self.server.log(dv.TF_TOPIC, tf, stamp)
        if dv.MARKERS_TOPIC in watched:
            mk = self.derived.wheel_markers_message()
            if mk is not None:
                self.server.log(dv.MARKERS_TOPIC, mk, stamp)

    @property
    def dropped(self) -> int:
        """Input messages dropped as malformed."""
        return self._dropped

    # ---------------------------------------------------------------- lifetime
    def destroy_node(self) -> None:
        """Zero what clients were driving, stop the server, then destroy the node."""
        if self.control is not None:
            self.control.stop_all()
        self.server.stop()
        super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run slipctl foxglove_bridge [--ros-args ...]``: serve until Ctrl-C.

    Returns 0 on a normal end, 2 on a parameter error (one line, no traceback).
    """
    return run_nodes([FoxgloveBridge], args)


if __name__ == "__main__":
    sys.exit(main())
