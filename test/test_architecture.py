"""The layer order of docs/architecture.md, enforced on the imports of every module.

Each package may import only from its own layer or the layers below it (imports
inside functions count too), and some layers may not import rclpy or pybullet at
all.  No two modules, and no two sub-packages of the core, import each other, directly
or round a circle.  docs/architecture.md's module list names every module of slipctl/
and sim_bridge/, and nothing else.  Size is ruff's concern (branches, arguments,
statements per function: pyproject.toml), not a line cap on a file; only a node file has
one (200 lines), to stay wiring.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Layers, bottom first: (name, module prefixes).  A module may import its own
#: layer and those listed before it.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("base", ("slipctl.paths", "slipctl.docsgen", "slipctl.domains", "slipctl.start",
              "slipctl.__init__")),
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
        "slipctl.bag.analysis", "sim_bridge.contact", "sim_bridge.state", "sim_bridge.config",
        "sim_bridge.meshes")
#: Modules that must not import pybullet (they run beside a real rover, or build
#: messages from simulator records only).
NO_PYBULLET = ("slipctl.ros", "slipctl.nodes", "slipctl.bag", "slipctl.foxglove",
               "sim_bridge.messages")
ROS_PACKAGES = ("rclpy", "std_msgs", "sensor_msgs", "nav_msgs", "geometry_msgs",
                "builtin_interfaces", "rosgraph_msgs", "rcl_interfaces", "std_srvs",
                "visualization_msgs", "tf2_msgs")


def modules() -> dict[str, Path]:
    out = {}
    for pkg in ("slipctl", "sim_bridge"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            name = ".".join(rel.parts)
            out[name.removesuffix(".__init__") if name.endswith(".__init__") and
                name.count(".") > 1 else name] = path
    return out


def imports(path: Path, known: Iterable[str] = ()) -> set[str]:
    """Every module ``path`` imports, anywhere in the file (inside functions too).

    ``from a.b import c`` counts as importing ``a.b`` and, when ``a.b.c`` is one of the
    ``known`` modules, ``a.b.c`` too.
    """
    known = set(known)
    tree = ast.parse(path.read_text())
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names
                       if f"{node.module}.{a.name}" in known)
    return out


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports (anywhere in its file)."""
    return {name: {i for i in imports(path, mods) if i in mods and i != name}
            for name, path in mods.items()}


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import circles of ``graph``: its strongly connected components of more than
    one module (Tarjan's algorithm, iterative), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph.get(nxt, ())))))
                elif nxt in on_stack:
                    low[v] = min(low[v], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def layer_of(module: str) -> int | None:
    for i, (_, prefixes) in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    return None


def under(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


MODULES = modules()


def upward(name: str, path: Path) -> list[str]:
    """The imports of module ``name`` (file ``path``) from a layer above its own."""
    mine = layer_of(name)
    assert mine is not None, f"{name} belongs to no layer of docs/architecture.md"
    bad = []
    for imp in imports(path):
        theirs = layer_of(imp)
        if theirs is not None and theirs > mine:
            bad.append(f"{imp} ({LAYERS[theirs][0]})")
    return bad


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_follow_the_layer_order(name: str) -> None:
    bad = upward(name, MODULES[name])
    assert not bad, f"{name} ({LAYERS[layer_of(name) or 0][0]}) imports upwards: {bad}"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if under(n, PURE)))
def test_pure_modules_import_neither_rclpy_nor_pybullet(name: str) -> None:
    found = [i for i in imports(MODULES[name])
             if i.split(".")[0] in ROS_PACKAGES or i.split(".")[0] == "pybullet"]
    assert not found, f"{name} imports {found}"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if under(n, NO_PYBULLET)))
def test_controller_side_never_loads_pybullet(name: str) -> None:
    assert "pybullet" not in {i.split(".")[0] for i in imports(MODULES[name])}
    assert "sim_bridge.world" not in imports(MODULES[name])


#: Import names of the packages requirements-dev.txt holds and requirements.txt does not:
#: the installed product must not need them.
TEST_ONLY = ("pytest", "hypothesis", "rosbags", "mcap_ros2", "websockets", "colcon_core")


def test_the_product_imports_no_test_only_package() -> None:
    runtime = (ROOT / "requirements.txt").read_text()
    assert "mcap-ros2-support" not in runtime        # only the tests read bags with it
    bad = {name: sorted(i for i in imports(path) if i.split(".")[0] in TEST_ONLY)
           for name, path in MODULES.items()}
    assert not {k: v for k, v in bad.items() if v}


def test_sim_bridge_and_bags_never_import_the_nodes() -> None:
    for name, path in MODULES.items():
        if under(name, ("sim_bridge", "slipctl.bag")):
            assert not [i for i in imports(path) if under(i, ("slipctl.nodes",))], name


#: A node reads as wiring (docs/architecture.md): it declares its parameters, converts
#: messages, calls the core and publishes; the logic lives in the core objects.
NODE_FILES = ("slipctl/nodes/*.py", "sim_bridge/node.py")
MAX_NODE_LINES = 200


def test_every_node_file_reads_as_wiring_within_200_lines() -> None:
    files = sorted({p for pattern in NODE_FILES for p in ROOT.glob(pattern)})
    assert len(files) >= 9                  # the six nodes, the entries, the bridge
    long = {str(p.relative_to(ROOT)): n for p in files
            if (n := len(p.read_text().splitlines())) > MAX_NODE_LINES}
    assert not long, (f"node files over {MAX_NODE_LINES} lines (move the logic into a core "
                      f"object): {long}")


def test_no_import_circles() -> None:
    found = circles(import_graph(MODULES))
    assert not found, f"import circles (imports inside functions count): {found}"


#: Modules whose imports of another core sub-package are left out of the circle check
#: (none since El-Dorado II's preset path, kinematics.tree and kinematics.inverse, went);
#: an entry of a module that is gone is ignored.
SUBPACKAGE_EXEMPT: tuple[str, ...] = ()


def core_subpackage(module: str, mods: dict[str, Path]) -> str | None:
    """The core sub-package of ``module`` (``slipctl.core.rover``), else None (a module
    beside the sub-packages, ``core.errors``, is none: every sub-package may use it)."""
    parts = module.split(".")
    if parts[:2] != ["slipctl", "core"] or len(parts) < 3:
        return None
    pkg = ".".join(parts[:3])
    return pkg if pkg in mods and mods[pkg].name == "__init__.py" else None


def subpackage_graph(mods: dict[str, Path],
                     exempt: tuple[str, ...] = ()) -> dict[str, set[str]]:
    """Core sub-package -> the other core sub-packages its modules import."""
    out: dict[str, set[str]] = {}
    for name, deps in import_graph(mods).items():
        mine = core_subpackage(name, mods)
        if mine is None:
            continue
        out.setdefault(mine, set())
        if name in exempt:
            continue
        for d in deps:
            theirs = core_subpackage(d, mods)
            if theirs is not None and theirs != mine:
                out[mine].add(theirs)
                out.setdefault(theirs, set())
    return out


def test_no_circles_between_core_subpackages() -> None:
    found = circles(subpackage_graph(MODULES, SUBPACKAGE_EXEMPT))
    assert not found, f"core sub-packages that import each other: {found}"


def _plant(tmp_path: Path, files: dict[str, str]) -> dict[str, Path]:
    mods = {}
    for name, text in files.items():
        f = tmp_path / (name.replace(".", "_") + ".py")
        f.write_text(text)
        mods[name] = f
    return mods


def test_the_checker_sees_a_planted_circle(tmp_path: Path) -> None:
    # a -> b at module level, b -> c inside a function, c -> a by "from pkg import a":
    # one circle of three, whatever the import's form
    mods = _plant(tmp_path, {
        "slipctl.core.a": "import slipctl.core.b\n",
        "slipctl.core.b": "def f():\n    from slipctl.core.c import g\n",
        "slipctl.core.c": "from slipctl.core import a\n",
        "slipctl.core.d": "import slipctl.core.a\n",
    })
    assert circles(import_graph(mods)) == [["slipctl.core.a", "slipctl.core.b",
                                            "slipctl.core.c"]]
    mods["slipctl.core.c"].write_text("import numpy\n")   # broken: no circle left
    assert circles(import_graph(mods)) == []


def test_the_checker_sees_a_planted_circle_between_core_subpackages(tmp_path: Path) -> None:
    # no module circle (a.x -> b.y, b.z -> a.w), but the sub-packages a and b import
    # each other: caught at the sub-package level only
    mods = _plant(tmp_path, {
        "slipctl.core.a.x": "from slipctl.core.b.y import f\n",
        "slipctl.core.b.y": "def f():\n    return 1\n",
        "slipctl.core.b.z": "def g():\n    import slipctl.core.a.w\n",
        "slipctl.core.a.w": "import slipctl.core.errors\n",
        "slipctl.core.errors": "\n",
    })
    for pkg in ("a", "b"):                      # the two packages, as __init__.py files
        (tmp_path / pkg).mkdir()
        mods[f"slipctl.core.{pkg}"] = tmp_path / pkg / "__init__.py"
        mods[f"slipctl.core.{pkg}"].write_text("\n")
    assert circles(import_graph(mods)) == []
    assert circles(subpackage_graph(mods)) == [["slipctl.core.a", "slipctl.core.b"]]
    mods["slipctl.core.b.z"].write_text("import numpy\n")      # broken: no circle left
    assert circles(subpackage_graph(mods)) == []
    # the real tree with one planted module, core/offline -> core/rover being allowed:
    # core/rover importing core/offline again closes a circle
    real = {**MODULES, **_plant(tmp_path, {
        "slipctl.core.rover.planted": "from slipctl.core.offline import wheel_slip\n"})}
    assert any({"slipctl.core.offline", "slipctl.core.rover"} <= set(c)
               for c in circles(subpackage_graph(real, SUBPACKAGE_EXEMPT)))
    # an exempt module's imports do not count
    assert circles(subpackage_graph(real, (*SUBPACKAGE_EXEMPT,
                                           "slipctl.core.rover.planted"))) == []


def test_the_checker_sees_a_planted_upward_import(tmp_path: Path) -> None:
    # a core module importing a node, from inside a function: caught by the layer test
    mods = _plant(tmp_path, {"slipctl.core.pid2": "def f():\n"
                             "    from slipctl.nodes.controller import main\n"})
    assert upward("slipctl.core.pid2", mods["slipctl.core.pid2"]) == [
        "slipctl.nodes.controller (nodes)"]
    mods["slipctl.core.pid2"].write_text("from slipctl.core.errors import DomainError\n")
    assert upward("slipctl.core.pid2", mods["slipctl.core.pid2"]) == []


def _layer_table() -> list[tuple[str, str]]:
    """(package cell, what cell) of each row of docs/architecture.md's layer table."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    rows = []
    for line in text[text.index("## Layers"):text.index("## The node graph")].splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and cells[1].startswith("`"):
            rows.append((cells[1], cells[2]))
    return rows


def test_the_layer_table_names_every_package_of_the_code() -> None:
    named = {p.strip("` ") for cell, _ in _layer_table() for p in cell.split(",")}
    packages = {n for n, p in MODULES.items()
                if p.name == "__init__.py" and not n.endswith(".__init__")}
    # a package is named by its own row or by the rows of its sub-packages
    missing = sorted(p for p in packages
                     if p not in named and not any(n.startswith(p + ".") for n in named))
    assert not missing, f"packages the table of docs/architecture.md does not name: {missing}"


def test_every_module_the_layer_table_names_exists() -> None:
    # a row names its package, then its modules in backticks (a dotted name is taken
    # relative to the row's package, or to its layer's top package)
    import re

    gone = []
    for cell, what in _layer_table():
        pkg = cell.split(",")[0].strip("` ")
        top = ".".join(pkg.split(".")[:2]) if pkg.startswith("slipctl.") else pkg
        for name in re.findall(r"`([a-z_][a-z0-9_.]*)`", what):
            head = name.split(".")[0]
            cands = [f"{pkg}.{name}", f"{top}.{name}", f"{pkg}.{head}", f"{top}.{head}",
                     f"slipctl.{name}", name]
            if not any(c in MODULES for c in cands):
                gone.append(f"{pkg}: {name}")
    assert not gone, f"docs/architecture.md names modules that do not exist: {gone}"


def module_name(path: Path, root: Path = ROOT) -> str:
    """The dotted name of the module of file ``path``; a package by its own name."""
    return ".".join(path.relative_to(root).with_suffix("").parts).removesuffix(".__init__")


def listed_modules(doc: str) -> list[str]:
    """The modules docs/architecture.md's ``## Modules`` section names, one a line
    (``- `slipctl.core.stamps` - what it holds``), in order."""
    import re

    section = doc[doc.index("\n## Modules\n"):]
    following = section.find("\n## ", 1)
    section = section if following < 0 else section[:following]
    return re.findall(r"^- `([A-Za-z_][A-Za-z0-9_.]*)` ", section, flags=re.MULTILINE)


def module_list_problems(doc: str, on_disk: dict[str, Path]) -> list[str]:
    """What is wrong with the module list of ``doc`` against the modules ``on_disk``
    (dotted name -> file): modules without a line, lines naming no module, and names
    listed twice. Empty when the list is right."""
    listed = listed_modules(doc)
    def shown(path: Path) -> Path:
        return path.relative_to(ROOT) if path.is_relative_to(ROOT) else path

    problems = [f"no line in docs/architecture.md's module list: {name} ({shown(on_disk[name])})"
                for name in sorted(set(on_disk) - set(listed))]
    problems += [f"named in docs/architecture.md's module list, not on disk: {name}"
                 for name in sorted(set(listed) - set(on_disk))]
    problems += [f"listed twice in docs/architecture.md's module list: {name}"
                 for name in sorted({n for n in listed if listed.count(n) > 1})]
    return problems


def test_the_module_list_names_every_module_and_only_those() -> None:
    on_disk = {module_name(path): path for pkg in ("slipctl", "sim_bridge")
               for path in sorted((ROOT / pkg).rglob("*.py"))}
    problems = module_list_problems((ROOT / "docs" / "architecture.md").read_text(), on_disk)
    assert not problems, "\n".join(["", *problems])


def test_the_module_list_check_sees_a_missing_and_a_ghost_module(tmp_path: Path) -> None:
    # two modules on disk, a list naming one of them and one that is not there, one twice
    for rel in ("pkg/__init__.py", "pkg/kept.py", "pkg/unlisted.py"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("\n")
    on_disk = {module_name(p, tmp_path): p for p in sorted(tmp_path.rglob("*.py"))}
    assert sorted(on_disk) == ["pkg", "pkg.kept", "pkg.unlisted"]
    doc = ("# A\n\n## Modules\n\n- `pkg` - the package.\n- `pkg.kept` - kept.\n"
           "- `pkg.ghost` - gone.\n- `pkg.kept` - again.\n\n## After\n\n- `pkg.unlisted` - "
           "outside the section, so it does not count.\n")
    problems = module_list_problems(doc, on_disk)
    assert problems == [
        f"no line in docs/architecture.md's module list: pkg.unlisted "
        f"({tmp_path / 'pkg' / 'unlisted.py'})",
        "named in docs/architecture.md's module list, not on disk: pkg.ghost",
        "listed twice in docs/architecture.md's module list: pkg.kept"]
    fixed = doc.replace("- `pkg.ghost` - gone.\n- `pkg.kept` - again.\n",
                        "- `pkg.unlisted` - listed.\n")
    assert module_list_problems(fixed, on_disk) == []
