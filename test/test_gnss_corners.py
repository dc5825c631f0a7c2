"""GNSS path length on tracks with corners and turns (issue 29 item 6).

The tracks of test/support/gnss_tracks.py (squares with 1 m corners and with turns
on the spot, a lawnmower of 2 m U-turns, S-arcs, 120 deg zigzags, a straight line:
0.8 m white noise, a 0.5 m / 30 s wander, 2.5 Hz).  The length of a smoothed
velocity cut their corners (-2.4 to -4.1 % on the mean of ten seeds); the projected
steps of slipctl.core.offline.gnss do not.  What is left on one track is the
noise's: the wander moves each leg's ends by sqrt(2 (1 - exp(-T / 30 s))) 0.5 m
(~0.6 m for a 40 s leg), and eight to twenty legs add that up to 0.5-1 % of the
track's length; so the bias is checked on the mean of ten seeds, one track with
twice that.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slipctl.core.offline.gnss import motion_from_fixes, projected_speed
from slipctl.core.offline.trajectory import path_length
from test.support import gnss_tracks


def _errors(name: str, seeds: range) -> tuple[np.ndarray, np.ndarray]:
    """Relative errors [-] of the path length and of the smoothed speed's length."""
    new, old = [], []
    for seed in seeds:
        t, lat, lon, length, _ = gnss_tracks.fixes(name, seed)
        m, g = motion_from_fixes(t, lat, lon, np.zeros(t.size), np.zeros(t.size))
        new.append(path_length(m, t[0], t[-1]) / length - 1.0)
        old.append(g.speed_length / length - 1.0)
    return np.array(new), np.array(old)


def test_the_true_length_of_a_square() -> None:
    # two laps of a 40 m square with corners of 1 m radius: 8 (38 + pi / 2) m
    s, _ = gnss_tracks.path("square")
    assert s[-1] == pytest.approx(8 * (38.0 + np.pi / 2), rel=1e-4)


def test_clean_fixes_give_the_length() -> None:
    # no noise on the fixes (the correction still told 0.8 m): what is left is the
    # direction's smoothing through the corners, +0.05 to +0.41 % on the six tracks
    t, _, _, length, _ = gnss_tracks.fixes("zigzag", 1, wander=False)
    tg, xy, _ = gnss_tracks.drive("zigzag")
    p = np.stack([np.interp(t, tg, xy[:, 0]), np.interp(t, tg, xy[:, 1])], axis=1)
    v = projected_speed(t, p, 8.0, 0.8)
    assert float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t))) == pytest.approx(length,
                                                                               rel=0.005)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(gnss_tracks.TRACKS))
def test_no_corner_cut_on_ten_seeds(name: str) -> None:
    new, old = _errors(name, range(1, 11))
    assert abs(float(new.mean())) < 0.01, new
    assert np.all(np.abs(new) < 0.035), new          # about 3 x the noise's spread
    if name in ("lawnmower", "zigzag", "arcs"):
        assert float(old.mean()) < -0.02             # what the smoothing did


def test_bag_summary_path_length_on_a_zigzag(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    from slipctl.cli.main import main

    bag = tmp_path / "zigzag.mcap"
    length = gnss_tracks.write_bag(bag, "zigzag", 1)
    assert main(["bag", "summary", str(bag), "--motion", "/fix", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # one track: within twice the noise's ~0.6 % spread and the 1 % asked of the mean;
    # the smoothed speed read it -4.4 % short
    assert d["path_length_m"] == pytest.approx(length, rel=0.02)
    og = d["odometry_vs_gnss"]
    assert abs(og["aggregate_slip"]) < 0.02       # the odometry is the true path
