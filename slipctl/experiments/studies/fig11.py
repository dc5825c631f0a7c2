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
    from slipctl.core.kinematics.general import ChainKinematics
    from slipctl.core.kinematics.rotations import rotation_from_quaternion
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.core.terrain.heightfield import load_terrain

    hf = load_terrain(terrain, seed=seed)
    kin = ChainKinematics(default_rover().joint_table())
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
            tracks = _wheel_tracks(reader, kin, rotation_from_quaternion)
        if tracks is None:
            continue
        body, wheels = tracks
        ax.plot(body[:, 0], body[:, 1], color="k", ls=styles[k % 4], lw=1.0,
                label=f"{label} body")
        for i in range(wheels.shape[1]):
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


def _wheel_tracks(reader: Any, kin: Any, to_R: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """Body positions (n, 3) and wheel centres (n, w, 3) from /odom + /joint_states, the
    joints of ``kin`` (a ChainKinematics) interpolated to each odometry stamp."""
    names = kin.table.names
    odom: list[tuple[float, Any]] = []
    joints: list[tuple[float, list[float]]] = []
    for raw, msg in reader.decoded(["/odom", "/joint_states"]):
        st = msg["header"]["stamp"]
        t = st["sec"] + 1e-9 * st["nanosec"]
        if raw.channel.topic == "/odom":
            odom.append((t, msg["pose"]["pose"]))
        else:
            sent = list(msg["name"])
            pos = msg["position"]
            joints.append((t, [float(pos[sent.index(j)]) if j in sent else 0.0
                               for j in names]))
    if not odom or not joints:
        return None
    tq = np.array([t for t, _ in joints])
    qs = np.array([q for _, q in joints])
    body, wheels = [], []
    for t, pose in odom[::5]:
        p, o = pose["position"], pose["orientation"]
        q = np.array([np.interp(t, tq, qs[:, k]) for k in range(len(names))])
        R = to_R(o["x"], o["y"], o["z"], o["w"])
        pos = np.array([p["x"], p["y"], p["z"]])
        body.append(pos)
        wheels.append(kin.forward(pos, R, q).wheel_centres)
    return np.array(body), np.array(wheels)
