"""Parameter tables of the nodes, generated from their ParamSpecs (the one source).

``python -m slipctl.cli.paramdocs`` prints the tables; ``--write`` replaces the
``parameters`` section of docs/interfaces.md with them (used when the docs are
regenerated; a test checks that the committed section is current).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from slipctl.ros.paramspec import ParamSpec, plain

#: Node name -> module whose ``param_specs()`` lists its parameters.
NODES = {
    "slip_estimator": "slipctl.nodes.slip_estimator",
    "soil_estimator": "slipctl.nodes.soil_estimator",
    "inverse_kinematics": "slipctl.nodes.inverse_kinematics",
    "velocity_compensator": "slipctl.nodes.velocity_compensator",
    "wheel_command_mux": "slipctl.nodes.wheel_command_mux",
    "path_follower": "slipctl.nodes.path_follower",
    "sim_bridge": "sim_bridge.params",
}
SECTION = "parameters"
#: The document holding the tables (in the source tree).
DOC = Path(__file__).resolve().parents[2] / "docs" / "interfaces.md"


#: The managed (lifecycle) nodes: they declare ``managed`` too (slipctl.ros.managed).
MANAGED_NODES = ("slip_estimator", "inverse_kinematics", "velocity_compensator",
                 "wheel_command_mux")


def node_specs(node: str) -> list[ParamSpec]:
    """The ParamSpecs node ``node`` declares (defaults from the default rover)."""
    module = importlib.import_module(NODES[node])
    specs: Callable[[], list[ParamSpec]] = module.param_specs
    if node in MANAGED_NODES:
        from slipctl.ros.managed import MANAGED

        return [*specs(), MANAGED]
    return specs()


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def table(specs: Sequence[ParamSpec]) -> str:
    """A Markdown table of ``specs``: name, default, allowed values, description."""
    rows = ["| parameter | default | allowed | description |", "|---|---|---|---|"]
    for s in specs:
        allowed = s.allowed() + (", read-only" if s.read_only else "")
        rows.append(f"| `{s.name}` | `{_cell(plain(s.default))}` | {_cell(allowed)} | "
                    f"{_cell(s.description)} |")
    return "\n".join(rows)


def markdown() -> str:
    """Every node's table, under a heading each."""
    parts = ["## Parameters\n",
             "Generated from the nodes' parameter specs (`python -m slipctl.cli.paramdocs "
             "--write`); `ros2 param describe` shows the same descriptors. Every node also "
             "has ROS's `use_sim_time`."]
    for node in NODES:
        parts.append(f"\n### `{node}`\n\n{table(node_specs(node))}")
    return "\n".join(parts) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Print the tables, or ``--write`` them into docs/interfaces.md."""
    ap = argparse.ArgumentParser(prog="python -m slipctl.cli.paramdocs",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true",
                    help="replace the parameters section of docs/interfaces.md")
    ns = ap.parse_args(argv)
    text = markdown()
    if ns.write:
        from slipctl.docsgen import update_section

        path = DOC
        update_section(path, SECTION, text)
        print(f"wrote the {SECTION} section of {path}", file=sys.stderr)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
