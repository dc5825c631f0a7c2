"""Reader robustness: truncation (what a SIGKILL leaves), corruption, non-ros2 files, CLI."""

from __future__ import annotations

from pathlib import Path

import pytest

from slipctl.bag.container.reader import BagError, BagReader
from slipctl.cli.main import main
from test.support.synthetic import topic_set, write_bag


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, int]]:
    p = tmp_path_factory.mktemp("rd") / "b.mcap"
    counts = write_bag(str(p), duration=1.0, chunk_size=16 * 1024,
                       topics=topic_set(clock_hz=100.0))
    return p, counts


def test_complete_bag_reads_from_summary(bag: tuple[Path, dict[str, int]]) -> None:
    p, counts = bag
    with BagReader(p) as r:
        assert r.problems == [] and r.has_summary
        assert r.stats.message_count == sum(counts.values())
        assert sum(1 for _ in r.messages()) == sum(counts.values())
        assert r.stats.chunk_count > 5  # 16 KiB chunks: several, so cuts land between


@pytest.mark.parametrize("frac", [0.15, 0.5, 0.85, 0.999])
def test_truncated_bag_recovers_every_complete_chunk(
        tmp_path: Path, bag: tuple[Path, dict[str, int]], frac: float) -> None:
    p, _ = bag
    data = p.read_bytes()
    cut = int(len(data) * frac)
    q = tmp_path / "cut.mcap"
    q.write_bytes(data[:cut])
    # expected: the messages of the chunks that end at or before the cut
    with BagReader(p) as full:
        expected = 0
        from mcap.reader import make_reader

        with p.open("rb") as f:
            summ = make_reader(f).get_summary()
            assert summ is not None
            for ci in summ.chunk_indexes:
                if ci.chunk_start_offset + ci.chunk_length <= cut:
                    expected += _messages_in_chunk(full, ci.chunk_start_offset)
    with BagReader(q) as r:
        assert not r.has_summary
        assert any("footer" in m for m in r.problems)
        assert r.stats.message_count == expected
        assert sum(1 for _ in r.messages()) == expected
        assert expected > 0 or frac < 0.2


def _messages_in_chunk(reader: BagReader, offset: int) -> int:
    import struct

    from slipctl.bag.container.records import Buf, decompress, records

    with reader.path.open("rb") as f:
        f.seek(offset)
        head = f.read(9)
        (n,) = struct.unpack_from("<Q", head, 1)
        b = Buf(f.read(n))
        b.pos += 16
        usize = b.u64()
        b.pos += 4
        comp = b.string()
        inner = decompress(comp, b.raw(b.u64()), usize)
    return sum(1 for op, _ in records(inner) if op == 5)


def test_damaged_chunk_is_reported_and_reading_stops(
        tmp_path: Path, bag: tuple[Path, dict[str, int]]) -> None:
    p, _ = bag
    data = bytearray(p.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = bytes(64)  # zero a stretch inside some chunk
    q = tmp_path / "bad.mcap"
    q.write_bytes(bytes(data[: len(data) - 40]))  # and drop the footer: forces a scan
    with BagReader(q) as r:
        assert any("damaged" in m or "truncated" in m for m in r.problems), r.problems
        assert r.stats.message_count > 0


def test_not_mcap_empty_and_missing(tmp_path: Path) -> None:
    (tmp_path / "x.mcap").write_text("hello")
    (tmp_path / "e.mcap").write_bytes(b"")
    with pytest.raises(BagError, match="not an MCAP file"):
        BagReader(tmp_path / "x.mcap")
    with pytest.raises(BagError, match="empty"):
        BagReader(tmp_path / "e.mcap")
    with pytest.raises(BagError, match="no such file"):
        BagReader(tmp_path / "nope.mcap")


def test_non_ros2_profile_is_flagged(tmp_path: Path) -> None:
    from mcap.writer import Writer

    p = tmp_path / "other.mcap"
    with p.open("wb") as f:
        w = Writer(f)
        w.start(profile="", library="x")
        sid = w.register_schema("j", "jsonschema", b"{}")
        cid = w.register_channel("/j", "json", sid)
        w.add_message(cid, 1, b"{}", 1)
        w.finish()
    with BagReader(p) as r:
        assert r.stats.message_count == 1
        assert any("not 'ros2'" in m for m in r.problems)


@pytest.mark.parametrize("cmd", [["info"], ["info", "--json"], ["echo", "/odom"],
                                 ["summary"]])
def test_cli_reports_then_exits_2_on_bad_files(
        tmp_path: Path, bag: tuple[Path, dict[str, int]], cmd: list[str],
        capsys: pytest.CaptureFixture[str]) -> None:
    p, _ = bag
    q = tmp_path / "cut.mcap"
    q.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    code = main(["bag", cmd[0], str(q), *cmd[1:]])
    out, err = capsys.readouterr()
    assert code == 2
    assert "Traceback" not in err and err.count("\n") == 1 and "error:" in err
    if cmd[0] == "info":
        assert "/joint_states" in out  # what is readable is still reported
    (tmp_path / "junk.mcap").write_bytes(b"\x00" * 100)
    assert main(["bag", cmd[0], str(tmp_path / "junk.mcap"), *cmd[1:]]) == 2
    assert "not an MCAP file" in capsys.readouterr().err


def test_cli_info_and_echo_on_sound_bag(bag: tuple[Path, dict[str, int]],
                                        capsys: pytest.CaptureFixture[str]) -> None:
    import json

    p, counts = bag
    assert main(["bag", "info", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {t["topic"]: t["count"] for t in d["topics"]} == counts
    assert d["compression"] == ["zstd"] and d["problems"] == []
    assert main(["bag", "echo", str(p), "/cmd_vel", "--limit", "2"]) == 0
    out = capsys.readouterr().out
    assert out.count("---") == 2 and "linear: {x: 0.05" in out
    assert main(["bag", "echo", str(p), "/nope"]) == 2
