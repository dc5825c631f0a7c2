"""The sim bridge's ROS parameters: what :class:`sim_bridge.node.SimBridgeNode` declares
(defaults from the simulated rover and the terrain presets; docs/interfaces.md is
generated from :func:`param_specs`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from sim_bridge.config import CONTACT_MODES, SimConfig, soil_patches
from sim_bridge.rover import SimRover, sim_rover
from slipctl.core.validation import ParameterError
from slipctl.ros.paramspec import NodeParameterError, ParamSpec, declare_parameters

MODES = ("lockstep", "realtime")


#: The rover the bridge plays: a rover file, or the default rover (El-Dorado II).
ROVER_SPEC = ParamSpec("rover", "", "rover file to simulate (docs/rovers.md; the shipped "
                       "ones are in config/rovers/); empty: El-Dorado II "
                       "(config/rovers/eldorado2.yaml)", read_only=True)


def _joint_spec(name: str, joints: tuple[str, ...], doc: str) -> ParamSpec:
    return ParamSpec(name, list(joints), doc, min_len=len(joints), max_len=len(joints),
                     read_only=True, unique=True)


def param_specs(rover: SimRover | None = None) -> list[ParamSpec]:
    """The bridge's ROS parameters (defaults from ``rover``, default El-Dorado II, and
    the terrain presets)."""
    rover = rover or sim_rover("")
    joints = [_joint_spec("wheel_joints", rover.wheel_joints,
                          "wheel joint names, command order; must be the rover's")]
    if rover.steering_joints:
        joints.append(_joint_spec("steering_joints", rover.steering_joints,
                                  "steering joint names, command order; must be the "
                                  "rover's"))
    return [
        ROVER_SPEC,
        ParamSpec("terrain", "flat", "terrain preset of config/terrains.yaml, optionally "
                  "with family parameters: bumped_unsymmetrical?h_scale=2&grade_deg=5 "
                  "(slipctl/core/terrain/family.py)", read_only=True),
        ParamSpec("soil_patches", "", "regions of the ground on other soils: a YAML list "
                  "of {x_from [m], x_to [m] (optional: no end), soil (a preset of "
                  "config/soils.yaml or a soil mapping)}, x along the track; the wheels "
                  "whose contact point is on one use its soil, /sim/soil_region says "
                  "which; empty: the rover's soil everywhere", read_only=True),
        ParamSpec("seed", -1, "random seed: random terrains and the odometry noise; "
                  "-1: the terrain preset's seed, noise seed 0", lo=-1, hi=2 ** 31 - 1,
                  read_only=True),
        ParamSpec("contact", "terramechanics", "wheel-soil contact: terramechanics, or "
                  "rigid (bare pybullet contact, for comparisons)", choices=CONTACT_MODES,
                  read_only=True),
        ParamSpec("physics_rate", 1000.0, "physics step rate [Hz]; a whole multiple of "
                  "control_rate", lo=100.0, hi=10000.0, read_only=True),
        ParamSpec("control_rate", 100.0, "publish / command period rate [Hz]", lo=1.0,
                  hi=1000.0, read_only=True),
        ParamSpec("t_max", rover.t_max, "wheel motor torque limit T_max [N*m] (Eq. 11)",
                  lo=0.01, hi=1000.0, read_only=True),
        ParamSpec("odom_noise_linear", 0.0, "std of the Gaussian noise on the /odom linear "
                  "velocity, per axis [m/s]; the position drifts by its integral", lo=0.0,
                  hi=1.0),
        ParamSpec("odom_noise_angular", 0.0, "std of the Gaussian noise on the /odom angular "
                  "velocity, per axis [rad/s]", lo=0.0, hi=1.0),
        ParamSpec("start_x", 0.0, "start position of base_link, x [m]", lo=-50.0, hi=50.0,
                  read_only=True),
        ParamSpec("start_y", 0.0, "start position of base_link, y [m]", lo=-50.0, hi=50.0,
                  read_only=True),
        ParamSpec("start_yaw", 0.0, "start heading [rad]", lo=-math.pi, hi=math.pi,
                  read_only=True),
        ParamSpec("mode", "lockstep", "lockstep: wait for each period's wheel command; "
                  "realtime: wall-clock pacing", choices=MODES),
        ParamSpec("rate_factor", 1.0, "realtime mode: wall-clock speed-up [-]", lo=0.01,
                  hi=100.0),
        ParamSpec("lockstep_timeout", 1.0, "lockstep mode: longest wait for a wheel command "
                  "[s of wall time], then step on with the held command", lo=0.001,
                  hi=60.0),
        ParamSpec("command_timeout", 0.5, "the wheels stop when the last valid wheel command "
                  "is older than this [s of simulated time] (the driver's hold, as "
                  "ros2_control's forward controllers hold a command)", lo=0.001,
                  hi=3600.0),
        ParamSpec("publish_truth", True, "publish the sim-only truth topics under /sim/"),
        ParamSpec("duration", 0.0, "run() stops after this much simulated time [s]; "
                  "0: until shut down", lo=0.0, hi=1e7),
        *joints,
    ]


def bridge_config(p: Mapping[str, Any]) -> tuple[SimConfig, SimRover, int]:
    """The world the parameters ``p`` describe, its rover and the physics steps per
    control period;
    NodeParameterError naming the parameter (the rover file, rates that are not whole
    multiples, joint names that are not the rover's)."""
    ratio = p["physics_rate"] / p["control_rate"]
    if abs(ratio - round(ratio)) > 1e-9:
        raise NodeParameterError(
            f"sim_bridge: physics_rate = {p['physics_rate']!r} Hz is not a whole multiple "
            f"of control_rate = {p['control_rate']!r} Hz")
    try:
        rover = sim_rover(p["rover"], t_max=float(p["t_max"]))
    except ParameterError as exc:
        raise NodeParameterError(f"sim_bridge: parameter 'rover' = {p['rover']!r}: {exc}"
                                 ) from exc
    for key, names in (("wheel_joints", rover.wheel_joints),
                       ("steering_joints", rover.steering_joints)):
        if key in p and list(p[key]) != list(names):
            raise NodeParameterError(
                f"sim_bridge: parameter '{key}' = {list(p[key])!r} is not allowed: must "
                f"be the simulated rover's joints {list(names)!r} (in that order)")
    seed = int(p["seed"])
    try:
        patches = soil_patches(str(p.get("soil_patches", "")))
    except ParameterError as exc:
        raise NodeParameterError(f"sim_bridge: parameter 'soil_patches': {exc}") from exc
    return SimConfig(terrain=p["terrain"], seed=None if seed < 0 else seed, rover=rover,
                     soil_patches=patches,
                     dt=1.0 / p["physics_rate"], contact=p["contact"],
                     start_x=p["start_x"], start_y=p["start_y"],
                     start_yaw=p["start_yaw"]), rover, round(ratio)


SIM_TIME = ("parameter 'use_sim_time' = True is not allowed: the bridge publishes /clock "
            "and must run on wall time (use_sim_time false)")


def declare_bridge_parameters(node: Node, on_change: Callable[[dict[str, Any]], None]
                              ) -> dict[str, Any]:
    """Declare the bridge's parameters on ``node`` (the rover first: it gives the other
    defaults) and refuse ``use_sim_time`` true, now and at run time; the values.
    NodeParameterError naming the parameter."""
    if node.get_parameter("use_sim_time").value:
        raise NodeParameterError(f"sim_bridge: {SIM_TIME}")
    path = declare_parameters(node, [ROVER_SPEC])["rover"]
    try:
        rest = [s for s in param_specs(sim_rover(path)) if s.name != ROVER_SPEC.name]
    except ParameterError as exc:
        raise NodeParameterError(f"sim_bridge: parameter 'rover' = {path!r}: {exc}"
                                 ) from exc
    values = {"rover": path, **declare_parameters(node, rest, on_change=on_change)}
    node.add_on_set_parameters_callback(_refuse_sim_time)
    return values


def _refuse_sim_time(params: list[Parameter]) -> SetParametersResult:
    bad = any(prm.name == "use_sim_time" and prm.value for prm in params)
    return SetParametersResult(successful=not bad, reason=SIM_TIME if bad else "")
