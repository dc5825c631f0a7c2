"""The recorder under faults: an existing output, a full disk, case-insensitive choices."""

from __future__ import annotations

import errno
import hashlib
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from slipctl.bag.container.reader import BagReader
from slipctl.bag.container.writer import _Sink
from slipctl.ros.paramspec import NodeParameterError
from test.rosutil import ros_context, spin_until
from test.support.synthetic import write_bag

PUBLISH = ("import sys; from test.support.synthetic import publish; "
           "publish(duration=float(sys.argv[1]), clock_hz=200.0, timeout=20.0)")


def _recorder(*args: str, **kw: object) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "slipctl.nodes.recorder",
                             "--discovery-period", "0.2", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kw)  # type: ignore[call-overload]


def test_existing_output_is_refused_unless_overwrite(tmp_path: Path) -> None:
    bag = tmp_path / "old.mcap"
    write_bag(str(bag), duration=0.2)
    before = hashlib.sha256(bag.read_bytes()).hexdigest()
    res = subprocess.run([sys.executable, "-m", "slipctl.nodes.recorder", "-o", str(bag)],
                         capture_output=True, text=True, timeout=30, check=False)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{bag} exists; refusing to overwrite it" in res.stderr
    assert hashlib.sha256(bag.read_bytes()).hexdigest() == before
    # the bag-directory form: an existing metadata.yaml is refused too
    folder = tmp_path / "run"
    write_bag(str(folder / "run_0.mcap"), duration=0.2, metadata_yaml=True)
    (folder / "run_0.mcap").unlink()
    with ros_context() as ctx:
        from slipctl.nodes.recorder import Recorder

        with pytest.raises(NodeParameterError, match=r"metadata\.yaml exists"):
            Recorder(context=ctx, parameter_overrides=[Parameter("output", value=str(folder))])
        rec = Recorder(context=ctx, parameter_overrides=[
            Parameter("output", value=str(bag)), Parameter("overwrite", value=True),
            Parameter("compression", value="ZSTD")])  # accepted in any case, normalised
        assert rec.writer.compression == "zstd"
        rec.destroy_node()
    with BagReader(bag) as r:  # replaced by an empty, sound bag
        assert r.problems == [] and r.stats.message_count == 0


@pytest.mark.slow
def test_compression_choice_in_upper_case_records(tmp_path: Path) -> None:
    out = tmp_path / "z.mcap"
    rec = _recorder("-o", str(out), "--ros-args", "-p", "compression:=ZSTD")
    try:
        pub = subprocess.run([sys.executable, "-c", PUBLISH, "1.0"], capture_output=True,
                             text=True, timeout=60, check=True)
        del pub
    finally:
        rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=30)
    assert rec.returncode == 0 and "Traceback" not in err, err
    with BagReader(out) as r:
        assert r.problems == [] and r.stats.compression == {"zstd"}
        assert r.stats.message_count > 100


def test_write_failure_stops_recording_once_and_leaves_a_readable_bag(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
        ) -> None:
    """A sink that raises ENOSPC after 40 kB (a full disk), in-process."""
    from slipctl.nodes.recorder import Recorder

    real_write = _Sink.write
    budget = {"left": 40_000}

    def full_disk(self: _Sink, data: bytes | bytearray | memoryview) -> int:
        if budget["left"] < len(data):
            raise OSError(errno.ENOSPC, "No space left on device")
        budget["left"] -= len(data)
        return real_write(self, data)

    monkeypatch.setattr(_Sink, "write", full_disk)
    out = tmp_path / "full.mcap"
    with ros_context() as ctx:
        rec = Recorder(context=ctx, parameter_overrides=[
            Parameter("output", value=str(out)), Parameter("flush_period", value=0.05),
            Parameter("chunk_size", value=4096), Parameter("compression", value="none"),
            Parameter("topics", value=["/talk"])])
        node = rclpy.create_node("talker", context=ctx)
        pub = node.create_publisher(Float64, "/talk", 100)
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(rec)
        ex.add_node(node)
        assert spin_until(ex, lambda: (rec.discover(), "/talk" in rec._subs)[1], 10.0)
        sent = 0
        deadline = time.monotonic() + 20.0
        while not rec.failed.is_set() and time.monotonic() < deadline:
            pub.publish(Float64(data=float(sent)))
            sent += 1
            ex.spin_once(timeout_sec=0.001)
        assert rec.failed.is_set() and rec.error is not None
        assert rec.error.errno == errno.ENOSPC
        for _ in range(200):  # later messages are dropped, nothing more is written
            pub.publish(Float64(data=-1.0))
            ex.spin_once(timeout_sec=0.001)
        written = rec.writer.message_count
        ex.shutdown()
        node.destroy_node()
        rec.destroy_node()
    err = capfd.readouterr().err
    assert err.count("recording stopped: writing") == 1, err
    assert "Traceback" not in err
    with BagReader(out) as r:
        got = [m for m in r.messages()]
        assert not r.has_summary  # closed as it was
        # every complete chunk written before the failure is there (4 kB chunks of ~60 B
        # records: < 100 messages in the chunk in progress); the message whose write
        # failed may be in the file too (its chunk got out, its indexes did not)
        assert written - 100 < len(got) <= written + 1
        assert all(m.channel.topic == "/talk" for m in got)


@pytest.mark.slow
def test_full_disk_in_a_real_process_exits_1(tmp_path: Path) -> None:
    """The file-size limit (RLIMIT_FSIZE) makes writes fail with EFBIG, as a full disk does."""
    out = tmp_path / "limited.mcap"

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))

    rec = _recorder("-o", str(out), "--chunk-size", "8192", "--flush-period", "0.1",
                    preexec_fn=limit)
    try:
        subprocess.run([sys.executable, "-c", PUBLISH, "3.0"], capture_output=True,
                       text=True, timeout=60, check=True)
        rec.wait(timeout=20)  # it stops by itself
    finally:
        if rec.poll() is None:
            rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=30)
    assert rec.returncode == 1, err
    assert err.count("recording stopped: writing") == 1 and "Traceback" not in err, err
    with BagReader(out) as r:
        assert r.stats.message_count > 100
        assert sum(1 for _ in r.messages()) == r.stats.message_count
