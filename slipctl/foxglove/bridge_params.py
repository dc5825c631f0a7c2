"""The ``foxglove_bridge`` node's ROS parameters (:mod:`slipctl.foxglove.bridge`)."""

from __future__ import annotations

from slipctl.core.terrain.heightfield import terrain_names
from slipctl.foxglove.control import DEFAULT_TOPICS
from slipctl.ros.paramspec import ParamSpec
from slipctl.ros.timeouts import INPUT_TIMEOUT

#: Nodes whose parameters are offered by default: the controller's.
CONTROLLER_NODES = ("slip_estimator", "inverse_kinematics", "velocity_compensator",
                    "wheel_command_mux")


def param_specs() -> list[ParamSpec]:
    """The bridge's ROS parameters."""
    return [
        ParamSpec("host", "127.0.0.1", "address the WebSocket server listens on",
                  read_only=True),
        ParamSpec("port", 8765, "WebSocket port (0: any free port)", lo=0, hi=65535,
                  read_only=True),
        ParamSpec("topics", [""], "topics to offer; [''] or []: all (except hidden ones)",
                  read_only=True),
        ParamSpec("discovery_period", 1.0, "topic discovery period [s]", lo=0.05, hi=60.0),
        ParamSpec("derive", True, "offer /tf, /tf_static, /robot_description, "
                  "/terrain/mesh and /wheel_markers computed here", read_only=True),
        ParamSpec("terrain", "auto", "terrain preset for /terrain/mesh: auto (the "
                  "sim_bridge node's), none, or a name of config/terrains.yaml",
                  choices=("auto", "none", *terrain_names()), read_only=True),
        ParamSpec("seed", -1, "random-terrain seed with an explicit terrain; -1: the "
                  "preset's", lo=-1, hi=2 ** 31 - 1, read_only=True),
        ParamSpec("rover", "auto", "rover drawn (robot_description, /tf): a rover file, a "
                  "shipped rover of config/rovers/ (rocker_bogie6), or auto (the "
                  "sim_bridge node's, or the graph's /robot_description; El-Dorado II "
                  "until one tells)", read_only=True),
        ParamSpec("terrain_step", 0.1, "terrain mesh vertex spacing [m]", lo=0.02, hi=1.0,
                  read_only=True),
        ParamSpec("force_scale", 0.002, "contact-force arrow length per newton [m/N]",
                  lo=0.0, hi=1.0),
        ParamSpec("derived_rate", 30.0, "most /tf and /wheel_markers messages per second "
                  "of wall time; 0: one per /odom", lo=0.0, hi=10000.0),
        ParamSpec("use_clock", True, "stamp messages with /clock (simulation) time and "
                  "broadcast it to the clients, when /clock is in the graph",
                  read_only=True),
        ParamSpec("reliable", False, "subscribe reliable where the publishers offer it; "
                  "false: best effort (cheaper for the publishers; latched topics are "
                  "always subscribed reliable, transient local)", read_only=True),
        ParamSpec("queue_depth", 10, "subscription history depth [messages]", lo=1,
                  hi=10000, read_only=True),
        ParamSpec("param_nodes", list(CONTROLLER_NODES), "nodes whose parameters clients "
                  "may list and set (as /NODE.NAME); [''] or []: none", read_only=True),
        ParamSpec("allow_control", False, "let clients publish on control_topics "
                  "(teleop, the stop button); false: client publishing is refused",
                  read_only=True),
        ParamSpec("control_topics", list(DEFAULT_TOPICS), "topics clients may publish "
                  "on, each TOPIC (a geometry_msgs/msg/Twist) or TOPIC:pkg/msg/Type",
                  read_only=True),
        ParamSpec("input_timeout", INPUT_TIMEOUT, "a client's Twist channel silent this "
                  "long gets one zero Twist [s] (wall clock)", lo=0.01, hi=10.0,
                  read_only=True),
    ]
