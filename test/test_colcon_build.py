"""colcon (colcon-core + colcon-ros from PyPI) builds the ament_python package.

This is the build half of "colcon build; ros2 run slipctl controller" in a ROS 2
workspace: every executable must land in install/slipctl/lib/slipctl/, the ament
index marker and the package share (package.xml, config/) must be installed.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# colcon: builds the package in a workspace
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("package.xml", "setup.py", "setup.cfg", "resource", "slipctl", "sim_bridge", "config")


def declared_executables() -> list[str]:
    """The keys of setup.py's EXECUTABLES dict, read without running setup()."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "EXECUTABLES":
            value = ast.literal_eval(node.value)
            assert isinstance(value, dict)
            return sorted(value)
    raise AssertionError("setup.py has no EXECUTABLES dict")


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent))
    if colcon is None:
        pytest.fail("colcon is not installed in the test environment (requirements-dev.txt)")
    ws = tmp_path_factory.mktemp("ws")
    pkg = ws / "src" / "slipctl"
    pkg.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in SOURCES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, pkg / name, ignore=ignore)
        else:
            shutil.copy2(src, pkg / name)
    out = subprocess.run([colcon, "build", "--event-handlers", "console_direct-"], cwd=ws,
                         capture_output=True, text=True, timeout=600, check=False)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return ws


def test_every_executable_is_in_lib_slipctl(workspace: Path) -> None:
    lib = workspace / "install" / "slipctl" / "lib" / "slipctl"
    installed = sorted(p.name for p in lib.iterdir())
    for name in declared_executables():
        assert name in installed, f"{name} missing from {lib}: {installed}"
        assert os.access(lib / name, os.X_OK)


def test_share_and_index_are_installed(workspace: Path) -> None:
    prefix = workspace / "install" / "slipctl"
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "slipctl").is_file()
    assert (prefix / "share" / "slipctl" / "package.xml").is_file()
    for name in ("soils.yaml", "wheels.yaml", "controller.yaml"):
        assert (prefix / "share" / "slipctl" / "config" / name).is_file()
    # the shipped rover files, each beside its URDF (their paths are relative)
    rovers = prefix / "share" / "slipctl" / "config" / "rovers"
    from slipctl.core.rover.rover_file import load_rover_file

    for name in ("eldorado2", "rocker_bogie6", "skid4"):
        urdf = load_rover_file(rovers / f"{name}.yaml").urdf_path
        assert urdf is not None and urdf.parent == rovers.resolve()


def test_ros2_run_finds_the_colcon_layout(workspace: Path) -> None:
    prefix = workspace / "install" / "slipctl"
    site = next((prefix / "lib").glob("python3*/site-packages"))
    env = {**os.environ, "AMENT_PREFIX_PATH": str(prefix),
           "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-m", "slipctl.cli.ros2", "pkg", "prefix", "slipctl"],
                         capture_output=True, text=True, env=env, timeout=60, check=False)
    assert out.stdout.strip() == str(prefix)
    out = subprocess.run([sys.executable, "-m", "slipctl.cli.ros2", "run", "slipctl", "slipctl",
                          "--version"], capture_output=True, text=True, env=env, timeout=60,
                         check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("slipctl ")
