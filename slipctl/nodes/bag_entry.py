"""The one command-line entry of the bag nodes (``recorder``, ``player``).

Both are a node whose ROS parameters mirror command-line options: the options are
parsed (ROS arguments removed), the ones given become parameter overrides, and the
node spins until SIGINT/SIGTERM or until it says it is finished (the player at the
end of its bag, the recorder after a failed write).  :class:`BagProgram` holds
what differs between them; ``parse_args``, ``overrides``, ``run`` and ``main`` are
written once.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter

from slipctl.ros.entry import run_nodes
from slipctl.ros.paramspec import ParamSpec


@dataclass(frozen=True)
class BagProgram:
    """One bag executable.

    Attributes
    ----------
    prog, description : str
        Program name and ``--help`` description.
    params : sequence of ParamSpec
        The node's parameters (listed in the ``--help`` epilog).
    add_arguments : callable
        Adds the options to an ``argparse.ArgumentParser`` (slipctl.bag.cliargs).
    options : sequence of str
        Options that set the parameter of the same name when given (lists as lists;
        an empty list counts as not given).
    negations : mapping of str to str
        ``--no-X`` flags (option name -> the boolean parameter they set false).
    node : callable
        Builds the node from ``parameter_overrides``.
    finished : callable
        Whether the node is done (ends the spin loop).
    failed : callable
        Whether the node failed (exit status 1 after a clean stop).
    executor : str
        ``events`` or ``single`` (slipctl.ros.entry.make_executor).
    """

    prog: str
    description: str
    params: Sequence[ParamSpec]
    add_arguments: Callable[[argparse.ArgumentParser], object]
    options: Sequence[str]
    node: Callable[..., Node]
    finished: Callable[[Any], bool]
    failed: Callable[[Any], bool] = lambda _node: False
    negations: Mapping[str, str] = field(default_factory=dict)
    executor: str = "events"

    def parse_args(self, argv: Sequence[str]) -> argparse.Namespace:
        """Command-line options (ROS arguments already removed; argv[0] is the program)."""
        ap = argparse.ArgumentParser(
            prog=self.prog, description=self.description,
            epilog="ROS parameters (--ros-args -p NAME:=VALUE): " + ", ".join(
                f"{s.name} ({s.description})" for s in self.params))
        self.add_arguments(ap)
        return ap.parse_args(list(argv[1:]))

    def overrides(self, ns: argparse.Namespace) -> list[Parameter]:
        """Parameter overrides from the command-line options that were given."""
        out = []
        for opt in self.options:
            v = getattr(ns, opt)
            if v is None or v == []:
                continue
            out.append(Parameter(opt, value=list(v) if isinstance(v, list | tuple) else v))
        for opt, name in self.negations.items():
            if getattr(ns, opt):
                out.append(Parameter(name, value=False))
        return out

    def run(self, ns: argparse.Namespace, args: Sequence[str] | None = None) -> int:
        """Run the node with parsed options until finished or stopped; the exit code
        (0 after a clean stop, 1 when the node failed, 2 on a parameter error)."""
        over = self.overrides(ns)
        holder: list[Node] = []

        def factory() -> Node:
            node = self.node(parameter_overrides=over)
            holder.append(node)
            return node

        code = run_nodes([factory], args=list(args) if args is not None else [self.prog],
                         executor_kind=self.executor,
                         until=lambda nodes: bool(nodes) and self.finished(nodes[0]))
        if code == 0 and holder and self.failed(holder[0]):
            return 1
        return code

    def main(self, argv: Sequence[str] | None = None) -> int:
        """Entry point of ``ros2 run slipctl PROG``."""
        from rclpy.utilities import remove_ros_args

        args = list(sys.argv if argv is None else argv)
        return self.run(self.parse_args(remove_ros_args(args)), args)
