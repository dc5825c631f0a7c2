"""The rover of a run (``RunSpec.rover``): its file, its model, its bag description.

A run's ``rover`` is a rover file (docs/rovers.md) or the name of a shipped one of
config/rovers/ (resolved by :func:`slipctl.core.rover.locate.rover_file_path`); None
is the default rover, El-Dorado II (config/rovers/eldorado2.yaml, the nodes' own
default: no ``rover`` parameter is set), the rover of every run before rover files,
whose results stay as they were.  The graph's nodes get the file's absolute
path as their ``rover`` parameter (:mod:`slipctl.experiments.engine.graph_params`);
the metrics read the run's bag with the file's description, so the wheels of the bag
are the rover's (:func:`bag_inputs`).
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path

from slipctl.bag.analysis.signals import BagInputs
from slipctl.core.offline.description import RoverDescription
from slipctl.core.offline.urdf_wheels import default_description
from slipctl.core.offline.urdf_wheels import rover_description as description_of
from slipctl.core.rover.locate import rover_file_path
from slipctl.core.rover.rover_file import RoverModel, load_rover_file

#: The runs' graph nodes that take the ``rover`` parameter.
ROVER_NODES = ("sim_bridge", "slip_estimator", "inverse_kinematics", "wheel_command_mux",
               "path_follower")


def rover_path(rover: str) -> Path:
    """The absolute path of the rover file ``rover`` names (a path or a shipped name)."""
    return rover_file_path(rover).resolve()


@lru_cache(maxsize=16)
def _model(path: Path, mtime_ns: int) -> RoverModel:
    return load_rover_file(path)


def rover_model(rover: str) -> RoverModel:
    """The model of the rover file ``rover`` names.

    Raises RoverFileError (a DomainError) naming the file and what is wrong with it.
    """
    path = rover_path(rover)
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        return load_rover_file(path)            # raises, naming the file
    return _model(path, stamp)


def rover_description(rover: str | None) -> RoverDescription:
    """The bag tools' description of the run's rover (None: the default rover's,
    El-Dorado II)."""
    return default_description() if rover is None else description_of(rover_model(rover))


def bag_inputs(rover: str | None) -> BagInputs:
    """How to read the bag of a run of ``rover`` (None: El-Dorado II): with the run's
    rover description, whatever /robot_description the bag holds (a run on another soil
    plays a copy of the rover file, whose URDF has no shearing radius)."""
    return BagInputs(description=rover_description(rover))


def rover_limits(rover: str) -> dict[str, float]:
    """The rover's own limits, which its runs' nodes get in place of the params files'
    El-Dorado II values: ``omega_max`` [rad/s] and ``t_max`` [N*m] of its wheel joints,
    ``steering_limit`` [rad] of its steering joints (pi/2 without steering), as the
    simulator reads them (:func:`sim_bridge.rover.sim_rover_from_model`)."""
    from sim_bridge.rover import sim_rover_from_model

    sr = sim_rover_from_model(rover_model(rover))
    return {"omega_max": float(sr.omega_max), "t_max": float(sr.t_max),
            "steering_limit": float(sr.steering_limit)}


def rover_argument(text: str) -> str:
    """What a ``--rover`` option's ``text`` puts in a run: the shipped rover's name for a
    file of config/rovers/ (given by name or by path: one run, one key, and a name that
    every host of a cluster resolves), else the file's absolute path.

    Raises RoverFileError naming the file when it is missing or not a good rover file.
    """
    from slipctl.core.rover.rover_file import RoverFileError
    from slipctl.paths import config_dir

    shipped = (config_dir() / "rovers").resolve()
    path = rover_path(text)
    if not path.is_file():
        names = ", ".join(sorted(p.stem for p in shipped.glob("*.yaml")))
        raise RoverFileError(f"rover {text!r}: no such file ({path}), nor a shipped rover "
                             f"of config/rovers/ ({names})")
    rover_model(text)
    if path.parent == shipped and path.suffix == ".yaml":
        return path.stem
    return str(path)


def refuse_unreachable(runs: Iterable[tuple[float, str | None]]) -> None:
    """Raise SpeedError (one line, ending ``use --v-d``) when a run's v_d [m/s] is above
    its rover's top speed (:mod:`slipctl.core.rover.top_speed`); ``runs``: (v_d, rover)
    pairs, rover None for the default rover (El-Dorado II).  Called before any run
    starts."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.core.rover.top_speed import SpeedError, unreachable

    by_rover: dict[str | None, set[float]] = {}
    for v_d, rover in runs:
        by_rover.setdefault(rover, set()).add(float(v_d))
    for rover, speeds in by_rover.items():
        problem = unreachable(sorted(speeds, reverse=True),
                              default_rover() if rover is None else rover_model(rover))
        if problem is not None:
            raise SpeedError(f"{problem}; use --v-d")
