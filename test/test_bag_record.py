"""The recorder against a stand-in simulator (separate processes, as in a real run).

The publisher process publishes the simulator's full topic set in real time
(/clock at 1 kHz, the rest at 100 Hz, reliable, depth 10) after the recorder has
subscribed to every topic; the published counts are compared with the bag's.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from slipctl.bag.container.reader import BagReader
from test.test_bag_format import assert_three_readers_agree

PUBLISH = ("import sys; from test.support.synthetic import publish; "
           "publish(duration=float(sys.argv[1]), clock_hz=float(sys.argv[2]), "
           "wait_topics=sys.argv[3].split(',') if sys.argv[3] else None)")


def _record(out: Path, *extra: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "slipctl.nodes.recorder", "-o", str(out),
                             "--discovery-period", "0.2", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _publish(duration: float, clock_hz: float = 1000.0, wait: str = "") -> dict[str, int]:
    res = subprocess.run([sys.executable, "-c", PUBLISH, str(duration), str(clock_hz), wait],
                         capture_output=True, text=True, timeout=60, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def _stop(proc: subprocess.Popen[bytes], sig: int) -> bytes:
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=20)
    return err


def _counts(path: Path) -> tuple[dict[str, int], BagReader]:
    r = BagReader(path)
    return {r.channels[c].topic: n for c, n in r.stats.per_channel.items()}, r


@pytest.mark.slow
def test_no_drops_sigterm_clean_close_and_independent_readers(tmp_path: Path) -> None:
    bag_dir = tmp_path / "run"
    rec = _record(bag_dir)  # a folder: the bag-directory form with metadata.yaml
    try:
        published = _publish(3.0)
    finally:
        err = _stop(rec, signal.SIGTERM)
    assert rec.returncode == 0, err.decode()
    mcap = bag_dir / "run_0.mcap"
    got, r = _counts(mcap)
    with r:
        assert r.problems == [] and r.has_summary  # SIGTERM: summary written
    assert published["/clock"] == 3000 and published["/odom"] == 300
    assert {t: got.get(t, 0) for t in published} == published  # no drops
    assert (bag_dir / "metadata.yaml").is_file()
    assert_three_readers_agree(bag_dir, mcap, published)


@pytest.mark.slow
def test_sigint_closes_cleanly(tmp_path: Path) -> None:
    rec = _record(tmp_path / "a.mcap", "--topics", "/odom", "/clock")
    try:
        published = _publish(1.0, clock_hz=100.0, wait="/odom,/clock")
    finally:
        err = _stop(rec, signal.SIGINT)
    assert rec.returncode == 0, err.decode()
    got, r = _counts(tmp_path / "a.mcap")
    with r:
        assert r.problems == [] and r.has_summary
        assert set(got) == {"/odom", "/clock"}  # only the selected topics
    assert got == {t: published[t] for t in ("/odom", "/clock")}


@pytest.mark.slow
def test_sigkill_loses_at_most_the_last_flush_period(tmp_path: Path) -> None:
    """flush_period 0.2 s: everything published > 0.2 s before the kill is recovered."""
    rec = _record(tmp_path / "k.mcap", "--flush-period", "0.2")
    try:
        published = _publish(1.5, clock_hz=1000.0)
        time.sleep(0.2 + 0.5)  # > flush period (+ margin): all of it must be on disk
    finally:
        rec.send_signal(signal.SIGKILL)
        rec.communicate(timeout=20)
    assert rec.returncode == -signal.SIGKILL
    got, r = _counts(tmp_path / "k.mcap")
    with r:
        assert not r.has_summary and any("footer" in p for p in r.problems)
        assert sum(1 for _ in r.messages()) == r.stats.message_count
    assert {t: got.get(t, 0) for t in published} == published


def test_recorder_help_and_bad_parameter() -> None:
    res = subprocess.run([sys.executable, "-m", "slipctl.nodes.recorder", "--help"],
                         capture_output=True, text=True, timeout=30, check=False)
    assert res.returncode == 0 and "--topics" in res.stdout
    res = subprocess.run([sys.executable, "-m", "slipctl.nodes.recorder", "-o",
                          "/tmp/never.mcap", "--ros-args", "-p", "chunk_size:=10"],
                         capture_output=True, text=True, timeout=30, check=False)
    assert res.returncode == 2 and "chunk_size" in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize("offers,reliable,transient", [
    (["reliable", "reliable"], True, False),
    (["reliable", "best_effort"], False, False),
])
def test_qos_adaptation_rule(offers: list[str], reliable: bool, transient: bool) -> None:
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from slipctl.bag.container.writer import QosProfile
    from slipctl.bag.recording import adapt_qos

    q = adapt_qos([QosProfile(reliability=o) for o in offers], 100)
    assert (q.reliability == ReliabilityPolicy.RELIABLE) == reliable
    assert (q.durability == DurabilityPolicy.TRANSIENT_LOCAL) == transient
    q = adapt_qos([QosProfile(durability="transient_local")] * 2, 100)
    assert q.durability == DurabilityPolicy.TRANSIENT_LOCAL
