"""xacro directly (issue 26, item 8): ``urdf: X.urdf.xacro`` with ``xacro_args`` and the
``packages`` map expands in place; ``$(find pkg)`` and ``package://`` resolve through
the same map; a xacro error is one line naming the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim_bridge.rover import sim_rover
from slipctl.cli.main import main
from slipctl.core.rover.file_options import RoverFileError
from slipctl.core.rover.packages import PackageError
from slipctl.core.rover.rover_file import load_rover_file
from slipctl.core.rover.xacro_file import XacroError, expand_xacro
from test.meshdata import rover_file, write_binary_stl, write_dae, write_package

NO_ENV: dict[str, str] = {}

WHEEL_XACRO = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="wheel" params="name x y radius">
    <link name="wheel_${name}">
      <visual><geometry><mesh filename="package://my_pkg/meshes/wheel.dae"/></geometry>
      </visual>
      <collision><origin rpy="${pi/2} 0 0"/>
        <geometry><cylinder radius="${radius}" length="0.08"/></geometry></collision>
      <inertial><mass value="0.5"/>
        <inertia ixx="0.0015" iyy="0.0025" izz="0.0015" ixy="0" ixz="0" iyz="0"/>
      </inertial>
    </link>
    <joint name="wheel_${name}_joint" type="continuous">
      <parent link="base_link"/><child link="wheel_${name}"/>
      <origin xyz="${x} ${y} 0"/><axis xyz="0 1 0"/><limit effort="20" velocity="10"/>
    </joint>
  </xacro:macro>
</robot>
"""

ROVER_XACRO = """<?xml version="1.0"?>
<robot name="xacro_rover" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="wheel_radius" default="0.1"/>
  <xacro:arg name="track" default="0.4"/>
  <xacro:property name="r" value="$(arg wheel_radius)"/>
  <xacro:property name="half" value="${$(arg track) / 2}"/>
  <xacro:include filename="$(find my_pkg)/urdf/wheel.xacro"/>
  <link name="base_link">
    <visual><geometry><mesh filename="package://my_pkg/meshes/chassis.dae"/></geometry>
    </visual>
    <collision><geometry><mesh filename="package://my_pkg/meshes/chassis.stl"/></geometry>
    </collision>
    <inertial><mass value="10"/>
      <inertia ixx="0.083" iyy="0.217" izz="0.283" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <xacro:wheel name="fl" x="0.2" y="${half}" radius="${r}"/>
  <xacro:wheel name="fr" x="0.2" y="${-half}" radius="${r}"/>
  <xacro:wheel name="rl" x="-0.2" y="${half}" radius="${r}"/>
  <xacro:wheel name="rr" x="-0.2" y="${-half}" radius="${r}"/>
</robot>
"""


def _package(root: Path) -> Path:
    write_package(root, "my_pkg")
    (root / "urdf").mkdir()
    (root / "urdf" / "wheel.xacro").write_text(WHEEL_XACRO)
    (root / "urdf" / "rover.urdf.xacro").write_text(ROVER_XACRO)
    write_dae(root / "meshes" / "chassis.dae", (0.5, 0.3, 0.1))
    write_binary_stl(root / "meshes" / "chassis.stl", (0.5, 0.3, 0.1))
    write_dae(root / "meshes" / "wheel.dae", (0.2, 0.08, 0.2))
    return root


@pytest.fixture()
def xacro_rover(tmp_path: Path) -> Path:
    _package(tmp_path / "src" / "my_pkg_folder")     # the folder's name is not the package's
    return rover_file(tmp_path / "rovers" / "x.yaml",
                      "../src/my_pkg_folder/urdf/rover.urdf.xacro",
                      {"my_pkg": "../src/my_pkg_folder"},
                      "  xacro_args: {wheel_radius: 0.12, track: 0.5}\n")


def test_a_xacro_rover_file_expands_with_its_args_and_packages(xacro_rover: Path) -> None:
    m = load_rover_file(xacro_rover)
    # the args reached the macro: r = 0.12 m (not the default 0.1), y = +-track/2 = 0.25 m
    assert m.wheel.r == pytest.approx(0.12)
    assert sorted(m.wheel_joints) == ["wheel_fl_joint", "wheel_fr_joint", "wheel_rl_joint",
                                      "wheel_rr_joint"]
    assert sorted(abs(p[1]) for p in m.positions) == pytest.approx([0.25] * 4)
    assert m.urdf_path is not None and m.urdf_path.name == "rover.urdf.xacro"
    assert m.urdf_text is not None and "xacro:" not in m.urdf_text
    # the simulator resolves the expansion's package:// meshes through the same map
    rover = sim_rover(str(xacro_rover))
    assert "package://" not in rover.urdf and rover.n_wheels == 4


def test_rover_check_prints_the_expanded_rover(xacro_rover: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rover", "check", str(xacro_rover)]) == 0
    out = capsys.readouterr().out
    assert "rover mesh_rover" in out and "rover.urdf.xacro" in out
    assert "wheel_fl_joint: r 0.1200 m at (+0.2000, +0.2500, +0.0000)" in out


def test_defaults_apply_without_xacro_args(tmp_path: Path) -> None:
    _package(tmp_path / "my_pkg")
    f = rover_file(tmp_path / "x.yaml", "my_pkg/urdf/rover.urdf.xacro", {"my_pkg": "my_pkg"})
    assert load_rover_file(f).wheel.r == pytest.approx(0.1)     # the xacro's default


def test_find_goes_through_the_map_or_says_what_to_do(tmp_path: Path) -> None:
    pkg = _package(tmp_path / "my_pkg")
    path = pkg / "urdf" / "rover.urdf.xacro"
    assert "wheel_rr_joint" in expand_xacro(path, {}, {"my_pkg": pkg}, env=NO_ENV)
    with pytest.raises(PackageError, match=r"\$\(find my_pkg\): package 'my_pkg' not found: "
                       r"add it to the rover file's packages: map, or set ROS_PACKAGE_PATH"):
        expand_xacro(path, {}, {}, env=NO_ENV)
    # ROS_PACKAGE_PATH alone finds it (by its package.xml)
    assert "wheel_fl" in expand_xacro(path, {}, None, env={"ROS_PACKAGE_PATH": str(tmp_path)})


def test_a_xacro_error_is_one_line_naming_the_file(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    pkg = _package(tmp_path / "my_pkg")
    (pkg / "urdf" / "wheel.xacro").write_text(WHEEL_XACRO.replace("${radius}", "${radus}"))
    f = rover_file(tmp_path / "x.yaml", "my_pkg/urdf/rover.urdf.xacro", {"my_pkg": "my_pkg"})
    with pytest.raises(XacroError) as exc:
        load_rover_file(f)
    msg = str(exc.value)
    assert "\n" not in msg and "rover.urdf.xacro" in msg and "radus" in msg
    assert main(["rover", "check", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("slipctl rover: error: rover file") and "\n" not in err
    assert "Traceback" not in err
    # not XML at all
    (pkg / "urdf" / "rover.urdf.xacro").write_text("<robot")
    with pytest.raises(XacroError, match=r"rover\.urdf\.xacro"):
        load_rover_file(f)


def test_xacro_args_need_a_xacro_and_must_be_a_mapping(tmp_path: Path) -> None:
    (tmp_path / "plain.urdf").write_text("<robot name='x'/>")
    f = rover_file(tmp_path / "x.yaml", "plain.urdf", None, "  xacro_args: {a: 1}\n")
    with pytest.raises(RoverFileError, match=r"'xacro_args' given but urdf .*plain\.urdf "
                       r"is not a \.xacro file"):
        load_rover_file(f)
    f = rover_file(tmp_path / "y.yaml", "r.urdf.xacro", None, "  xacro_args: [a]\n")
    with pytest.raises(RoverFileError, match=r"'xacro_args' = \['a'\] must map"):
        load_rover_file(f)
    f = rover_file(tmp_path / "z.yaml", "gone.urdf.xacro", None)
    with pytest.raises(RoverFileError, match=r"urdf .*gone\.urdf\.xacro: No such file"):
        load_rover_file(f)
