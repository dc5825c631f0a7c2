"""Fig. 7 (dynamic version), Fig. 11 and Fig. 12 from recorded runs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.experiments.engine.result import RunResult
from slipctl.experiments.engine.spec import RunSpec

#: The paper's angular-velocity ratios omega_w1/omega_w2 (and their inverses).
PAPER_RATIOS = (1.0, 1.05, 1.1, 1.2, 1.4, 1.7, 2.0)
#: Fig. 7 runs: 9 degree slope (full grade from x = 1.0 m), energy over 0.5 m.
FIG7_TERRAIN, FIG7_X = "slope_9", (1.3, 1.8)


def fig7_ratios() -> list[float]:
    """1, the paper's ratios above 1 and their inverses, ascending."""
    return sorted({*PAPER_RATIOS, *(1.0 / r for r in PAPER_RATIOS)})


def fig7_specs(bag_dir: Path, ratios: Sequence[float] | None = None,
               omega_base: float = 1.4) -> list[RunSpec]:
    """Fixed-ratio runs up the 9 degree slope (method RATIO)."""
    out = []
    for r in ratios or fig7_ratios():
        s = RunSpec(terrain=FIG7_TERRAIN, method="RATIO", ratio=r, omega_base=omega_base,
                    x_from=FIG7_X[0], x_to=FIG7_X[1], x_end=FIG7_X[1] + 0.05, t_limit=60.0)
        out.append(s.placed(bag=str(bag_dir / f"{s.label}.mcap")))
    return out


def quasistatic_fig7(ratios: Sequence[float], slope_deg: float = 9.0,
                     distance: float = 0.5) -> list[dict[str, float]]:
    """The quasi-static prediction at the same ratios (the model of Eq. 7-13)."""
    from slipctl.core.quasistatic.model import QuasiStaticModel
    from slipctl.core.quasistatic.optimal import ratio_sweep
    from slipctl.core.quasistatic.planar import PlanarPose, planar_rover_from_preset
    from slipctl.core.rover.preset import load_rover

    model = QuasiStaticModel(planar_rover_from_preset(load_rover()))
    pose = PlanarPose.uniform_slope(math.radians(slope_deg), 2)
    out = []
    for p in ratio_sweep(model, pose, ratios):
        st = p.result.state
        if p.result.ok and st is not None:
            out.append({"ratio": p.ratio, "s1": float(st.slips[0]), "s2": float(st.slips[1]),
                        "energy": float(st.energy_per_metre * distance)})
        else:
            out.append({"ratio": p.ratio, "s1": math.nan, "s2": math.nan, "energy": math.nan})
    return out


def front_rear_slips(run: RunResult) -> tuple[float, float]:
    """Mean slip of the front pair (wheels 1, 4) and the rear pair (2, 3) [-]."""
    vals = run.metrics.slip_mean_per_wheel or (math.nan,) * 4
    return 0.5 * (vals[0] + vals[3]), 0.5 * (vals[1] + vals[2])


def plot_fig7(runs: list[RunResult], qs: list[dict[str, float]], out: Path) -> None:
    """Energy over 0.5 m and front/rear slips against the ratio: dynamic vs quasi-static."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in runs if r.ok and r.metrics.effective_work is not None]
    ratios = np.array([r.spec.ratio for r in ok])
    order = np.argsort(ratios)
    fig, (ax_e, ax_s) = plt.subplots(1, 2, figsize=(11, 4.2))
    if ok:
        e = np.array([r.metrics.effective_work for r in ok])[order]
        sl = np.array([front_rear_slips(r) for r in ok])[order]
        ax_e.plot(ratios[order], e, "o-", label="dynamic (sim, from bags)")
        ax_s.plot(ratios[order], sl[:, 0], "o-", label="front s1 (dynamic)")
        ax_s.plot(ratios[order], sl[:, 1], "s-", label="rear s2 (dynamic)")
    qr = np.array([q["ratio"] for q in qs])
    ax_e.plot(qr, [q["energy"] for q in qs], "--", color="0.4", label="quasi-static")
    ax_s.plot(qr, [q["s1"] for q in qs], "--", color="C0", alpha=0.6, label="s1 quasi-static")
    ax_s.plot(qr, [q["s2"] for q in qs], ":", color="C1", alpha=0.8, label="s2 quasi-static")
    ax_e.axhline(68.94, color="C3", lw=0.8, ls="-.", label="paper equal slip 68.94 J")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    for ax in (ax_e, ax_s):
        ax.set_xscale("log")
        ax.set_xticks([0.5, 0.6, 0.7, 0.8, 1.0, 1.2, 1.4, 1.7, 2.0])
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("omega_1 / omega_2 (front / rear) [-]")
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=8)
    ax_e.set_ylabel("effective energy for 0.5 m [J]")
    ax_s.set_ylabel("slip ratio [-]")
    fig.suptitle("Fig. 7 (dynamic): El-Dorado II on a 9 deg slope")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_fig11(bags: dict[str, str], terrain: str, seed: int | None, out: Path) -> None:
    """Fig. 11: the terrain (height map) with the body and wheel-centre tracks of runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim_bridge.terrain import load_terrain
    from slipctl.bag.container.reader import BagReader
    from slipctl.core.kinematics.rotations import rotation_from_quaternion
    from slipctl.core.kinematics.tree import wheel_centres
    from slipctl.core.rover.preset import load_rover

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
