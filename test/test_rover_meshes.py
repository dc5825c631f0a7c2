"""Meshes by package:// URI (issue 26, item 5): resolution, what pybullet is given, the
simulator driving a mesh rover, and the one-line refusals."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest

from sim_bridge.config import SimConfig
from sim_bridge.meshes import pybullet_meshes
from sim_bridge.rover import sim_rover
from sim_bridge.world import SimWorld
from slipctl.core.rover.file_options import RoverFileError
from slipctl.core.rover.meshes import mesh_format, rewrite_mesh_uris
from slipctl.core.rover.packages import PackageError, find_package, resolve_uri
from slipctl.core.rover.rover_file import load_rover_file
from slipctl.core.validation import ParameterError
from slipctl.paths import config_dir
from test.meshdata import (
    mesh_package,
    mesh_rover_urdf,
    rover_file,
    write_ascii_stl,
    write_binary_stl,
    write_dae,
    write_obj,
    write_package,
)

BOX = (0.2, 0.1, 0.05)          # [m]
NO_ENV: dict[str, str] = {}


@pytest.fixture()
def mesh_rover(tmp_path: Path) -> Path:
    """A rover file beside (not in) its description package, the map naming it."""
    mesh_package(tmp_path / "ws" / "src" / "demo_description")
    return rover_file(tmp_path / "rovers" / "demo.yaml",
                      "../ws/src/demo_description/urdf/mesh_rover.urdf",
                      {"demo_description": "../ws/src/demo_description"})


# ------------------------------------------------------------------ what pybullet reads


def _extent_in_pybullet(tmp_path: Path, mesh: Path) -> np.ndarray:
    """The AABB size [m] of a one-link body whose collision is ``mesh``."""
    urdf = tmp_path / f"{mesh.name}.urdf"
    urdf.write_text(f'<robot name="t"><link name="b"><collision><geometry><mesh '
                    f'filename="{mesh}"/></geometry></collision><inertial><mass value="1"/>'
                    '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/>'
                    '</inertial></link></robot>')
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(urdf), physicsClientId=cid)
        lo, hi = pb.getAABB(body, -1, physicsClientId=cid)
    finally:
        pb.disconnect(cid)
    return np.subtract(hi, lo)


def test_pybullet_reads_binary_stl_obj_and_dae_but_not_ascii_stl(tmp_path: Path) -> None:
    # the facts sim_bridge.meshes rests on (pybullet 3.2.7): the three formats give the
    # box, within pybullet's collision margin (a few mm); an ASCII STL gives no shape
    # at all (its AABB is the margin only), silently: so the simulator refuses it
    for write, name in ((write_binary_stl, "box.stl"), (write_obj, "box.obj"),
                        (write_dae, "box.dae")):
        size = _extent_in_pybullet(tmp_path, write(tmp_path / name, BOX))
        assert size == pytest.approx(BOX, abs=0.01), name
    size = _extent_in_pybullet(tmp_path, write_ascii_stl(tmp_path / "ascii.stl", BOX))
    assert np.all(size < 0.01)


def test_mesh_format_tells_the_formats_by_their_bytes(tmp_path: Path) -> None:
    assert mesh_format(write_binary_stl(tmp_path / "a.stl", BOX)) == "stl"
    assert mesh_format(write_ascii_stl(tmp_path / "b.STL", BOX)) == "stl-ascii"
    assert mesh_format(write_obj(tmp_path / "c.obj", BOX)) == "obj"
    assert mesh_format(write_dae(tmp_path / "d.dae", BOX)) == "dae"
    (tmp_path / "e.stl").write_bytes(b"\0" * 100)       # 100 != 84 + 50 n, no 'solid'
    assert mesh_format(tmp_path / "e.stl") == "stl-broken"
    (tmp_path / "f.glb").write_bytes(b"glTF")
    assert mesh_format(tmp_path / "f.glb") == "glb"


# ------------------------------------------------------------------ finding packages


def test_a_package_is_found_by_the_map_the_ament_index_and_ros_package_path(
        tmp_path: Path) -> None:
    pkg = write_package(tmp_path / "src" / "deep" / "folder_x", "leo_description")
    assert find_package("leo_description", {"leo_description": pkg}, NO_ENV) == pkg
    # the ament index: PREFIX/share/ament_index/resource_index/packages/NAME marks
    # PREFIX/share/NAME
    prefix = tmp_path / "install"
    (prefix / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (prefix / "share/ament_index/resource_index/packages/leo_description").write_text("")
    env = {"AMENT_PREFIX_PATH": f"{tmp_path / 'nothing'}{os.pathsep}{prefix}"}
    assert find_package("leo_description", None, env) == prefix / "share/leo_description"
    # ROS_PACKAGE_PATH: by the package.xml's <name>, whatever the folder is called
    env = {"ROS_PACKAGE_PATH": str(tmp_path / "src")}
    assert find_package("leo_description", None, env) == pkg
    # ... or a folder of that name without package.xml
    (tmp_path / "src" / "plain_pkg" / "meshes").mkdir(parents=True)
    assert find_package("plain_pkg", None, env) == tmp_path / "src" / "plain_pkg"
    assert find_package("nope", None, env) is None


def test_uris_resolve_to_files(tmp_path: Path) -> None:
    pkg = write_package(tmp_path / "p", "p")
    f = write_binary_stl(pkg / "meshes" / "box.stl", BOX)
    assert resolve_uri("package://p/meshes/box.stl", {"p": pkg}, None, env=NO_ENV) == f
    assert resolve_uri(f.as_uri(), None, None, env=NO_ENV) == f
    assert resolve_uri(str(f), None, None, env=NO_ENV) == f
    assert resolve_uri("meshes/box.stl", None, pkg, env=NO_ENV) == f
    with pytest.raises(PackageError, match=r"package 'q' not found: add it to the rover "
                       r"file's packages: map, or set ROS_PACKAGE_PATH"):
        resolve_uri("package://q/meshes/box.stl", {"p": pkg}, None, env=NO_ENV)
    with pytest.raises(PackageError, match=r"'package://p/meshes/gone.stl': no file .*"
                       r"gone\.stl"):
        resolve_uri("package://p/meshes/gone.stl", {"p": pkg}, None, env=NO_ENV)
    with pytest.raises(PackageError, match=r"http:// is not read"):
        resolve_uri("http://example.com/box.stl", None, None, env=NO_ENV)
    with pytest.raises(PackageError, match=r"relative to a URDF read from a text"):
        resolve_uri("meshes/box.stl", None, None, env=NO_ENV)


def test_rewriting_mesh_uris_leaves_the_rest_of_the_text() -> None:
    text = mesh_rover_urdf()
    out = rewrite_mesh_uris(text, lambda u: u.replace("package://", "file:///x/"))
    assert out.count("file:///x/demo_description/meshes/") == 6     # 1 + 1 + 4 wheels
    assert out.replace("file:///x/", "package://") == text


# ------------------------------------------------------------ what the simulator loads


def test_the_simulator_gets_absolute_stl_collisions_and_no_dae(mesh_rover: Path) -> None:
    model = load_rover_file(mesh_rover)
    assert set(model.packages) == {"demo_description"}
    root = ET.fromstring(sim_rover(str(mesh_rover)).urdf)
    pkg = model.packages["demo_description"]
    files = [m.get("filename") for m in root.iter("mesh")]
    # the chassis: its STL collision by absolute path, its DAE visual replaced by the
    # collision shape (the same STL); the wheels: DAE visuals replaced by cylinders
    assert files == [str(pkg / "meshes/chassis.stl")] * 2
    base = next(ln for ln in root.iter("link") if ln.get("name") == "base_link")
    vis = base.find("visual")
    assert vis is not None and vis.find("origin").get("xyz") == "0 0 0.05"   # type: ignore[union-attr]
    for link in root.iter("link"):
        if link.get("name", "").startswith("wheel_"):
            assert link.find("visual/geometry/cylinder") is not None
    assert ".dae" not in sim_rover(str(mesh_rover)).urdf


@pytest.mark.parametrize("name", ["eldorado2", "rocker_bogie6", "skid4"])
def test_a_urdf_without_meshes_is_given_as_it_is(name: str) -> None:
    model = load_rover_file(config_dir() / "rovers" / f"{name}.yaml")
    assert model.urdf_text is not None
    assert pybullet_meshes(model.urdf_text, model.packages, None) is model.urdf_text


def test_the_mesh_rover_rolls_forward_in_the_world(mesh_rover: Path) -> None:
    rover = sim_rover(str(mesh_rover))
    assert rover.n_wheels == 4 and rover.mass == pytest.approx(12.0)
    v = 0.15                                            # m/s
    with SimWorld(SimConfig(terrain="flat", rover=rover)) as w:
        w.step(300)                                     # settle
        x0 = w.state().position[0]
        w.set_wheel_velocity_targets(np.full(4, v / rover.wheel.r))
        w.step(2000)                                    # 2 s
        s = w.state()
    # driving forward at r_s omega (1 - s) (Eq. 3) within 10 %: over the last part of
    # the 2 s; at least half of 2 s x v travelled, straight
    omega = v / rover.wheel.r
    assert s.linear_velocity_body[0] == pytest.approx(
        rover.wheel.r_s * omega * (1 - s.wheels.slip.mean()), rel=0.1)
    assert s.position[0] - x0 > 0.5 * 2.0 * v
    assert abs(s.position[1]) < 0.02


# ------------------------------------------------------------------------ refusals


def _refusal(tmp_path: Path, urdf: str, packages: dict[str, str] | None) -> str:
    f = rover_file(tmp_path / "r" / "bad.yaml", urdf, packages)
    with pytest.raises(ParameterError) as exc:
        sim_rover(str(f))
    msg = str(exc.value)
    assert "\n" not in msg and "bad.yaml" in msg
    return msg


def test_a_missing_package_is_one_line_saying_what_to_do(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    mesh_package(tmp_path / "demo_description")
    msg = _refusal(tmp_path, "../demo_description/urdf/mesh_rover.urdf", None)
    assert "link 'base_link' <visual> mesh" in msg
    assert ("package 'demo_description' not found: add it to the rover file's packages: "
            "map, or set ROS_PACKAGE_PATH") in msg
    # ROS_PACKAGE_PATH is enough
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path))
    assert sim_rover(str(tmp_path / "r" / "bad.yaml")).n_wheels == 4


def test_a_missing_mesh_file_names_the_link_and_the_file(tmp_path: Path) -> None:
    pkg = mesh_package(tmp_path / "demo_description")
    (pkg / "meshes" / "wheel.dae").unlink()
    msg = _refusal(tmp_path, "../demo_description/urdf/mesh_rover.urdf",
                   {"demo_description": "../demo_description"})
    assert "link 'wheel_fl' <visual> mesh 'package://demo_description/meshes/wheel.dae'" in msg
    assert f"no file {pkg / 'meshes' / 'wheel.dae'}" in msg


def test_an_ascii_stl_or_unknown_collision_is_refused(tmp_path: Path) -> None:
    pkg = mesh_package(tmp_path / "demo_description")
    (pkg / "urdf" / "ascii.urdf").write_text(mesh_rover_urdf(collision="chassis_ascii.stl"))
    msg = _refusal(tmp_path, "../demo_description/urdf/ascii.urdf",
                   {"demo_description": "../demo_description"})
    assert "link 'base_link' <collision> mesh" in msg
    assert "an ASCII STL, which pybullet cannot read" in msg and "binary STL or an OBJ" in msg
    (pkg / "meshes" / "chassis.glb").write_bytes(b"glTF")
    (pkg / "urdf" / "glb.urdf").write_text(mesh_rover_urdf(collision="chassis.glb"))
    msg = _refusal(tmp_path, "../demo_description/urdf/glb.urdf",
                   {"demo_description": "../demo_description"})
    assert "a .glb file: pybullet reads binary STL, OBJ and COLLADA" in msg


def test_a_bad_packages_map_is_refused(tmp_path: Path) -> None:
    f = rover_file(tmp_path / "a.yaml", "x.urdf", {"p": "no_such_folder"})
    with pytest.raises(RoverFileError, match=r"packages\.p = 'no_such_folder': no folder"):
        load_rover_file(f)
    f.write_text(f.read_text().replace("  packages:\n    p: no_such_folder\n",
                                       "  packages: [p]\n"))
    with pytest.raises(RoverFileError, match=r"'packages' = \['p'\] must map"):
        load_rover_file(f)



# ------------------------------------------------------------------ slipctl commands


def test_rover_check_says_what_the_simulator_does_with_the_meshes(
        mesh_rover: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from slipctl.cli.main import main

    assert main(["rover", "check", str(mesh_rover)]) == 0
    out = capsys.readouterr().out
    # 5 DAE visuals (chassis, 4 wheels), 1 binary STL collision (the wheels' cylinders
    # are no meshes)
    assert ("  meshes      5 visual (dae 5); the simulator draws its collision shapes for "
            "dae; 1 collision (stl 1), all found") in out


def test_every_command_refuses_a_missing_package_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    from slipctl.cli.main import main

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    mesh_package(tmp_path / "demo_description")
    f = rover_file(tmp_path / "r.yaml", "demo_description/urdf/mesh_rover.urdf")
    for argv in (["rover", "check", str(f)], ["rover", "check", str(f), "--json"],
                 ["experiment", "run", "--rover", str(f), "--x-end", "0.5",
                  "--bag", str(tmp_path / "x.mcap")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Traceback" not in err[0], argv
        assert "package 'demo_description' not found" in err[0], argv


def test_the_sim_node_refuses_a_missing_package_with_the_reason(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from rclpy.parameter import Parameter

    from sim_bridge.node import SimBridgeNode
    from slipctl.ros.paramspec import NodeParameterError
    from test.rosutil import ros_context

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    mesh_package(tmp_path / "demo_description")
    f = rover_file(tmp_path / "r.yaml", "demo_description/urdf/mesh_rover.urdf")
    with ros_context() as ctx, pytest.raises(
            NodeParameterError, match=r"parameter 'rover'.*package 'demo_description' not "
            r"found: add it to the rover file's packages: map"):
        SimBridgeNode(context=ctx, parameter_overrides=[Parameter("rover", value=str(f))])
