"""The live slip estimator against ``bag slip`` at the player's rate (issue 29 item 2).

The constructed hold recording of test_live_holds (:mod:`test.support.mocap_holds`:
30 s, holds 5 % of the time, 169 Hz poses, 49 Hz encoders) played by the player in its
own process (``python -m slipctl.nodes.player BAG --rate R``) into ``slip_estimator`` in
another (the parameters of test_live_holds, the production EventsExecutor), ``--plays``
times.  Per play: the share of the poses and joint states the node took, the per-wheel
median of ``~/slip_trusted`` against the true slips, ``bag slip`` on the same bag and
the first play; and the node's CPU time per pose.  Both processes pinned to ``--cpu``
(one core: the machine is shared); ``--burn N``: N busy loops pinned there too, a
loaded machine made on purpose (each takes its share of the core); ``--max-rate HZ``
the node's ``max_estimate_rate``.  Run: ``python -m benchmarks.bench_live_slip
[--rate 4] [--plays 2] [--cpu 1] [--burn 0] [--max-rate 0]``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _support() -> tuple[Any, Any]:
    """test.support's mecanum and mocap_holds modules (the constructed recording), as
    modules mypy does not follow into (the tests' own typing is not this script's)."""
    return (importlib.import_module("test.support.mecanum"),
            importlib.import_module("test.support.mocap_holds"))


def _node(out: Path, desc: Path, idle: float, max_rate: float = 0.0) -> None:
    """The estimator process: spin until ``idle`` [s] without a pose after the first."""
    import rclpy
    from rclpy.parameter import Parameter

    from slipctl.nodes.slip_estimator import SlipEstimatorNode
    from slipctl.ros.convert import array_message
    from slipctl.ros.entry import make_executor
    mecanum, mocap_holds = _support()

    rclpy.init()
    est = SlipEstimatorNode(cli_args=[
        "--ros-args", "-r", f"/odom:={mocap_holds.POSE_TOPIC}",
        "-r", f"/joint_states:={mocap_holds.JOINT_TOPIC}"], parameter_overrides=[
        Parameter("rover", value=str(desc)), Parameter("motion_type", value="pose"),
        Parameter("gear_ratio", value=mecanum.GEAR),
        Parameter("clock_offset", value=mecanum.OFFSET),
        Parameter("clock_offset_window", value=0.0),
        Parameter("max_estimate_rate", value=max_rate)])
    sent: list[bytes] = []
    est._pub_trusted.publish = sent.append
    joints = [0]
    add = est._tracker.add_joints

    def counted(*a: object) -> object:
        joints[0] += 1
        return add(*a)  # type: ignore[arg-type]

    est._tracker.add_joints = counted  # type: ignore[method-assign,assignment]
    pending = [0]
    add_odom = est._tracker.add_odometry

    def waiting(*a: object) -> object:
        pending[0] = max(pending[0], est._tracker.pending + 1)
        return add_odom(*a)  # type: ignore[arg-type]

    est._tracker.add_odometry = waiting  # type: ignore[method-assign,assignment]
    problems: dict[str, int] = {}      # by key, the drops of the wait among them
    report = est._log.report

    def said(p: object) -> None:
        key = getattr(p, "key", None)
        if key is not None:
            problems[key] = problems.get(key, 0) + 1
        report(p)  # type: ignore[arg-type]

    est._log.report = said  # type: ignore[method-assign,assignment]
    ex = make_executor("events")
    ex.add_node(est)
    print("ready", flush=True)
    counts = est._intake.poses.counts  # type: ignore[union-attr]
    last_n, last_t, cpu0, first = 0, time.monotonic(), 0.0, False
    while True:
        ex.spin_once(timeout_sec=0.1)
        n = counts["samples"]
        if n != last_n:
            if not first:
                first, cpu0 = True, time.thread_time()
            last_n, last_t = n, time.monotonic()
        elif first and time.monotonic() - last_t > idle:
            break
    cpu = time.thread_time() - cpu0
    trusted = [list(array_message(b)[1]) for b in sent]
    out.write_text(json.dumps({"poses": counts["samples"], "joints": joints[0],
                               "cpu": cpu, "trusted": trusted,
                               "problems": problems,
                               "dropped": est._tracker.status.dropped,
                               "skipped": est._tracker.skipped,
                               "max_pending": pending[0]}))
    est.destroy_node()
    ex.shutdown()
    rclpy.shutdown()


def _offline(bag: Path, desc: Path) -> np.ndarray:
    from slipctl.cli.main import main
    mecanum, _ = _support()

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        main(["bag", "slip", str(bag), "--description", str(desc), "--gear-ratio",
              str(mecanum.GEAR), "--json"])
    return np.array([w["median"] for w in json.loads(buf.getvalue())["wheels"].values()])


def _play(bag: Path, desc: Path, rate: float, cpu: str, work: Path, k: int,
          max_rate: float) -> dict:
    out = work / f"play{k}.json"
    pin = ["taskset", "-c", cpu] if cpu else []
    env = {**os.environ, "PYTHONPATH": f"{ROOT}:{os.environ.get('PYTHONPATH', '')}"}
    node = subprocess.Popen([*pin, sys.executable, "-m", "benchmarks.bench_live_slip",
                             "--node", str(out), "--desc", str(desc), "--max-rate",
                             str(max_rate)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert node.stdout is not None
    while "ready" not in node.stdout.readline():
        pass
    subprocess.run([*pin, sys.executable, "-m", "slipctl.nodes.player", str(bag), "--rate",
                    str(rate), "--start-delay", "2", "--no-clock"], cwd=ROOT, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300,
                   check=True)
    node.wait(timeout=120)
    return json.loads(out.read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", maxsplit=1)[0])
    ap.add_argument("--rate", type=float, default=4.0)
    ap.add_argument("--plays", type=int, default=2)
    ap.add_argument("--cpu", default="1", help="taskset core list ('' for none)")
    ap.add_argument("--burn", type=int, default=0, help="busy loops on --cpu")
    ap.add_argument("--max-rate", type=float, default=0.0,
                    help="the node's max_estimate_rate [Hz] (0: every sample)")
    ap.add_argument("--node", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--desc", type=Path, help=argparse.SUPPRESS)
    ns = ap.parse_args()
    if ns.node is not None:
        _node(ns.node, ns.desc, idle=3.0, max_rate=ns.max_rate)
        return
    import yaml

    mecanum, mocap_holds = _support()

    work = Path(tempfile.mkdtemp(prefix="bench_live_slip_"))
    bag, desc = work / "holds.mcap", work / "mecanum4.yaml"
    r = mocap_holds.write_bag(bag, 4, 0.05, 30.0)
    desc.write_text(yaml.safe_dump(mecanum.description_yaml()))
    n_pose, n_joint = len(np.asarray(r["t_pose"])), len(np.asarray(r["t_enc"]))
    offline = _offline(bag, desc)
    print(f"load {os.getloadavg()[0]:.1f}; truth {mecanum.SLIPS}; bag slip {offline}")
    pin = ["taskset", "-c", ns.cpu] if ns.cpu else []
    burn = [subprocess.Popen([*pin, sys.executable, "-c", "while True: pass"])
            for _ in range(ns.burn)]
    try:
        _report(bag, desc, ns, work, offline, n_pose, n_joint)
    finally:
        for b in burn:
            b.kill()
            b.wait()


def _report(bag: Path, desc: Path, ns: argparse.Namespace, work: Path,
            offline: np.ndarray, n_pose: int, n_joint: int) -> None:
    mecanum, _ = _support()

    meds: list[np.ndarray] = []
    for k in range(ns.plays):
        got = _play(bag, desc, ns.rate, ns.cpu, work, k, ns.max_rate)
        tr = np.array(got["trusted"], float)
        med = np.nanmedian(tr, axis=0)
        meds.append(med)
        print(f"play {k + 1}: poses {got['poses']}/{n_pose} "
              f"({100 * got['poses'] / n_pose:.0f} %), joints {got['joints']}/{n_joint}, "
              f"estimates {len(tr)}, trusted/wheel {np.isfinite(tr).sum(axis=0).min()}, "
              f"cpu {1e6 * got['cpu'] / max(got['poses'], 1):.0f} us/pose; median {med}; "
              f"-truth max {np.max(np.abs(med - mecanum.SLIPS)):.4f}, -bag slip max "
              f"{np.max(np.abs(med - offline)):.4f}, -play 1 max "
              f"{np.max(np.abs(med - meds[0])):.4f}; problems {got['problems']}, "
              f"most odometry waiting {got['max_pending']}, dropped {got.get('dropped')}, "
              f"skipped (max rate) {got.get('skipped')}; "
              f"load {os.getloadavg()[0]:.1f}",
              flush=True)


if __name__ == "__main__":
    main()
