"""GNSS fixes as a motion source (issue 21 item 6): a Husky-like outdoor run.

A 350 m path of gentle curves at ~0.9 m/s over 6.5 minutes, NavSatFix at 2.5 Hz
with 0.8 m of noise (covariance given), wheel odometry at 20 Hz counting 5 % more
than the ground (slip 0.05).  Two noises: white, and an SBAS-like slow wander
(Gauss-Markov, 20 s) with which a raw polyline reads ~10 % long.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from slipctl.cli.main import main
from slipctl.core.offline.gnss import enu, motion_from_fixes
from slipctl.core.offline.trajectory import TrajectoryError, path_length
from test.support.gnss_tracks import header_msg, odometry_cdr

RATE, T, LENGTH, SIGMA = 2.5, 390.0, 350.0, 0.8
LAT0, LON0 = 45.0, 7.0
ODOM_SLIP = 0.05


def _path() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tg = np.linspace(0.0, T, 200_001)
    v = 1.0 + 0.2 * np.sin(2 * math.pi * tg / 60.0)
    yaw = 0.6 * np.sin(2 * math.pi * tg / 120.0) + 0.3 * np.sin(2 * math.pi * tg / 47.0)
    dx, dy = np.cos(yaw) * v, np.sin(yaw) * v
    x = np.concatenate([[0.0], np.cumsum(0.5 * (dx[1:] + dx[:-1]) * np.diff(tg))])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (dy[1:] + dy[:-1]) * np.diff(tg))])
    k = LENGTH / float(np.sum(np.hypot(np.diff(x), np.diff(y))))
    return tg, x * k, y * k


def _noise(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    if kind == "white":
        return rng.normal(0.0, SIGMA, (n, 2))
    a = math.exp(-1.0 / (RATE * 20.0))
    e = np.zeros((n, 2))
    e[0] = rng.normal(0.0, SIGMA, 2)
    w = rng.normal(0.0, SIGMA * math.sqrt(1 - a * a), (n, 2))
    for i in range(1, n):
        e[i] = a * e[i - 1] + w[i]
    return e + rng.normal(0.0, 0.05, (n, 2))


def _fixes(kind: str, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(t, lat, lon, true length [m] in the local plane)."""
    rng = np.random.default_rng(seed)
    tg, x, y = _path()
    t = np.arange(0.0, T, 1 / RATE)
    e = _noise(rng, t.size, kind)
    east, north = np.interp(t, tg, x) + e[:, 0], np.interp(t, tg, y) + e[:, 1]
    # small offsets: latitude and longitude by the local radii of curvature
    e2 = (1 / 298.257223563) * (2 - 1 / 298.257223563)
    s = math.sin(math.radians(LAT0))
    rn = 6378137.0 / math.sqrt(1 - e2 * s * s)
    rm = rn * (1 - e2) / (1 - e2 * s * s)
    lat = LAT0 + np.degrees(north / rm)
    lon = LON0 + np.degrees(east / (rn * math.cos(math.radians(LAT0))))
    dense = enu(LAT0 + np.degrees(y[::20] / rm),
                LON0 + np.degrees(x[::20] / (rn * math.cos(math.radians(LAT0)))),
                np.zeros(x[::20].size), (LAT0, LON0, 0.0))
    true = float(np.sum(np.linalg.norm(np.diff(dense[:, :2], axis=0), axis=1)))
    return t, lat, lon, true


@pytest.mark.parametrize("kind", ["white", "wander"])
def test_350_m_with_08_m_noise_within_2_percent(kind: str) -> None:
    t, lat, lon, true = _fixes(kind)
    cov = np.zeros((t.size, 9))
    cov[:, 0] = cov[:, 4] = SIGMA**2
    m, g = motion_from_fixes(t, lat, lon, np.zeros(t.size), np.zeros(t.size), cov,
                             np.full(t.size, 2))
    assert true == pytest.approx(LENGTH, rel=2e-3)
    assert path_length(m, t[0], t[-1]) == pytest.approx(true, rel=0.02)
    # the raw polyline is what the smoothing is for: far longer (white) or ~10 % (wander)
    assert g.raw_length > 1.05 * true
    assert g.sigma == pytest.approx(SIGMA) and g.sigma_source == "fix covariance"


def test_fixes_rejected_by_status_and_covariance_and_no_fix_at_all() -> None:
    t, lat, lon, true = _fixes("white", 2)
    status = np.zeros(t.size)
    status[::10] = -1                              # 10 % without a fix
    cov = np.zeros((t.size, 9))
    cov[:, 0] = cov[:, 4] = SIGMA**2
    cov[5::50, 0] = cov[5::50, 4] = 400.0          # 20 m: rejected
    lat = lat.copy()
    lat[5::50] += 1e-3                             # ... and 110 m off
    m, g = motion_from_fixes(t, lat, lon, np.zeros(t.size), status, cov, np.full(t.size, 2))
    assert g.no_fix == int((status < 0).sum()) and g.too_uncertain == 20
    assert path_length(m, t[0], t[-1]) == pytest.approx(true, rel=0.02)
    with pytest.raises(TrajectoryError, match=r"0 usable fixes of 975 \(975 without a fix"):
        motion_from_fixes(t, lat, lon, np.zeros(t.size), np.full(t.size, -1))


def _bag(folder: Path, fix: bool = True) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    Ty = ts.types
    t, lat, lon, _ = _fixes("wander", 3)
    tg, x, y = _path()

    t0 = 1_700_000_000.0
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        msgs = []
        cf = w.add_connection("/fix", "sensor_msgs/msg/NavSatFix", typestore=ts)
        for k in range(t.size):
            cov = np.zeros(9)
            cov[0] = cov[4] = SIGMA**2
            cov[8] = 4.0
            m = Ty["sensor_msgs/msg/NavSatFix"](
                header=header_msg(ts, t0 + t[k], "gps"),
                status=Ty["sensor_msgs/msg/NavSatStatus"](status=0 if fix else -1, service=1),
                latitude=lat[k], longitude=lon[k], altitude=200.0, position_covariance=cov,
                position_covariance_type=2)
            msgs.append((t0 + t[k], cf, ts.serialize_cdr(m, "sensor_msgs/msg/NavSatFix")))
        co = w.add_connection("/husky_velocity_controller/odom", "nav_msgs/msg/Odometry",
                              typestore=ts)
        to = np.arange(0.0, T, 0.05)
        ox, oy = (np.interp(to, tg, a) / (1.0 - ODOM_SLIP) for a in (x, y))
        for k in range(to.size):      # wheel odometry: a constant 0.9 m/s on its own path
            msgs.append((t0 + to[k], co, odometry_cdr(ts, t0 + to[k], ox[k], oy[k], 0.9)))
        msgs.sort(key=lambda e: e[0])
        for stamp, c, data in msgs:
            w.write(c, round(stamp * 1e9), data)


def test_bag_summary_odometry_against_gnss(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "husky"
    _bag(bag)
    assert main(["bag", "summary", str(bag), "--motion", "/fix", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["path_length_m"] == pytest.approx(LENGTH, rel=0.02)
    og = d["odometry_vs_gnss"]
    assert og["odometry_topic"] == "/husky_velocity_controller/odom"
    # the odometry counts 1 / (1 - 0.05) of the ground: the aggregate slip is 0.05
    assert og["aggregate_slip"] == pytest.approx(ODOM_SLIP, abs=0.02)
    assert main(["bag", "slip", str(bag), "--motion", "/fix"]) == 2
    err = capsys.readouterr().err
    assert "per-wheel slip is not computed from /fix" in err and err.count("\n") == 1


def test_a_gps_without_a_fix_says_so_in_one_line(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "nofix"
    _bag(bag, fix=False)
    # the only motion is the fix track and there are no encoders: nothing to summarise
    assert main(["bag", "summary", str(bag), "--motion", "/fix"]) == 2
    err = capsys.readouterr().err
    assert "0 usable fixes of 975 (975 without a fix" in err and err.count("\n") == 1
