"""Damaged bags lose nothing silently: which chunk, how many messages, non-zero exits.

A bag with an intact summary and one chunk whose payload is corrupted (its CRC
fails): every ``slipctl bag`` command and the player name the chunk and the
messages lost and exit 2, unless ``--allow-damaged``; every other chunk, also
those after the bad one, is still read.  No command changes its input file.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

from slipctl.bag.container.reader import BagReader
from slipctl.bag.container.writer import BagWriter, QosProfile
from slipctl.cli.main import main
from test.support.synthetic import SynthRun, topic_set, write_bag

TOPICS = topic_set(clock_hz=100.0, estimator=True)


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def sound(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, int]]:
    p = tmp_path_factory.mktemp("dmg") / "sound.mcap"
    counts = write_bag(str(p), duration=3.0, chunk_size=32 * 1024, topics=TOPICS)
    return p, counts


def _chunk_truth(path: Path, k: int) -> tuple[int, int, int, int]:
    """(offset, messages, first and last log time [ns]) of chunk k, by the mcap library."""
    with path.open("rb") as f:
        reader = make_reader(f)
        summ = reader.get_summary()
        assert summ is not None
        ci = sorted(summ.chunk_indexes, key=lambda c: c.chunk_start_offset)[k]
        n = 0
        for cid, off in ci.message_index_offsets.items():
            del cid
            f.seek(off)
            head = f.read(9)
            length = int.from_bytes(head[1:9], "little")
            body = f.read(length)
            n += int.from_bytes(body[2:6], "little") // 16
        return ci.chunk_start_offset, n, ci.message_start_time, ci.message_end_time


@pytest.fixture(scope="module")
def damaged(tmp_path_factory: pytest.TempPathFactory, sound: tuple[Path, dict[str, int]]
            ) -> tuple[Path, int, int, int]:
    """(bag, chunk number 1-based, chunks, messages lost): chunk 3 of the bag's payload
    overwritten in its middle, the summary left intact."""
    p, _ = sound
    with BagReader(p) as r:
        n_chunks = len(r.chunk_indexes)
    off, lost, _, _ = _chunk_truth(p, 2)
    data = bytearray(p.read_bytes())
    data[off + 400:off + 464] = b"\xa5" * 64
    q = tmp_path_factory.mktemp("dmg") / "damaged.mcap"
    q.write_bytes(bytes(data))
    return q, 3, n_chunks, lost


def test_damaged_chunk_is_reported_and_later_chunks_are_read(
        sound: tuple[Path, dict[str, int]], damaged: tuple[Path, int, int, int]) -> None:
    p, counts = sound
    q, k, n, lost = damaged
    assert n > 5 and lost > 0
    with BagReader(p) as r:
        last = max(m.log_time for m in r.messages())
    with BagReader(q) as r:
        assert r.has_summary and r.problems == []  # the summary alone says nothing
        got = list(r.messages())
        [loss] = r.losses
    # every message but those of the bad chunk, including everything after it
    assert len(got) == sum(counts.values()) - lost
    assert max(m.log_time for m in got) == last
    assert loss.what == f"chunk {k} of {n}" and loss.messages == lost
    assert "CRC" in loss.reason and sum(loss.per_topic.values()) == lost
    _, _, t0, t1 = _chunk_truth(p, 2)
    assert (loss.t_from, loss.t_to) == (t0, t1)


def test_damaged_record_header_resumes_at_the_next_chunk(
        tmp_path: Path, sound: tuple[Path, dict[str, int]]) -> None:
    p, counts = sound
    off, lost, _, _ = _chunk_truth(p, 4)
    data = bytearray(p.read_bytes())
    data[off:off + 16] = bytes(16)  # opcode and length of chunk 5 gone
    for name, blob in (("summary.mcap", bytes(data)), ("nosummary.mcap", bytes(data[:-40]))):
        q = tmp_path / name
        q.write_bytes(blob)
        with BagReader(q) as r:
            n = sum(1 for _ in r.messages())
            # without a summary the lost messages are counted from the message indexes
            # that still follow the chunk's body
            assert n == sum(counts.values()) - lost, name
            assert sum(x.messages or 0 for x in r.losses) == lost, (name, r.problems)


@pytest.mark.parametrize("cmd", [
    ["info"], ["info", "--json"], ["echo", "/odom"], ["export", "--csv", "{out}"],
    ["summary"], ["summary", "--json"], ["plot", "--out", "{out}"],
    ["compare", "{bag}=A", "--out", "{out}"],
    ["slip"]])
def test_every_command_names_the_loss_and_exits_2(
        tmp_path: Path, damaged: tuple[Path, int, int, int], cmd: list[str],
        capsys: pytest.CaptureFixture[str]) -> None:
    q, k, n, lost = damaged
    before = _sha(q)
    args = [a.format(out=tmp_path / "out", bag=q) for a in cmd]
    target = [] if cmd[0] == "compare" else [str(q)]
    code = main(["bag", args[0], *target, *args[1:]])
    out, err = capsys.readouterr()
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"chunk {k} of {n}" in err and f"{lost} messages lost" in err, err
    if cmd[0] in ("summary", "plot", "compare", "slip"):
        assert out == ""  # no figures from a damaged bag unless asked
    assert _sha(q) == before


@pytest.mark.parametrize("cmd", [["summary", "--json"], ["plot", "--out", "{out}"],
                                 ["export", "--csv", "{out}"], ["info"]])
def test_allow_damaged_reads_the_rest_and_exits_0(
        tmp_path: Path, sound: tuple[Path, dict[str, int]],
        damaged: tuple[Path, int, int, int], cmd: list[str],
        capsys: pytest.CaptureFixture[str]) -> None:
    _, counts = sound
    q, k, n, lost = damaged
    before = _sha(q)
    args = [a.format(out=tmp_path / "out") for a in cmd]
    assert main(["bag", args[0], str(q), *args[1:], "--allow-damaged"]) == 0
    out, err = capsys.readouterr()
    assert err.startswith("slipctl bag: warning:") and f"chunk {k} of {n}" in err
    if cmd[0] == "summary":
        d = json.loads(out)
        assert any(f"{lost} messages lost" in x for x in d["problems"])
        # 3 s of run: the window still spans the whole run, around the gap
        assert d["traverse_time_s"] == pytest.approx(3.0 - 0.01, abs=0.02)
    if cmd[0] == "export":
        rows = (tmp_path / "out" / "odom.csv").read_text().splitlines()
        with BagReader(q) as r:
            lost_odom = [x.per_topic.get("/odom", 0) for x in r.verify()]
        assert len(rows) - 1 == counts["/odom"] - sum(lost_odom) > 0
    assert _sha(q) == before


@pytest.fixture(scope="module")
def garbled(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, list[int]]:
    """A sound file whose /odom has two undecodable messages (cut CDR)."""
    from rclpy.serialization import serialize_message

    p = tmp_path_factory.mktemp("und") / "garbled.mcap"
    run = SynthRun()
    topics = [t for t in TOPICS if t.topic in ("/odom", "/joint_states", "/clock")]
    bad_times = []
    n = 0
    with BagWriter(p) as w:
        for tp in topics:
            w.add_topic(tp.topic, tp.type_name, [QosProfile()])
        for i in range(200):
            t = i / 100
            lt = 1_700_000_000_000_000_000 + i * 10_000_000
            for tp in topics:
                data = serialize_message(run.message(tp.topic, t))
                if tp.topic == "/odom":
                    n += 1
                    if i in (50, 120):
                        data = data[:30]
                        bad_times.append(lt)
                w.write(tp.topic, data, lt)
    return p, n, bad_times


def test_undecodable_messages_are_counted_with_their_times_the_rest_exported(
        tmp_path: Path, garbled: tuple[Path, int, list[int]],
        capsys: pytest.CaptureFixture[str]) -> None:
    p, n, bad = garbled
    before = _sha(p)
    assert main(["bag", "export", str(p), "--csv", str(tmp_path / "csv")]) == 2
    out, err = capsys.readouterr()
    assert "/odom: 2 undecodable messages skipped" in err
    assert f"{bad[0] * 1e-9:.9f}" in err and f"{bad[1] * 1e-9:.9f}" in err
    rows = (tmp_path / "csv" / "odom.csv").read_text().splitlines()
    assert len(rows) == 1 + n - 2  # header + every decodable /odom message
    assert "/joint_states: 200 rows" in out
    for cmd in (["summary"], ["plot", "--out", str(tmp_path / "p.png")]):
        assert main(["bag", *cmd[:1], str(p), *cmd[1:]]) == 2
        err = capsys.readouterr().err
        assert "/odom: 2 undecodable messages skipped" in err
    assert main(["bag", "summary", str(p), "--json", "--allow-damaged"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["effective_work_J"] > 0 and d["path_length_m"] == pytest.approx(0.05 * 1.99,
                                                                             rel=1e-6)
    assert _sha(p) == before


def test_plot_out_dir_names_the_file_and_empty_bags_are_refused(
        tmp_path: Path, sound: tuple[Path, dict[str, int]],
        capsys: pytest.CaptureFixture[str]) -> None:
    p, _ = sound
    out_dir = tmp_path / "plots"
    out_dir.mkdir()
    assert main(["bag", "plot", str(p), "--out", str(out_dir)]) == 0
    line = capsys.readouterr().out.strip()
    assert line == f"written: {out_dir / 'sound.png'}" and (out_dir / "sound.png").is_file()
    # a bag with none of the topics a plot needs
    empty = tmp_path / "other.mcap"
    write_bag(str(empty), duration=0.5,
              topics=[t for t in TOPICS if t.topic in ("/clock", "/imu/data")])
    for cmd in (["plot", str(empty), "--out", str(tmp_path / "e.png")],
                ["compare", str(empty), f"{p}=ok", "--out", str(tmp_path / "c.png")]):
        assert main(["bag", *cmd]) == 2
        err = capsys.readouterr().err
        assert "nothing to plot" in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "e.png").exists() and not (tmp_path / "c.png").exists()


def test_player_refuses_a_damaged_bag_unless_allowed(
        damaged: tuple[Path, int, int, int]) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from slipctl.nodes.player import Player
    from slipctl.ros.paramspec import NodeParameterError

    q, k, n, lost = damaged
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(NodeParameterError,
                           match=rf"chunk {k} of {n}.*{lost} messages lost.*allow-damaged"):
            Player(context=ctx, parameter_overrides=[Parameter("bag", value=str(q))])
        player = Player(context=ctx, parameter_overrides=[
            Parameter("bag", value=str(q)), Parameter("allow_damaged", value=True),
            Parameter("start_delay", value=30.0)])
        assert len(player.reader.losses) == 1
        player.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
