"""Eq. 14-18 per call: the general joint-table kernels (slipctl.core.kinematics.general,
the one path of every rover since issue 27) on 4 and 6 wheels, and Pinocchio on Eq. 14.

Run: ``python -m benchmarks.bench_kinematics [--write]`` (``--write`` updates the
"kinematics" section of docs/BENCHMARKS.md).  Pinocchio (PyPI ``pin``) is optional: it
is not a dependency of slipctl; without it its rows read "not installed".
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np

from benchmarks.common import machine, write_section
from slipctl.core.kinematics import _chain_kernels as kernels
from slipctl.core.kinematics.chain import JointTable
from slipctl.core.kinematics.general import ChainKinematics
from slipctl.core.kinematics.rotations import body_twist_to_odom, rotation_from_rpy
from test.support.joint_tables import (
    ELDORADO_URDF,
    rocker_bogie_urdf,
    table_from_urdf,
)

NUMBER = 5000


ROUNDS = 9


def _interleaved(fns: dict[str, Callable[[], object]]) -> dict[str, float]:
    """CPU time of the calling thread per call [us], the best of :data:`ROUNDS` rounds of
    :data:`NUMBER` calls, the candidates taking turns within each round (so that a
    load change on the shared machine hits all of them alike)."""
    best = dict.fromkeys(fns, float("inf"))
    for fn in fns.values():
        fn()
    for _ in range(ROUNDS):
        for key, fn in fns.items():
            t0 = time.thread_time()
            for _ in range(NUMBER):
                fn()
            best[key] = min(best[key], (time.thread_time() - t0) / NUMBER * 1e6)
    return best


class _Pinocchio:
    """Eq. 14 through Pinocchio: a free-flyer model of the URDF, the wheel joint frames'
    velocities (LOCAL_WORLD_ALIGNED) after ``forwardKinematics(q, v)``, or their
    Jacobians after ``computeJointJacobians``."""

    def __init__(self, urdf: str, table: JointTable) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.frames = [self.model.getFrameId(table.names[j]) for j in table.wheels]
        joints = [self.model.joints[self.model.getJointId(nm)] for nm in table.names]
        self.idx_q = np.array([jm.idx_q for jm in joints])
        #: continuous joints are (cos q, sin q) pairs in Pinocchio's configuration
        self.unit = np.array([jm.nq == 2 for jm in joints])
        self.idx_v = np.array([self.model.joints[self.model.getJointId(nm)].idx_v
                               for nm in table.names])
        self.version = pin.__version__

    def state(self, R: np.ndarray, q: np.ndarray, vb: np.ndarray, wb: np.ndarray,
              qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pq = np.zeros(self.model.nq)
        pq[3:7] = self.pin.Quaternion(R).coeffs()
        pq[self.idx_q] = np.where(self.unit, np.cos(q), q)
        pq[self.idx_q[self.unit] + 1] = np.sin(q[self.unit])
        pv = np.zeros(self.model.nv)
        pv[0:3], pv[3:6] = vb, wb                   # free-flyer twist in the body frame
        pv[self.idx_v] = qd
        return pq, pv

    def velocities(self, pq: np.ndarray, pv: np.ndarray) -> np.ndarray:
        pin, m, d = self.pin, self.model, self.data
        pin.forwardKinematics(m, d, pq, pv)
        ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return np.array([pin.getFrameVelocity(m, d, f, ref).linear for f in self.frames])

    def jacobians(self, pq: np.ndarray) -> list[np.ndarray]:
        pin, m, d = self.pin, self.model, self.data
        pin.computeJointJacobians(m, d, pq)
        pin.updateFramePlacements(m, d)
        ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return [pin.getFrameJacobian(m, d, f, ref)[:3] for f in self.frames]


def _rows(name: str, urdf: str) -> tuple[list[str], float]:
    table = table_from_urdf(urdf)
    kin = ChainKinematics(table)
    rng = np.random.default_rng(0)
    R = rotation_from_rpy(0.05, -0.08, 0.3)
    q = rng.uniform(-0.2, 0.2, table.n_joints)
    qd = rng.uniform(-0.5, 0.5, table.n_joints)
    vb, wb = np.array([0.2, 0.01, -0.02]), np.array([0.05, -0.03, 0.3])
    v0, w0 = body_twist_to_odom(R, vb, wb)
    w = table.n_wheels
    out: list[str] = []
    fns: dict[str, Callable[[], object]] = {
        "gen_cmd": lambda: kin.command(R, q, 0.2, 0.3, w_body=wb, q_dot=qd),
        "gen_slip": lambda: kin.contact_velocities(R, q, vb, wb, qd),
        "gen_v": lambda: kin.centre_velocities(R, q, v0, w0, qd),
        "gen_j": lambda: kin.wheel_jacobians(R, q),
    }
    # the compiled part alone: forward kinematics + Eq. 14, arrays ready
    jp, lp = np.empty((table.n_joints, 3)), np.empty((table.n_joints, 3))
    jr, lr = np.empty((table.n_joints, 3, 3)), np.empty((table.n_joints, 3, 3))
    vw = np.empty((w, 3))
    par, org, ax, kd, wh = (kin._parent, kin._origin, kin._axis, kin._kind, kin._wheels)

    def raw() -> None:
        kernels.forward(par, org, ax, kd, R, q, jp, jr, lp, lr)
        kernels.centre_velocities(par, ax, kd, wh, jp, jr, lp, qd, v0, w0, vw)

    fns["gen_raw"] = raw
    try:
        pino: _Pinocchio | None = _Pinocchio(urdf, table)
    except ImportError:
        pino = None
    err = float("nan")
    if pino is not None:
        pq, pv = pino.state(R, q, vb, wb, qd)
        err = float(np.abs(pino.velocities(pq, pv) - kin.centre_velocities(R, q, v0, w0, qd)
                           ).max())
        fns["pin_v"] = lambda: pino.velocities(pq, pv)
        fns["pin_j"] = lambda: pino.jacobians(pq)
    t = _interleaved(fns)
    gen_cmd, gen_slip, gen_v, gen_j, gen_raw = (t["gen_cmd"], t["gen_slip"], t["gen_v"],
                                                t["gen_j"], t["gen_raw"])
    pin_note = f"{t['pin_v']:.1f} us" if pino is not None else "not installed"
    pin_jnote = f"{t['pin_j']:.1f} us" if pino is not None else "not installed"

    out.append(f"| {name}: Eq. 14-18, body command -> wheel speeds and steering angles | "
               f"{gen_cmd:.1f} us | - |")
    out.append(f"| {name}: contact-frame velocities of the slip estimator (normals + "
               f"Eq. 14-17) | {gen_slip:.1f} us | - |")
    out.append(f"| {name}: Eq. 14, wheel-centre velocities | {gen_v:.1f} us "
               f"({gen_raw:.2f} us compiled part) | {pin_note} |")
    out.append(f"| {name}: Eq. 14 as {w} wheel Jacobians | {gen_j:.1f} us | {pin_jnote} |")
    return out, err


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true", help="update docs/BENCHMARKS.md")
    args = parser.parse_args()
    t0 = time.perf_counter()
    ChainKinematics(table_from_urdf(ELDORADO_URDF.read_text())).command(
        np.eye(3), np.zeros(10), 0.1, 0.0)
    first = time.perf_counter() - t0
    rows4, err4 = _rows("El-Dorado II, 4 wheels, 10 joints", ELDORADO_URDF.read_text())
    rows6, err6 = _rows("rocker-bogie, 6 wheels, 14 joints", rocker_bogie_urdf())
    try:
        import pinocchio

        pin_version = f"Pinocchio {pinocchio.__version__} (PyPI `pin`)"
    except ImportError:
        pin_version = "Pinocchio (not installed)"
    load = os.getloadavg()[0]
    lines = [
        f"Measured by `python -m benchmarks.bench_kinematics` on {machine()} (1-minute load "
        f"average {load:.1f} at the end: other work shared the cores, so compare rows of "
        "this table, not with other sections); CPU time "
        f"of the calling thread per call, best of {ROUNDS} rounds of {NUMBER} calls with the "
        "candidates taking turns, through the public Python API "
        "(validation, work arrays and result objects included), tilted body, random joint "
        "values and rates. The El-Dorado II model is config/rovers/eldorado2.urdf; the "
        "rocker-bogie (four steered corners) is the test model of "
        f"test/support/joint_tables.py. {pin_version}: a free-flyer model of the same "
        "URDF; Eq. 14 is `forwardKinematics(q, v)` and `getFrameVelocity` "
        "(LOCAL_WORLD_ALIGNED) of each wheel joint frame, the Jacobians "
        "`computeJointJacobians`, `updateFramePlacements` and `getFrameJacobian` per wheel.",
        "",
        "| call | general joint-table kernels | Pinocchio |",
        "|---|---|---|",
        *rows4, *rows6,
        "",
        f"Pinocchio's wheel-centre velocities agree with the general kernels to "
        f"{max(err4, err6):.1e} m/s. First call of the general kernels in a fresh process "
        f"(numba's start-up and on-disk cache, or a compile after a change): {first:.2f} s.",
        "",
        "Choice: the general joint-table kernels (numba, already a dependency), not "
        "Pinocchio. On Eq. 14 alone they cost about what Pinocchio costs (the rows above), "
        "and Eq. 14 is only a part of what the controller needs: the contact normals, the contact "
        "frames (Eq. 16-17) and Eq. 18 would still run in our kernels after a Pinocchio "
        "call, so a Pinocchio path costs its Eq. 14 row on top of ours. Pinocchio is also "
        "about 380 MB of wheels, and its continuous joints are (cos q, sin q) pairs to be "
        "mapped from every JointState. Its figures stay useful as a cross-check: the two "
        "agree to rounding (above). The general code replaced the El-Dorado kernels (issue "
        "27; one compiled call per control call), and going from 4 to 6 "
        "wheels adds a few microseconds per call against a lockstep period of several "
        "milliseconds (section 'The full graph in lockstep'): the kinematics cannot "
        "decide the 6-wheel rover's real-time factor; its physics and messages do.",
    ]
    text = "\n".join(lines)
    print(text)
    if args.write:
        write_section("kinematics", "## Kinematics per call (Eq. 14-18, any rover)\n\n"
                      + text)


if __name__ == "__main__":
    main()
