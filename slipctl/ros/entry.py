"""Process entry for the rclpy executables: executors, the spin loop, exit codes."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from slipctl.core.rover.params import ParameterError
from slipctl.ros.paramspec import NodeParameterError
from slipctl.ros.sim_clock import share_sim_clock


def make_executor(kind: str = "events", context: Any = None) -> Executor:
    """An executor by name: ``events`` (rclpy.experimental.EventsExecutor) or ``single``.

    Raises ValueError for another name.
    """
    k = kind.lower()
    if k == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if k == "single":
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor {kind!r} is not one of: events, single")


def spin_until_shutdown(executor: Executor, context: Any = None, period: float = 0.1) -> None:
    """Spin until the context shuts down (Ctrl-C, SIGTERM, rclpy.shutdown()).

    ``EventsExecutor.spin()`` in these wheels never returns to Python, so SIGINT
    and SIGTERM would go unnoticed; bounded ``spin_once`` calls let rclpy's signal
    handling end the loop (ExternalShutdownException) within ``period`` [s].
    """
    while rclpy.ok(context=context):
        executor.spin_once(timeout_sec=period)


def _program(args: Sequence[str]) -> str:
    return Path(args[0]).name if args else "slipctl"


def check_ros_arguments(args: Sequence[str]) -> str | None:
    """The first problem with the ``--params-file`` files of ``args``, or None.

    rcl refuses a missing or malformed params file with an RCLError whose text
    points into rcl's own sources; this names the file and the YAML problem instead.
    """
    files = [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]
    for f in files:
        path = Path(f)
        if not path.is_file():
            return f"params file {f} does not exist"
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, UnicodeDecodeError) as exc:
            return f"cannot read params file {f}: {exc}"
        except yaml.YAMLError as exc:
            return f"params file {f} is not valid YAML: {' '.join(str(exc).split())}"
        if data is not None and not isinstance(data, dict):
            return (f"params file {f} must map node names to 'ros__parameters:', "
                    f"got {type(data).__name__}")
    return None


def run_nodes(factories: Sequence[Callable[[], Node]], args: Sequence[str] | None = None,
              executor_kind: str | None = None,
              spin: Callable[[Executor, list[Node]], object] | None = None) -> int:
    """Entry-point body: init rclpy, build the nodes, spin them on one executor.

    ``spin(executor, nodes)`` replaces the default spin-until-shutdown loop (the sim
    bridge drives its own loop).  Returns the process exit code: 0 on Ctrl-C /
    shutdown or when ``spin`` returns, 2 on bad arguments, a bad params file or a
    refused parameter (printed as one line naming the problem, no traceback).
    """
    argv = list(args) if args is not None else list(sys.argv)
    prog = _program(argv)
    problem = check_ros_arguments(argv)
    if problem is not None:
        print(f"{prog}: error: {problem}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv)
    except RCLError as exc:
        text = str(exc).split(", at ")[0]
        print(f"{prog}: error: {text}", file=sys.stderr)
        return 2
    nodes: list[Node] = []
    executor = make_executor(executor_kind or os.environ.get("SLIPCTL_EXECUTOR", "events"))
    try:
        for factory in factories:
            nodes.append(factory())
        share_sim_clock(nodes)
        for node in nodes:
            executor.add_node(node)
        if spin is None:
            spin_until_shutdown(executor)
        else:
            spin(executor, nodes)
    except (NodeParameterError, ParameterError) as exc:
        print(f"error: {exc}", file=sys.stderr)          # the message names the node
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
