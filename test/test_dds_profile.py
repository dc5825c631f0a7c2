"""slipctl's Fast DDS profile: applied when asked (SLIPCTL_DDS_PROFILE=udp) and the user
chose none, left alone otherwise."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from rclpy._rclpy_pybind11 import RCLError

from slipctl.ros import dds_profile, entry

PROFILE = Path("/some/where/fastdds_udp_localhost.xml")
NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


ASKED = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "SLIPCTL_DDS_PROFILE": "udp"}


@pytest.mark.parametrize("value", ["", "off", "0", "shm"])
def test_not_applied_unless_asked(value: str) -> None:
    # the default keeps Fast DDS's shared memory: over UDP a flood costs the
    # controller 117-157 ms gaps instead of 25-28 ms (docs/BENCHMARKS.md, flood)
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    if value:
        env["SLIPCTL_DDS_PROFILE"] = value
    assert dds_profile.profile_environment(env, PROFILE) == {}


def test_applied_when_asked_localhost_and_no_profile() -> None:
    # scripts/env.sh's setting (LOCALHOST) and no profile of the user's: the profile,
    # with the range handed to it (LOCALHOST would make rmw add its own SHM transport)
    env = dict(ASKED)
    assert dds_profile.profile_environment(env, PROFILE) == {
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}


@pytest.mark.parametrize("user", [
    {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"},     # the user's own profile
    {"FASTDDS_DEFAULT_PROFILES_FILE": "/mine.xml"},      # ... under Fast DDS's newer name
    {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},        # another middleware
    {"ROS_STATIC_PEERS": "192.168.0.2"},                 # peers the profile would drop
])
def test_respected_when_the_user_chose(user: dict[str, str]) -> None:
    env = {**ASKED, **user}
    assert dds_profile.profile_environment(env, PROFILE) == {}


@pytest.mark.parametrize("scope", ["", "SUBNET", "SYSTEM_DEFAULT", "OFF"])
def test_other_discovery_ranges_left_alone(scope: str) -> None:
    # unset means SUBNET in Jazzy: a multi-host graph must not become localhost-only
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": scope} if scope else {}
    env["SLIPCTL_DDS_PROFILE"] = "udp"
    assert dds_profile.profile_environment(env, PROFILE) == {}


def test_apply_sets_the_shipped_file_and_keeps_a_user_file() -> None:
    env = dict(ASKED)
    changes = dds_profile.apply_profile(env)
    assert Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"]) == dds_profile.profile_path()
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert changes == {k: env[k] for k in changes}
    mine = {**ASKED, "FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}
    assert dds_profile.apply_profile(mine) == {}
    assert mine["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/mine.xml"
    assert mine["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_shipped_profile_has_no_shared_memory_and_stays_on_loopback() -> None:
    root = ET.parse(dds_profile.profile_path()).getroot()
    kinds = [t.findtext("p:type", namespaces=NS)
             for t in root.iterfind(".//p:transport_descriptor", NS)]
    assert kinds == ["UDPv4"]
    assert root.findtext(".//p:useBuiltinTransports", namespaces=NS) == "false"
    assert [a.text for a in root.iterfind(".//p:interfaceWhiteList/p:address", NS)] == ["127.0.0.1"]
    peers = root.iterfind(".//p:initialPeersList/p:locator/p:udpv4/p:address", NS)
    assert [a.text for a in peers] == ["127.0.0.1"]
    participant = root.find("p:participant", NS)
    assert participant is not None and participant.get("is_default_profile") == "true"


def test_run_nodes_applies_it_before_rclpy_init(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    monkeypatch.delenv("FASTDDS_DEFAULT_PROFILES_FILE", raising=False)
    monkeypatch.setenv("SLIPCTL_DDS_PROFILE", "udp")
    seen: dict[str, str] = {}

    def fake_init(**_: object) -> None:
        import os
        seen.update(os.environ)
        raise RCLError("stop here")

    monkeypatch.setattr(entry.rclpy, "init", fake_init)
    assert entry.run_nodes([], ["prog"]) == 2          # rclpy.init's error: exit code 2
    assert seen["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(dds_profile.profile_path())
    assert seen["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"


def test_publication_mode_set_unless_the_user_chose_or_another_middleware() -> None:
    from slipctl.ros.dds_profile import PUBLICATION_MODE, apply_publication_mode

    env: dict[str, str] = {}
    assert apply_publication_mode("ASYNCHRONOUS", env)
    assert env == {PUBLICATION_MODE: "ASYNCHRONOUS"}
    # the user's own mode wins
    mine = {PUBLICATION_MODE: "SYNCHRONOUS"}
    assert not apply_publication_mode("ASYNCHRONOUS", mine)
    assert mine == {PUBLICATION_MODE: "SYNCHRONOUS"}
    # another middleware: nothing of Fast DDS's set
    other = {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    assert not apply_publication_mode("ASYNCHRONOUS", other)
    assert PUBLICATION_MODE not in other
