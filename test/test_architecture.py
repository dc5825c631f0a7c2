"""The layer order of docs/architecture.md, enforced on the imports of every module.

Each package may import only from its own layer or the layers below it (imports
inside functions count too), and some layers may not import rclpy or pybullet at
all.  Modules stay small: none over 480 lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Layers, bottom first: (name, module prefixes).  A module may import its own
#: layer and those listed before it.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("base", ("slipctl.paths", "slipctl.docsgen", "slipctl.domains", "slipctl.__init__")),
    ("core", ("slipctl.core",)),
    ("ros", ("slipctl.ros",)),
    ("bag", ("slipctl.bag",)),
    ("sim", ("sim_bridge",)),
    ("nodes", ("slipctl.nodes",)),
    ("tools", ("slipctl.foxglove",)),
    ("experiments", ("slipctl.experiments",)),
    ("cli", ("slipctl.cli", "slipctl.__main__")),
]
#: Modules that must import neither rclpy (nor message packages) nor pybullet.
PURE = ("slipctl.core", "slipctl.paths", "slipctl.bag.container", "slipctl.bag.decoding",
        "slipctl.bag.analysis", "sim_bridge.terrain", "sim_bridge.contact", "sim_bridge.state",
        "sim_bridge.config", "sim_bridge.urdf")
#: Modules that must not import pybullet (they run beside a real rover, or build
#: messages from simulator records only).
NO_PYBULLET = ("slipctl.ros", "slipctl.nodes", "slipctl.bag", "slipctl.foxglove",
               "sim_bridge.messages")
ROS_PACKAGES = ("rclpy", "std_msgs", "sensor_msgs", "nav_msgs", "geometry_msgs",
                "builtin_interfaces", "rosgraph_msgs", "rcl_interfaces", "std_srvs",
                "visualization_msgs", "tf2_msgs")
MAX_LINES = 480


def modules() -> dict[str, Path]:
    out = {}
    for pkg in ("slipctl", "sim_bridge"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            name = ".".join(rel.parts)
            out[name.removesuffix(".__init__") if name.endswith(".__init__") and
                name.count(".") > 1 else name] = path
    return out


def imports(path: Path) -> set[str]:
    """Every module ``path`` imports, anywhere in the file."""
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


def layer_of(module: str) -> int | None:
    for i, (_, prefixes) in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    return None


def under(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


MODULES = modules()


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_follow_the_layer_order(name: str) -> None:
    mine = layer_of(name)
    assert mine is not None, f"{name} belongs to no layer of docs/architecture.md"
    bad = []
    for imp in imports(MODULES[name]):
        theirs = layer_of(imp)
        if theirs is not None and theirs > mine:
            bad.append(f"{imp} ({LAYERS[theirs][0]})")
    assert not bad, f"{name} ({LAYERS[mine][0]}) imports upwards: {bad}"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if under(n, PURE)))
def test_pure_modules_import_neither_rclpy_nor_pybullet(name: str) -> None:
    found = [i for i in imports(MODULES[name])
             if i.split(".")[0] in ROS_PACKAGES or i.split(".")[0] == "pybullet"]
    assert not found, f"{name} imports {found}"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if under(n, NO_PYBULLET)))
def test_controller_side_never_loads_pybullet(name: str) -> None:
    assert "pybullet" not in {i.split(".")[0] for i in imports(MODULES[name])}
    assert "sim_bridge.world" not in imports(MODULES[name])


def test_sim_bridge_and_bags_never_import_the_nodes() -> None:
    for name, path in MODULES.items():
        if under(name, ("sim_bridge", "slipctl.bag")):
            assert not [i for i in imports(path) if under(i, ("slipctl.nodes",))], name


@pytest.mark.parametrize("name", sorted(MODULES))
def test_modules_stay_small(name: str) -> None:
    lines = len(MODULES[name].read_text().splitlines())
    assert lines <= MAX_LINES, f"{name}: {lines} lines"


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    # the checker itself: a core module importing a node is caught
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from slipctl.nodes.controller import main\n")
    assert "slipctl.nodes.controller" in imports(f)
    assert layer_of("slipctl.nodes.controller") > layer_of("slipctl.core.control.pid")  # type: ignore[operator]
