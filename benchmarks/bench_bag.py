"""Bag benchmarks: writer and recorder throughput, ``bag info`` / ``bag summary`` on 100 MB.

    python -m benchmarks.bench_bag [--size-mb 100] [--write]

1. Writer: our BagWriter against the raw ``mcap`` Writer on the same serialized
   messages (the simulator's topic set), zstd chunks of 1 MiB.
2. Recorder: recorder and a stand-in simulator in separate processes; the topic
   set is published at k times its rates for 3 s; the highest k with recorded
   counts == published counts is the sustained rate without drops.
3. A bag of about --size-mb MB (noisy values, so it compresses like real data) is
   written to a temporary folder; ``slipctl bag info`` and ``slipctl bag summary``
   are timed on it (wall time of the command, process start included).

With --write it updates the ``bag`` section of docs/BENCHMARKS.md, like the other scripts.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def messages(n_seconds: float, noisy: bool, seed: int = 1) -> list[tuple[str, str, bytes, int]]:
    """(topic, type, data, log_ns) of the synthetic topic set over n_seconds of sim time."""
    from rclpy.serialization import serialize_message

    from test.support.synthetic import SynthRun, schedule, topic_set

    rng = np.random.default_rng(seed)
    run = SynthRun()
    out = []
    for t, tp in schedule(topic_set(), n_seconds):
        m = run.message(tp.topic, t)
        if noisy:
            if tp.topic == "/joint_states":
                m.position = list(m.position + rng.normal(0, 1e-3, 10))
                m.velocity = list(m.velocity + rng.normal(0, 1e-3, 10))
                m.effort = list(m.effort + rng.normal(0, 1e-2, 10))
            elif tp.topic == "/odom":
                m.pose.pose.position.y = float(rng.normal(0, 1e-3))
                m.twist.twist.linear.x += float(rng.normal(0, 1e-3))
                m.pose.covariance = rng.normal(0, 1e-4, 36)
            elif tp.topic == "/imu/data":
                m.angular_velocity.x = float(rng.normal(0, 1e-2))
                m.linear_acceleration.x = float(rng.normal(0, 1e-2))
            elif tp.topic.startswith("/sim/wheel_wrench"):
                m.wrench.force.x = float(rng.normal(0, 1.0))
        out.append((tp.topic, tp.type_name, serialize_message(m),
                    1_700_000_000_000_000_000 + round(t * 1e9)))
    return out


def bench_writers(tmp: Path, msgs: list[tuple[str, str, bytes, int]]) -> dict[str, float]:
    """Messages/s of our writer and of the raw mcap Writer on the same messages."""
    from mcap.writer import CompressionType, Writer

    from slipctl.bag.container.writer import BagWriter, QosProfile
    from slipctl.bag.decoding import msgdefs

    types = dict.fromkeys((t, ty) for t, ty, _, _ in msgs)
    best_ours = best_raw = 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        with BagWriter(tmp / "ours.mcap") as w:
            for topic, ty in types:
                w.add_topic(topic, ty, [QosProfile()])
            for topic, _, data, lt in msgs:
                w.write(topic, data, lt)
        best_ours = max(best_ours, len(msgs) / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        with (tmp / "raw.mcap").open("wb") as f:
            raw = Writer(f, chunk_size=1 << 20, compression=CompressionType.ZSTD)
            raw.start(profile="ros2", library="raw")
            ids = {}
            schemas: dict[str, int] = {}
            for topic, ty in types:
                if ty not in schemas:
                    schemas[ty] = raw.register_schema(ty, "ros2msg",
                                                      msgdefs.full_definition(ty).encode())
                ids[topic] = raw.register_channel(topic, "cdr", schemas[ty])
            for topic, _, data, lt in msgs:
                raw.add_message(ids[topic], lt, data, lt)
            raw.finish()
        best_raw = max(best_raw, len(msgs) / (time.perf_counter() - t0))
    return {"ours": best_ours, "raw": best_raw, "messages": len(msgs),
            "mean_bytes": float(np.mean([len(m[2]) for m in msgs]))}


PUB = ("import sys; from test.support.synthetic import publish; "
       "publish(duration=3.0, clock_hz=1000.0*float(sys.argv[1]), "
       "control_hz=100.0*float(sys.argv[1]), depth=10)")


def bench_recorder(tmp: Path, factors: list[float]) -> list[dict[str, float]]:
    """Recorded vs published counts with the topic set at k x its rates."""
    from slipctl.bag.container.reader import BagReader

    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rows = []
    for k in factors:
        out = tmp / f"rec_{k:g}.mcap"
        rec = subprocess.Popen([sys.executable, "-m", "slipctl.nodes.recorder", "-o", str(out),
                                "--discovery-period", "0.2"], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            res = subprocess.run([sys.executable, "-c", PUB, str(k)], env=env, text=True,
                                 capture_output=True, timeout=120, check=True)
        finally:
            rec.send_signal(signal.SIGINT)
            rec.wait(timeout=60)
        published = json.loads(res.stdout.strip().splitlines()[-1])
        with BagReader(out) as r:
            got = {r.channels[c].topic: n for c, n in r.stats.per_channel.items()}
            span = (r.stats.end - r.stats.start) * 1e-9
        n_pub = sum(published.values())
        n_rec = sum(got.get(t, 0) for t in published)
        rows.append({"factor": k, "published": n_pub, "recorded": n_rec,
                     "rate": n_rec / span if span > 0 else 0.0,
                     "drops": n_pub - n_rec})
        print(f"  recorder x{k:g}: published {n_pub}, recorded {n_rec}, "
              f"{rows[-1]['rate']:.0f} msg/s")
    return rows


def big_bag(path: Path, size_mb: float) -> tuple[int, float]:
    """Write ~size_mb MB of noisy synthetic run; returns (messages, sim seconds)."""
    from slipctl.bag.container.writer import BagWriter, QosProfile

    block = messages(10.0, noisy=True)
    types = dict.fromkeys((t, ty) for t, ty, _, _ in block)
    n = 0
    rep = 0
    with BagWriter(path) as w:
        for topic, ty in types:
            w.add_topic(topic, ty, [QosProfile()])
        while path.stat().st_size < size_mb * 1e6:
            for topic, _, data, lt in block:
                w.write(topic, data, lt + rep * 10_000_000_000)
            n += len(block)
            rep += 1
    return n, rep * 10.0


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size-mb", type=float, default=100.0)
    ap.add_argument("--factors", default="1,4,8,16", help="recorder rate multipliers")
    ap.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        print("writer ...")
        msgs = messages(20.0, noisy=True)
        w = bench_writers(tmp, msgs)
        print(f"  ours {w['ours']:.0f} msg/s, raw mcap {w['raw']:.0f} msg/s")
        print("recorder ...")
        rows = bench_recorder(tmp, [float(x) for x in a.factors.split(",")])
        print(f"{a.size_mb:g} MB bag ...")
        big = tmp / "big.mcap"
        n, secs = big_bag(big, a.size_mb)
        size = big.stat().st_size / 1e6
        t_info = min(timed(["slipctl", "bag", "info", str(big)]) for _ in range(3))
        t_sum = timed(["slipctl", "bag", "summary", str(big), "--json"])
        print(f"  {size:.0f} MB, {n} messages: info {t_info:.2f} s, summary {t_sum:.1f} s")
    ok = [r for r in rows if r["drops"] == 0]
    best = max(ok, key=lambda r: r["rate"]) if ok else None
    lines = [
        f"Measured by `python -m benchmarks.bench_bag` on {platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}.",
        "",
        "| measurement | value |",
        "|---|---|",
        f"| BagWriter (ours), zstd 1 MiB chunks, sim topic set, mean {w['mean_bytes']:.0f} B/msg"
        f" | {w['ours']:,.0f} msg/s |",
        f"| raw `mcap` Writer, same messages and settings | {w['raw']:,.0f} msg/s |",
    ]
    for r in rows:
        lines.append(f"| recorder, topic set at x{r['factor']:g} rates (/clock "
                     f"{1000 * r['factor']:g} Hz, 12 topics at {100 * r['factor']:g} Hz), 3 s "
                     f"| {r['recorded']}/{r['published']} recorded, {r['rate']:,.0f} msg/s"
                     + (", **no drops**" if r["drops"] == 0 else f", {r['drops']} dropped")
                     + " |")
    if best:
        lines.append(f"| recorder: highest sustained rate without drops (tested) "
                     f"| {best['rate']:,.0f} msg/s |")
    lines += [
        f"| `slipctl bag info` on a {size:.0f} MB bag ({n:,} messages, {secs:.0f} s of run) "
        f"| {t_info:.2f} s |",
        f"| `slipctl bag summary` on the same bag | {t_sum:.1f} s |",
        "",
        "The recorder spins rclpy's EventsExecutor; the stand-in publisher uses reliable "
        "keep-last 10, so a recorder stall over 10 messages of a topic drops them. Both are "
        "Python processes on the same 2 cores. The simulator's set at nominal rates is "
        "2,200 msg/s.",
    ]
    text = "\n".join(lines)
    print(text)
    if a.write:
        from slipctl.docsgen import update_section

        update_section(ROOT / "docs" / "BENCHMARKS.md", "bag",
                       "## Bags: recording, writing, inspection\n\n" + text,
                       title="Benchmarks")
    return 0


if __name__ == "__main__":
    sys.exit(main())
