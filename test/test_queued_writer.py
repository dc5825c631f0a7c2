"""The recorder's writing side without ROS (slipctl.bag.container.queued.QueuedWriter) and
its topic choice (slipctl.bag.recording.records_topic)."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest

from slipctl.bag.container.queued import QueuedWriter
from slipctl.bag.container.reader import BagReader
from slipctl.bag.container.writer import BagWriter, QosProfile
from slipctl.bag.recording import records_topic

QOS = [QosProfile()]


def test_queued_messages_all_reach_the_bag_in_order(tmp_path: Path) -> None:
    out = tmp_path / "q.mcap"
    errors: list[str] = []
    bag = QueuedWriter(BagWriter(out, compression="none"), 0.0, errors.append)
    assert bag.add_topic("/a", "std_msgs/msg/Float64", QOS)
    put = bag.callback("/a")
    for k in range(2000):           # more than one wake batch and one write batch
        put(bytes([0, 1, 0, 0]) + k.to_bytes(8, "little"))
    said = bag.close()
    assert said is not None and said.startswith("2000 messages on 1 topics -> ")
    assert bag.close() is None                  # idempotent
    with BagReader(out) as reader:
        got = [int.from_bytes(m.data[4:], "little") for m in reader.messages()]
    assert got == list(range(2000)) and errors == []


def test_a_failed_write_stops_recording_once(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    writer = BagWriter(tmp_path / "f.mcap", compression="none")
    errors: list[str] = []
    bag = QueuedWriter(writer, 0.0, errors.append)
    assert bag.add_topic("/a", "std_msgs/msg/Float64", QOS)

    def full_disk(*_args: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(writer, "write", full_disk)
    # the thread binds write at its next wake-up: a message after it fails
    bag.callback("/a")(b"\x00\x01\x00\x00" + bytes(8))
    assert bag.failed.wait(5.0)
    bag.callback("/a")(b"\x00\x01\x00\x00" + bytes(8))      # dropped, no second line
    assert not bag.add_topic("/b", "std_msgs/msg/Float64", QOS)
    said = bag.close()
    assert bag.error is not None and bag.error.errno == errno.ENOSPC
    assert len(errors) == 1 and errors[0].startswith("recording stopped: writing ")
    assert "No space left on device" in errors[0]
    assert said is not None and said.startswith("recording failed (No space left")


@pytest.mark.parametrize(("topic", "selection", "recorded"), [
    ("/odom", set(), True),
    ("/diagnostics", set(), True),             # the nodes' health (issue 28 item 2)
    ("/_hidden/x", set(), False),              # hidden: a name part starting with _
    ("/a/_b", set(), False),
    ("/_hidden/x", {"/_hidden/x"}, True),      # asked for by name: recorded
    ("/odom", {"/clock"}, False),
])
def test_the_topics_a_recording_takes(topic: str, selection: set[str],
                                      recorded: bool) -> None:
    assert records_topic(topic, selection) is recorded
