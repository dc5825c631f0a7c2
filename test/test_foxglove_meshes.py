"""The Foxglove view shows a rover's meshes (issue 26, item 5): the /robot_description it
serves, and the WebSocket asset capability answering a mesh URI with the file's bytes."""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import pytest
import websockets.sync.client as wsync
from rclpy.parameter import Parameter
from websockets.typing import Subprotocol

from slipctl.cli.main import main as cli
from slipctl.foxglove.bridge import FoxgloveBridge
from slipctl.foxglove.rover_tree import load_view_rover, tree_from_urdf_text
from slipctl.foxglove.server import FoxgloveServer
from test.meshdata import mesh_package, mesh_rover_urdf, rover_file
from test.rosutil import ros_context
from test.wsclient import SUBPROTOCOL

DAE = "package://demo_description/meshes/chassis.dae"


@pytest.fixture()
def mesh_rover(tmp_path: Path) -> tuple[Path, Path]:
    """(rover file, package folder): the package beside the rover file, by the map."""
    pkg = mesh_package(tmp_path / "ws" / "demo_description")
    return rover_file(tmp_path / "rovers" / "demo.yaml",
                      "../ws/demo_description/urdf/mesh_rover.urdf",
                      {"demo_description": "../ws/demo_description"}), pkg


def test_the_view_urdf_has_file_uris_and_the_live_one_package_uris(
        mesh_rover: tuple[Path, Path]) -> None:
    f, pkg = mesh_rover
    dae = pkg / "meshes" / "chassis.dae"
    # a bag (slipctl bag enrich) and the desktop apps: absolute file:// URIs
    tree = load_view_rover(str(f))
    assert "package://" not in tree.urdf
    assert f'filename="{dae.as_uri()}"' in tree.urdf
    assert tree.urdf.count("file://") == 6              # chassis visual, collision, 4 wheels
    # the live bridge: package:// kept, for the app to fetch through the server
    live = load_view_rover(str(f), keep_package=True)
    assert live.urdf == mesh_rover_urdf()
    # the assets: the URDF's URI and the file:// URI give the file; nothing else does
    assert live.asset(DAE) == dae.read_bytes() == live.asset(dae.as_uri())
    assert live.asset("package://demo_description/package.xml") is None
    assert live.asset((pkg / "package.xml").as_uri()) is None
    assert live.asset("file:///etc/passwd") is None


def test_a_graphs_description_is_drawn_with_the_meshes_it_can_find(
        mesh_rover: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    _, pkg = mesh_rover
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    text = mesh_rover_urdf()
    tree = tree_from_urdf_text(text, "/robot_description", keep_package=True)
    assert tree.urdf == text and tree.asset(DAE) is None      # nowhere to find it: kept
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(pkg.parent))
    tree = tree_from_urdf_text(text, "/robot_description", keep_package=True)
    assert tree.asset(DAE) == (pkg / "meshes" / "chassis.dae").read_bytes()


def _fetch(port: int, uri: str) -> tuple[dict[str, Any], int, str, bytes]:
    """serverInfo, and the fetchAsset answer's (status, error, data) for ``uri``."""
    with wsync.connect(f"ws://127.0.0.1:{port}",
                       subprotocols=[Subprotocol(SUBPROTOCOL)]) as ws:
        info: dict[str, Any] = {}
        while not info:
            msg = ws.recv(timeout=10)
            if isinstance(msg, str) and json.loads(msg).get("op") == "serverInfo":
                info = json.loads(msg)
        ws.send(json.dumps({"op": "fetchAsset", "uri": uri, "requestId": 7}))
        while True:
            msg = ws.recv(timeout=10)
            if isinstance(msg, bytes) and msg[0] == 0x04:
                # ws-protocol fetch asset response: opcode, uint32 request id, uint8
                # status (0 success), uint32 error length, error, data
                req, status, n = struct.unpack_from("<IBI", msg, 1)
                assert req == 7
                return info, status, msg[10:10 + n].decode(), msg[10 + n:]


def test_the_server_answers_fetch_asset_with_the_files_bytes(
        mesh_rover: tuple[Path, Path]) -> None:
    f, pkg = mesh_rover
    tree = load_view_rover(str(f), keep_package=True)
    server = FoxgloveServer("127.0.0.1", 0, assets=tree.asset)
    try:
        info, status, _, data = _fetch(server.port, DAE)
        assert "assets" in info["capabilities"]
        assert status == 0 and data == (pkg / "meshes" / "chassis.dae").read_bytes()
        _, status, err, data = _fetch(server.port, "file:///etc/passwd")
        assert status == 1 and data == b"" and err        # an error, with its reason
    finally:
        server.stop()


def test_the_bridge_serves_the_rovers_meshes(mesh_rover: tuple[Path, Path]) -> None:
    f, pkg = mesh_rover
    with ros_context() as ctx:
        node = FoxgloveBridge(context=ctx, parameter_overrides=[
            Parameter("port", value=0), Parameter("rover", value=str(f)),
            Parameter("terrain", value="none"), Parameter("param_nodes", value=[""])])
        try:
            assert node.derived.frames.urdf == mesh_rover_urdf()   # /robot_description
            _, status, _, data = _fetch(node.port, "package://demo_description/meshes/"
                                        "wheel.dae")
            assert status == 0 and data == (pkg / "meshes" / "wheel.dae").read_bytes()
        finally:
            node.destroy_node()


def test_view_and_enrich_refuse_a_missing_package_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    mesh_package(tmp_path / "demo_description")
    f = rover_file(tmp_path / "r.yaml", "demo_description/urdf/mesh_rover.urdf")
    for argv in (["view", "--rover", str(f), "--layout", str(tmp_path / "l.json")],
                 ["bag", "enrich", str(tmp_path / "x.mcap"), "--rover", str(f)]):
        assert cli(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Traceback" not in err[0]
        assert "package 'demo_description' not found: add it to the rover file's " \
               "packages: map, or set ROS_PACKAGE_PATH" in err[0]
