"""Fig. 11 of the paper: the wheel tracks of M1 and M3 over the terrain, from the bags."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def plot_fig11(bags: dict[str, str], terrain: str, seed: int | None, out: Path) -> None:
    """Fig. 11: the terrain (height map) with the body and wheel-centre tracks of runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from slipctl.bag.container.reader import BagReader
    from slipctl.core.kinematics.rotations import rotation_from_quaternion
    from slipctl.core.kinematics.tree import wheel_centres
    from slipctl.core.rover.preset import load_rover
    from slipctl.core.terrain.heightfield import load_terrain

    hf = load_terrain(terrain, seed=seed)
    rover = load_rover()
    xs = np.linspace(-0.5, 4.8, 400)
    ys = np.linspace(-0.6, 0.6, 120)
    X, Y = np.meshgrid(xs, ys)
    Z = hf.height(X.ravel(), Y.ravel()).reshape(X.shape)
    fig, ax = plt.subplots(figsize=(11, 3.6))
    im = ax.contourf(X, Y, 100 * Z, levels=30, cmap="terrain")
    fig.colorbar(im, ax=ax, label="terrain height [cm]")
    styles = ["-", "--", ":", "-."]
    for k, (label, path) in enumerate(bags.items()):
        with BagReader(path) as reader:
            tracks = _wheel_tracks(reader, rover, rotation_from_quaternion, wheel_centres)
        if tracks is None:
            continue
        body, wheels = tracks
        ax.plot(body[:, 0], body[:, 1], color="k", ls=styles[k % 4], lw=1.0,
                label=f"{label} body")
        for i in range(4):
            ax.plot(wheels[:, i, 0], wheels[:, i, 1], color=f"C{i}", ls=styles[k % 4], lw=0.8,
                    label=f"{label} wheel {i + 1}" if k == 0 else None)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title(f"Fig. 11: {terrain} and wheel trajectories")
    ax.legend(fontsize=7, ncol=4, loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _wheel_tracks(reader: Any, rover: Any, to_R: Any, centres: Any
                  ) -> tuple[np.ndarray, np.ndarray] | None:
    """Body positions (n, 3) and wheel centres (n, 4, 3) from /odom + /joint_states."""
    odom: list[tuple[float, Any]] = []
    rockers: list[tuple[float, tuple[float, float]]] = []
    for raw, msg in reader.decoded(["/odom", "/joint_states"]):
        st = msg["header"]["stamp"]
        t = st["sec"] + 1e-9 * st["nanosec"]
        if raw.channel.topic == "/odom":
            odom.append((t, msg["pose"]["pose"]))
        else:
            names = list(msg["name"])
            pos = msg["position"]
            left, right = (float(pos[names.index(j)]) for j in rover.rocker_joints)
            rockers.append((t, (left, right)))
    if not odom or not rockers:
        return None
    tq = np.array([t for t, _ in rockers])
    qs = np.array([q for _, q in rockers])
    body, wheels = [], []
    for t, pose in odom[::5]:
        p, o = pose["position"], pose["orientation"]
        q = (float(np.interp(t, tq, qs[:, 0])), float(np.interp(t, tq, qs[:, 1])))
        R = to_R(o["x"], o["y"], o["z"], o["w"])
        pos = np.array([p["x"], p["y"], p["z"]])
        body.append(pos)
        wheels.append(centres(rover.geometry, pos, R, q))
    return np.array(body), np.array(wheels)
