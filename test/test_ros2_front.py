"""The ``ros2`` front: ``ros2 run`` with ros2run's lookup rules, without ros2cli."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from slipctl.cli import ros2


def ros2_cmd() -> list[str]:
    exe = shutil.which("ros2", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "slipctl.cli.ros2"]


@pytest.fixture
def fake_prefix(tmp_path: Path) -> Path:
    """An ament-style install prefix with one package and one executable."""
    (tmp_path / ros2.INDEX).mkdir(parents=True)
    (tmp_path / ros2.INDEX / "fakepkg").write_text("")
    lib = tmp_path / "lib" / "fakepkg"
    lib.mkdir(parents=True)
    hello = lib / "hello"
    hello.write_text("#!/bin/sh\necho \"hello $*\"\n")
    hello.chmod(0o755)
    return tmp_path


def test_pip_layout_executables_are_found() -> None:
    table = ros2.executables("slipctl")
    assert {"controller", "sim_bridge", "recorder", "path_follower", "slipctl"} <= set(table)
    # the command-line front ends are console scripts too, but not ROS executables
    listed = ros2.listed_executables("slipctl")
    assert "controller" in listed and "slipctl" not in listed and "ros2" not in listed


def test_pkg_executables_lists_the_nodes_only() -> None:
    out = subprocess.run([*ros2_cmd(), "pkg", "executables", "slipctl"], capture_output=True,
                         text=True, timeout=60, check=False)
    assert out.returncode == 0, out.stderr
    names = {line.split()[1] for line in out.stdout.splitlines()}
    assert "controller" in names and "sim_bridge" in names
    assert not names & {"slipctl", "ros2"}


@pytest.mark.slow
def test_run_console_script_passes_arguments() -> None:
    # the bridge refuses the terrain it is given: the arguments reached it
    out = subprocess.run([*ros2_cmd(), "run", "slipctl", "sim_bridge", "--ros-args", "-p",
                          "terrain:=moon"], capture_output=True, text=True, timeout=60,
                         check=False)
    assert out.returncode == 2, out.stderr
    assert "'terrain' = 'moon' is not allowed" in out.stderr


def test_run_from_ament_index(fake_prefix: Path) -> None:
    env = {**os.environ, "AMENT_PREFIX_PATH": str(fake_prefix)}
    out = subprocess.run([*ros2_cmd(), "run", "fakepkg", "hello", "a", "--ros-args", "-p",
                          "x:=1"], capture_output=True, text=True, env=env, timeout=60,
                         check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "hello a --ros-args -p x:=1"


def test_unknown_package_and_executable(fake_prefix: Path) -> None:
    env = {**os.environ, "AMENT_PREFIX_PATH": str(fake_prefix)}
    bad_pkg = subprocess.run([*ros2_cmd(), "run", "no_such_pkg", "x"], capture_output=True,
                             text=True, env=env, timeout=60, check=False)
    assert bad_pkg.returncode == 1
    assert "Package 'no_such_pkg' not found" in bad_pkg.stderr
    bad_exe = subprocess.run([*ros2_cmd(), "run", "fakepkg", "nope"], capture_output=True,
                             text=True, env=env, timeout=60, check=False)
    assert bad_exe.returncode == 1
    assert "No executable found" in bad_exe.stderr


def test_pkg_executables_lists_them(fake_prefix: Path, monkeypatch: pytest.MonkeyPatch,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(fake_prefix))
    assert ros2.main(["pkg", "executables", "fakepkg"]) == 0
    assert capsys.readouterr().out.strip() == "fakepkg hello"
    assert ros2.main(["pkg", "prefix", "fakepkg"]) == 0
    assert capsys.readouterr().out.strip() == str(fake_prefix)
