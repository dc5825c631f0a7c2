"""The experiment graph's ROS parameters: the params files of config/, then the run's own.

One source for every node parameter of a closed-loop run, in this order (later wins):

1. ``config/sim_bridge.yaml`` and ``config/controller.yaml``, the params files the
   executables are documented with;
2. ``config/experiment.yaml``, what the lockstep experiment graph needs on top of them
   (each entry says why);
3. what the run is (:class:`~slipctl.experiments.engine.spec.RunSpec`): terrain, seed, start,
   odometry noise, method, v_d and the path length; and, for a run of a rover file,
   ``rover`` on the sim bridge and the controller nodes
   (:data:`~slipctl.experiments.engine.rover.ROVER_NODES`) with the rover's own limits
   (``t_max``, ``omega_max``, ``steering_limit``) over the params files' El-Dorado II
   values;
4. the run's ``overrides`` (``node_name.parameter`` pairs).

:func:`read_params_file` reads the ROS params-file form (``node: ros__parameters:
{name: value}``; ``/node`` and the ``/**`` wildcard are understood), nothing more.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml
from rclpy.parameter import Parameter

from slipctl.core.errors import DomainError
from slipctl.experiments.engine.spec import RunSpec
from slipctl.paths import config_dir

#: libyaml's safe loader where PyYAML has it (the same documents, ~10x faster:
#: config files are read at every run's start), else PyYAML's own.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

#: The params files every experiment graph starts from, in order.
PARAMS_FILES = ("sim_bridge.yaml", "controller.yaml", "experiment.yaml")
WILDCARD = "/**"
NodeParams = dict[str, dict[str, Any]]


class ParamsFileError(DomainError):
    """A params file is unreadable or not of the ``node: ros__parameters:`` form."""


def read_params_file(path: str | Path) -> NodeParams:
    """``{node_name: {parameter: value}}`` of a ROS params file.

    Leading slashes of node names are dropped (``/sim_bridge`` is ``sim_bridge``);
    the wildcard ``/**`` stays as it is.  Raises ParamsFileError naming the file and
    the entry that is not of the params-file form.
    """
    p = Path(path)
    try:
        data = yaml.load(p.read_text(), Loader=_YAML_LOADER)
    except (OSError, yaml.YAMLError) as exc:
        raise ParamsFileError(f"cannot read params file {p}: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ParamsFileError(f"{p}: top level must map node names to ros__parameters")
    out: NodeParams = {}
    for node, body in data.items():
        if not isinstance(node, str) or not isinstance(body, Mapping) \
                or set(body) != {"ros__parameters"} \
                or not isinstance(body["ros__parameters"], Mapping):
            raise ParamsFileError(f"{p}: entry {node!r} is not 'NODE: ros__parameters: "
                                  "{name: value}'")
        name = node if node == WILDCARD else node.lstrip("/")
        params = out.setdefault(name, {})
        for key, value in body["ros__parameters"].items():
            if not isinstance(key, str):
                raise ParamsFileError(f"{p}: {node}: parameter name {key!r} is not a string")
            params[key] = value
    return out


def merge(layers: Iterable[NodeParams]) -> NodeParams:
    """The layers merged per node, later layers winning parameter by parameter.

    A whole number replacing a floating-point value becomes a float (``kd: 0`` for the
    params file's ``kd: 2.0``), since ROS refuses an integer for a double parameter.
    """
    out: NodeParams = {}
    for layer in layers:
        for node, params in layer.items():
            target = out.setdefault(node, {})
            for key, value in params.items():
                old = target.get(key)
                widen = isinstance(old, float) and isinstance(value, int) \
                    and not isinstance(value, bool)
                target[key] = float(value) if widen else value
    return out


def run_layer(spec: RunSpec, rover_file: str | None = None) -> NodeParams:
    """The parameters that say what ``spec`` is (layer 3).

    ``rover_file``: the rover file the nodes read (default: the one ``spec.rover``
    names, as an absolute path, none for the default rover; a run on another soil
    passes its copy, :func:`slipctl.experiments.engine.soil.run_config`).
    """
    out: NodeParams = {
        "sim_bridge": {"terrain": spec.terrain,
                       "seed": -1 if spec.seed is None else int(spec.seed),
                       "start_x": float(spec.start_x),
                       "odom_noise_linear": float(spec.odom_noise)},
    }
    if spec.method != "RATIO":
        out["wheel_command_mux"] = {"method": spec.method}
        out["path_follower"] = {"speed": float(spec.v_d),
                                "path_length": float(spec.x_end - spec.start_x + 1.0)}
    if spec.rover is not None:
        _rover_layer(out, spec, rover_file)
    elif rover_file is not None:
        # the default rover on another soil (slipctl.experiments.engine.soil): the
        # simulator plays the copy naming it; the controller nodes, which read no soil,
        # keep their default rover (the same URDF)
        out["sim_bridge"]["rover"] = rover_file
    return out


def _rover_layer(out: NodeParams, spec: RunSpec, rover_file: str | None) -> None:
    """``rover`` on every node that takes it, and the rover's limits where the params
    files give El-Dorado II's (config/sim_bridge.yaml ``t_max``, config/controller.yaml
    ``omega_max`` and ``steering_limit``)."""
    from slipctl.experiments.engine.rover import ROVER_NODES, rover_limits, rover_path

    assert spec.rover is not None
    path = rover_file or str(rover_path(spec.rover))
    limits = rover_limits(spec.rover)
    controller = spec.method != "RATIO"
    for node in ROVER_NODES:
        if node == "sim_bridge" or controller:
            out.setdefault(node, {})["rover"] = path
    out["sim_bridge"]["t_max"] = limits["t_max"]
    if controller:
        out["inverse_kinematics"]["steering_limit"] = limits["steering_limit"]
        out["wheel_command_mux"].update(omega_max=limits["omega_max"],
                                        steering_limit=limits["steering_limit"])


def override_layer(spec: RunSpec) -> NodeParams:
    """The run's ``overrides`` as a layer (4)."""
    out: NodeParams = {}
    for key, value in spec.overrides:
        node, param = key.split(".")
        out.setdefault(node, {})[param] = list(value) if isinstance(value, tuple) else value
    return out


def graph_parameters(spec: RunSpec, config: Path | None = None,
                     rover_file: str | None = None) -> NodeParams:
    """Every node parameter of ``spec``'s graph: the params files, the run, its overrides.

    ``rover_file``: see :func:`run_layer`.  Raises RoverFileError for a bad rover file.
    """
    folder = config or config_dir()
    files = [read_params_file(folder / name) for name in PARAMS_FILES
             if (folder / name).is_file()]
    return merge([*files, run_layer(spec, rover_file), override_layer(spec)])


def node_overrides(params: NodeParams, node: str) -> list[Parameter]:
    """``parameter_overrides`` for node ``node``: the wildcard's, then its own."""
    values = {**params.get(WILDCARD, {}), **params.get(node, {})}
    return [Parameter(k, value=list(v) if isinstance(v, tuple) else v)
            for k, v in values.items()]
