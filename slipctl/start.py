"""The console scripts' entry: a stop asked for while a program is still starting.

Each executable first imports its module (rclpy, numpy, numba, pybullet: 1-3 s), and
only then does :func:`slipctl.ros.entry.run_nodes` take SIGINT and SIGTERM over.  A
Ctrl-C in that window used to end in Python's ``KeyboardInterrupt`` traceback, from
wherever the import happened to be.  The entry points of setup.py are therefore the
functions here: they import nothing heavy themselves, treat SIGINT and SIGTERM as
"stop now" while the program's module loads (nothing exists yet that needs a clean
shutdown: no node, no DDS participant, no file), and then hand over to the
program's own ``main``, whose handlers replace these.

A stop during start-up ends the process at once with the status a stop has once
running: 0 for the ROS executables (as :func:`~slipctl.ros.entry.run_nodes` returns
on a signal), 130 for the ``slipctl`` command line (as it returns on Ctrl-C).
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from collections.abc import Callable
from types import FrameType

#: The signals that ask a program to stop.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _exit_now(status: int, program: str) -> Callable[[int, FrameType | None], None]:
    def handler(signum: int, _frame: FrameType | None) -> None:
        sys.stderr.write(f"{program}: stopped by {signal.Signals(signum).name} while "
                         "starting\n")
        sys.stderr.flush()
        os._exit(status)        # nothing to clean up yet; an exception could be swallowed

    return handler


def skip_idl_generator() -> None:
    """Import ``rosidl_generator_py`` without its code generator.

    rclpy imports that package for the first message type's support (every node's
    parameter events), and its ``__init__`` also imports ``generate_py`` (lark,
    rosidl_parser, empy: 0.1-0.2 s here) for building message packages, which a
    running program never does; the package skips it quietly on an ImportError, so the
    generator's module is marked missing for that one import.  Nothing else changes:
    ``import_type_support`` is the same function."""
    generator = "rosidl_generator_py.generate_py_impl"
    if "rosidl_generator_py" in sys.modules or generator in sys.modules:
        return
    sys.modules[generator] = None  # type: ignore[assignment]
    try:
        importlib.import_module("rosidl_generator_py")
    except ImportError:
        pass                        # no ROS wheels: nothing to skip
    finally:
        del sys.modules[generator]


def start(module: str, program: str, stop_status: int = 0, restore: bool = False) -> int:
    """Import ``module`` with SIGINT/SIGTERM ending the process at once (status
    ``stop_status``, one line on stderr naming ``program`` and the signal), then return
    what its ``main()`` returns.

    The node executables' ``main`` (:func:`slipctl.ros.entry.run_nodes`) replaces the
    handlers itself, so they stay until it does (no window with Python's default);
    with ``restore`` (the command lines, which handle KeyboardInterrupt themselves and
    clean up partial output) Python's handlers are back before ``main`` runs.
    """
    handler = _exit_now(stop_status, program)
    previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    skip_idl_generator()
    main = importlib.import_module(module).main
    if restore:
        for sig, old in previous.items():
            signal.signal(sig, old)
    code: int = main()
    return code


def slipctl() -> int:
    """The ``slipctl`` command line."""
    return start("slipctl.cli.main", "slipctl", stop_status=130, restore=True)


def ros2() -> int:
    """The ``ros2`` front (slipctl.cli.ros2)."""
    return start("slipctl.cli.ros2", "ros2", stop_status=130, restore=True)


def controller() -> int:
    """``ros2 run slipctl controller``."""
    return start("slipctl.nodes.controller", "controller")


def slip_estimator() -> int:
    """``ros2 run slipctl slip_estimator``."""
    return start("slipctl.nodes.slip_estimator", "slip_estimator")


def soil_estimator() -> int:
    """``ros2 run slipctl soil_estimator``."""
    return start("slipctl.nodes.soil_estimator", "soil_estimator")


def inverse_kinematics() -> int:
    """``ros2 run slipctl inverse_kinematics``."""
    return start("slipctl.nodes.inverse_kinematics", "inverse_kinematics")


def velocity_compensator() -> int:
    """``ros2 run slipctl velocity_compensator``."""
    return start("slipctl.nodes.velocity_compensator", "velocity_compensator")


def wheel_command_mux() -> int:
    """``ros2 run slipctl wheel_command_mux``."""
    return start("slipctl.nodes.wheel_command_mux", "wheel_command_mux")


def path_follower() -> int:
    """``ros2 run slipctl path_follower``."""
    return start("slipctl.nodes.path_follower", "path_follower")


def recorder() -> int:
    """``ros2 run slipctl recorder``."""
    return start("slipctl.nodes.recorder", "recorder")


def player() -> int:
    """``ros2 run slipctl player``."""
    return start("slipctl.nodes.player", "player")


def sim_bridge() -> int:
    """``ros2 run slipctl sim_bridge``."""
    return start("sim_bridge.node", "sim_bridge")


def foxglove_bridge() -> int:
    """``ros2 run slipctl foxglove_bridge``."""
    return start("slipctl.foxglove.bridge", "foxglove_bridge")
