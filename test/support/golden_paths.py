"""Golden data of El-Dorado II's two kinematics paths, frozen before the preset path went.

Until issue 27 El-Dorado II was driven by its own four-wheel kernels
(``core/kinematics/inverse.py``, ``tree.py``, ``_kernels.py`` and the four-wheel
``SlipEstimator``) beside the general path every other rover takes (``ChainKinematics``
and ``ChainSlipEstimator`` over the joint table of ``config/rovers/eldorado2.yaml``).
This script drew 300 random states (fixed seed: body attitude, rocker and steering angles
and rates, body twist, commands, slip angles, fallback angles, steering limits, wheel
encoder speeds) and saved, for both paths, the inverse-kinematics targets (Eq. 14-18)
and the filtered slip estimates of the 300 states fed in sequence (``dt`` = 0.02 s),
to ``test/golden/eldorado2_paths.npz``.  ``test/test_golden_paths.py`` checks the one
remaining path against both to 1e-9.

Run (from the repository root)::

    python -m test.support.golden_paths            # compare the general path with the file
    python -m test.support.golden_paths --write    # rewrite the file (needs the old path:
                                                   # the commit that made it, see git log)

The old path's modules no longer exist after the commit that froze the data, so
``--write`` only runs there: commit 0a4d74a (``git show 0a4d74a:test/support/golden_paths.py``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.core.kinematics.rotations import rotation_from_rpy

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "test" / "golden" / "eldorado2_paths.npz"
ROVER_FILE = ROOT / "config" / "rovers" / "eldorado2.yaml"
N_STATES = 300
SEED = 27
DT = 0.02           # [s] between the slip estimator's updates
#: The joint table order of eldorado2.yaml: rockers (2), steering (4), wheels (4).
N_JOINTS = 10


def random_states(n: int = N_STATES, seed: int = SEED) -> dict[str, np.ndarray]:
    """The inputs: ``n`` random states of El-Dorado II (arrays with a leading axis n)."""
    rng = np.random.default_rng(seed)
    R = np.stack([rotation_from_rpy(*rng.uniform(-0.4, 0.4, 3)) for _ in range(n)])
    q = rng.uniform(-0.5, 0.5, (n, N_JOINTS))           # table order [rad]
    q[:, :2] = rng.uniform(-0.3, 0.3, (n, 2))            # rocker angles [rad]
    qd = rng.uniform(-1.0, 1.0, (n, N_JOINTS))           # joint rates [rad/s]
    v_cmd = rng.uniform(-0.3, 0.3, n)                    # [m/s]
    yaw_cmd = rng.uniform(-1.0, 1.0, n)                  # [rad/s]
    v_cmd[::10] = 0.0                                    # standstill: the fallback angles
    yaw_cmd[::10] = 0.0
    limit = np.where(np.arange(n) % 2 == 1, 0.6, -1.0)   # [rad]; -1: no limit
    w_body = rng.uniform(-0.5, 0.5, (n, 3))              # measured body rate [rad/s]
    w_body[::10] = 0.0                                   # (no rate: the wheels stand)
    qd[::10] = 0.0
    return {
        "R": R, "q": q, "q_dot": qd, "v_cmd": v_cmd, "yaw_cmd": yaw_cmd,
        "w_body": w_body,
        "beta": rng.uniform(-0.2, 0.2, (n, 4)),            # slip angles [rad]
        "fallback": rng.uniform(-0.3, 0.3, (n, 4)),        # standstill steering [rad]
        "limit": limit,
        "v_body": np.column_stack([rng.uniform(-0.3, 0.4, n), rng.uniform(-0.05, 0.05, n),
                                   rng.uniform(-0.05, 0.05, n)]),   # body twist [m/s]
        "omega_body": rng.uniform(-0.5, 0.5, (n, 3)),      # body rate [rad/s]
        "omega_wheels": rng.uniform(-4.0, 4.0, (n, 4)),    # encoder speeds [rad/s]
    }


def _lim(x: float) -> float | None:
    return None if x < 0 else float(x)


def general_path(s: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The general path's outputs for the states ``s`` (through the rover file)."""
    from slipctl.core.control.slip_estimation import ChainSlipEstimator, SlipEstimatorParams
    from slipctl.core.kinematics.general import ChainKinematics
    from slipctl.core.rover.rover_file import load_rover_file

    model = load_rover_file(ROVER_FILE)
    kin = ChainKinematics(model.joint_table())
    est = ChainSlipEstimator(kin, SlipEstimatorParams(r_s=model.wheel.r_s))
    out: dict[str, list[Any]] = {k: [] for k in (
        "ik_v", "ik_delta", "ik_delta_plane", "ik_v_terrain", "ik_normals", "ik_moving",
        "slip", "slip_angle", "v_lon", "v_lat", "surface_speed", "valid")}
    for i in range(len(s["R"])):
        t = kin.command(s["R"][i], s["q"][i], float(s["v_cmd"][i]), float(s["yaw_cmd"][i]),
                        w_body=s["w_body"][i], q_dot=s["q_dot"][i], beta=s["beta"][i],
                        delta_fallback=s["fallback"][i], steering_limit=_lim(s["limit"][i]))
        out["ik_v"].append(t.v)
        out["ik_delta"].append(t.delta)
        out["ik_delta_plane"].append(t.delta_plane)
        out["ik_v_terrain"].append(t.v_contact)
        out["ik_normals"].append(t.normals)
        out["ik_moving"].append(t.moving)
        e = est.update(R=s["R"][i], v_body=s["v_body"][i], omega_body=s["omega_body"][i],
                       q=s["q"][i], q_dot=s["q_dot"][i], omega_wheels=s["omega_wheels"][i],
                       dt=DT)
        for k in ("slip", "slip_angle", "v_lon", "v_lat", "surface_speed", "valid"):
            out[k].append(getattr(e, k))
    return {k: np.array(v) for k, v in out.items()}


def preset_path(s: dict[str, np.ndarray]) -> dict[str, np.ndarray]:  # pragma: no cover
    """The old four-wheel path's outputs (its modules exist only up to the commit that
    froze the data)."""
    from slipctl.core.kinematics.inverse import command_targets  # type: ignore[import-not-found]
    from slipctl.core.rover.preset import load_rover  # type: ignore[import-not-found]

    from slipctl.core.control.slip_estimation import (  # type: ignore[attr-defined]
        SlipEstimator,
        SlipEstimatorParams,
    )

    rover = load_rover()
    geom = rover.geometry
    est = SlipEstimator(geom, SlipEstimatorParams(r_s=rover.wheel.r_s))
    out: dict[str, list[Any]] = {k: [] for k in (
        "ik_v", "ik_delta", "ik_delta_plane", "ik_v_terrain", "ik_normals", "ik_moving",
        "slip", "slip_angle", "v_lon", "v_lat", "surface_speed", "valid")}
    for i in range(len(s["R"])):
        q = s["q"][i]
        t = command_targets(geom, s["R"][i], q[:2], float(s["v_cmd"][i]),
                            float(s["yaw_cmd"][i]), w_body=s["w_body"][i],
                            q_dot=s["q_dot"][i][:2], beta=s["beta"][i],
                            delta_fallback=s["fallback"][i],
                            steering_limit=_lim(s["limit"][i]))
        out["ik_v"].append(t.v)
        out["ik_delta"].append(t.delta)
        out["ik_delta_plane"].append(t.delta_plane)
        out["ik_v_terrain"].append(t.v_terrain)
        out["ik_normals"].append(t.normals)
        out["ik_moving"].append(t.moving)
        e = est.update(R=s["R"][i], v_body=s["v_body"][i], omega_body=s["omega_body"][i],
                       q=q[:2], delta=q[2:6], q_dot=s["q_dot"][i][:2],
                       omega_wheels=s["omega_wheels"][i], dt=DT)
        for k in ("slip", "slip_angle", "v_lon", "v_lat", "surface_speed", "valid"):
            out[k].append(getattr(e, k))
    return {k: np.array(v) for k, v in out.items()}


def write(path: Path = GOLDEN) -> Path:  # pragma: no cover
    """Draw the states, run both paths and save inputs and outputs (``in_``, ``preset_``,
    ``general_`` prefixes) compressed to ``path``."""
    s = random_states()
    data = {f"in_{k}": v for k, v in s.items()}
    data |= {f"preset_{k}": v for k, v in preset_path(s).items()}
    data |= {f"general_{k}": v for k, v in general_path(s).items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **data)
    return path


def load(path: Path = GOLDEN) -> tuple[dict[str, np.ndarray], dict[str, dict[str, np.ndarray]]]:
    """The stored inputs and the outputs of each old path (``{"preset": .., "general": ..}``)."""
    with np.load(path) as z:
        inputs = {k[3:]: z[k] for k in z.files if k.startswith("in_")}
        paths = {p: {k[len(p) + 1:]: z[k] for k in z.files if k.startswith(p + "_")}
                 for p in ("preset", "general")}
    return inputs, paths


def worst_differences(path: Path = GOLDEN) -> dict[str, dict[str, float]]:
    """Per old path and output, the largest absolute difference of today's general path
    from the golden values (booleans: the count of differing flags)."""
    inputs, paths = load(path)
    now = general_path(inputs)
    return {p: {k: float(np.abs(now[k].astype(float) - ref.astype(float)).max())
                for k, ref in golden.items()} for p, golden in paths.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite the golden file")
    args = ap.parse_args(argv)
    if args.write:
        print(f"wrote {write()}")
    worst = worst_differences()
    for p, row in worst.items():
        print(p, " ".join(f"{k}={v:.2e}" for k, v in row.items()))
    return 0 if max(v for row in worst.values() for v in row.values()) <= 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
