"""The 3D balance's load transfer against the simulator's own forces, step by step
(issue 30, docs/soil.md "Rough ground").

``python -m benchmarks.soil_rough_dynamics [--case rough] [--every 10] [--out FILE.npz]``:
drives El-Dorado II over the case's terrain in :class:`sim_bridge.world.SimWorld`
directly (no ROS; the case's true soil, the RATIO case's wheel speeds), and at every
``every``-th physics step logs what the bridge applies (each wheel's force and couple at
its centre, its contact frame, the normal force) and every link's state before and after
the step.  The balance of :mod:`slipctl.core.soil.chain_loads` is then solved with the
simulator's exact inputs (the applied drawbar pulls and couples, the attitude and joint
angles, the travel along the simulator's forward directions), so that only the balance's
equations and its normals differ from the simulator's:

* ``travel's normals``: the normal ``t x a`` in the wheel's plane (``bag soil`` without
  a terrain map);
* ``the map's normals``: the terrain's normal at each wheel's foot point
  (:func:`~slipctl.core.soil.chain_loads.ground_normals`, tilted across the axle);

each ``static`` (the links' weights only) and ``dynamic`` (each link's d'Alembert force
``-m a`` and couple ``-dH/dt``, from the link velocities across the step, added to every
row: the forces, the moments about the centre of mass, the differential's).  For each:
the front-minus-rear and left-minus-right load gains (the true pattern regressed on the
estimated one) and the relative RMS error against the applied normal forces.  Also the
truth's own checks (the whole rover's Newton-Euler residual; the differential's residual
of the rockers' net moments, what pybullet's gear constraint carries), the ground's tilt
across the axles, and the true force's component along the in-plane normal against the
true normal force.  Prints JSON (``--out`` keeps the log, ``--load`` reads it back).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from typing import Any

import numpy as np


def simulate(case: str = "rough", every: int = 10, x_end: float | None = None,
             t_limit: float = 60.0, omega_base: float = 1.5) -> dict[str, np.ndarray]:
    """Drive the case and log (module docstring); arrays stacked over the logged steps."""
    import pybullet as pb

    from sim_bridge.config import SimConfig
    from sim_bridge.rover import sim_rover
    from sim_bridge.world import SimWorld
    from slipctl.core.kinematics.rotations import rotation_from_quaternion
    from slipctl.experiments.studies.soil_id import CASES, truth_soil

    cs = CASES[case]
    rv = sim_rover("")
    rv = dataclasses.replace(rv, soil=truth_soil(rv.soil, cs))
    x_end = cs.x_end if x_end is None else x_end
    world = SimWorld(SimConfig(terrain=cs.terrain, rover=rv))
    b, c = world.body_id, world.client_id
    front = rv.wheel_offsets[:, 0] > np.mean(rv.wheel_offsets[:, 0])
    omega = np.where(front, cs.ratio * omega_base, omega_base)
    links = list(range(pb.getNumJoints(b, physicsClientId=c)))
    dyn = [pb.getDynamicsInfo(b, k, physicsClientId=c) for k in [-1, *links]]
    mass = np.array([d[0] for d in dyn])
    inertia = np.array([d[2] for d in dyn])
    names = ["base"] + [pb.getJointInfo(b, k, physicsClientId=c)[12].decode() for k in links]

    def link_state() -> tuple[np.ndarray, ...]:
        com, q = pb.getBasePositionAndOrientation(b, physicsClientId=c)
        v, w = pb.getBaseVelocity(b, physicsClientId=c)
        p, R, V, W = [np.array(com)], [rotation_from_quaternion(*q)], [np.array(v)], [np.array(w)]
        # the URDF link frames (the joint frames: pivots and axes)
        fp, fR = [np.zeros(3)], [np.eye(3)]
        for st in pb.getLinkStates(b, links, computeLinkVelocity=1, physicsClientId=c):
            p.append(np.array(st[0]))
            R.append(rotation_from_quaternion(*st[1]))
            V.append(np.array(st[6]))
            W.append(np.array(st[7]))
            fp.append(np.array(st[4]))
            fR.append(rotation_from_quaternion(*st[5]))
        return np.array(p), np.array(R), np.array(V), np.array(W), np.array(fp), np.array(fR)

    log: dict[str, list[Any]] = {k: [] for k in (
        "t", "com", "Rcom", "v0", "w0", "v1", "w1", "frame_pos", "frame_R", "q", "R_base",
        "force", "torque", "centre", "frame", "terra", "wrench", "slip")}
    world.set_wheel_velocity_targets(np.zeros(rv.n_wheels))
    world.step(500)                                   # settle
    world.set_wheel_velocity_targets(omega)
    while world.time < t_limit:
        world.step(every - 1)
        st0 = link_state()
        q = np.array([s[0] for s in pb.getJointStates(b, list(range(len(links))),
                                                       physicsClientId=c)])
        world.step(1)                                 # forces from st0's state, then the step
        st1 = link_state()
        k = world.contact
        s = world.state()
        log["t"].append(world.time)
        log["com"].append(st0[0])
        log["Rcom"].append(st0[1])
        log["v0"].append(st0[2])
        log["w0"].append(st0[3])
        log["v1"].append(st1[2])
        log["w1"].append(st1[3])
        log["frame_pos"].append(st0[4])
        log["frame_R"].append(st0[5])
        log["q"].append(q)
        log["R_base"].append(st0[1][0])
        for key in ("force", "torque", "centre", "frame", "terra", "wrench", "slip"):
            log[key].append(np.array(getattr(k, key)))
        if float(s.position[0]) >= x_end:
            break
    world.close()
    out = {k: np.array(v) for k, v in log.items()}
    out.update(mass=mass, inertia=inertia, dt=np.array(world.dt), names=np.array(names),
               terrain=np.array(cs.terrain))
    return out


def _inertia(d: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per instant and link (n, links, 3): ``m a`` [N] and ``dH/dt`` about the link's
    centre of mass [N m] from the link velocities across the step (world)."""
    dt = float(d["dt"])
    a = (d["v1"] - d["v0"]) / dt
    Rc = d["Rcom"]
    Iw = np.einsum("nlij,lj,nlkj->nlik", Rc, d["inertia"], Rc)
    H0 = np.einsum("nlik,nlk->nli", Iw, d["w0"])
    H1 = np.einsum("nlik,nlk->nli", Iw, d["w1"])
    return d["mass"][None, :, None] * a, (H1 - H0) / dt + np.cross(d["w0"], H0)


def _passive_moment(d: dict[str, np.ndarray], rover: Any, joint: str,
                    vec: tuple[np.ndarray, np.ndarray],
                    links: list[str], index: dict[str, int]) -> np.ndarray:
    """(n,) moment about ``joint``'s axis through its pivot of per-link vectors ``vec``
    (n, links, 3) (forces at the links' centres of mass) plus the links' couples."""
    li = index[rover.urdf.joint(joint).child]
    pivot = d["frame_pos"][:, li]
    axis = np.einsum("nij,j->ni", d["frame_R"][:, li],
                     np.asarray(rover.urdf.joint(joint).axis, float))
    rows = [index[ln] for ln in links]
    m = (np.cross(d["com"][:, rows] - pivot[:, None], vec[0][:, rows]).sum(1)
         + vec[1][:, rows].sum(1))
    return np.asarray(np.einsum("ni,ni->n", m, axis), float)


def _truth_checks(d: dict[str, np.ndarray], rover: Any, moving: np.ndarray) -> dict[str, Any]:
    """The simulator's forces against Newton-Euler: the whole rover's residual and the
    differential's (the two rockers' generalized forces, applied less inertial)."""
    from slipctl.core.soil.chain_loads import GRAVITY, _subtrees

    ma, dH = _inertia(d)
    com, mass = d["com"], d["mass"]
    G = np.einsum("l,nli->ni", mass, com) / float(mass.sum())
    F = d["force"]
    res_f = F.sum(1) - float(mass.sum()) * GRAVITY * np.array([0.0, 0.0, 1.0]) - ma.sum(1)
    res_m = (np.cross(d["centre"] - G[:, None], F).sum(1) + d["torque"].sum(1)
             - np.cross(com - G[:, None], ma).sum(1) - dH.sum(1))
    index = {str(ln): i for i, ln in enumerate(d["names"])}
    subs = _subtrees(rover)
    wheel_of = {int(index[rover.urdf.joint(rover.joint_table().names[int(j)]).child]): k
                for k, j in enumerate(rover.joint_table().wheels)}
    net = {}
    for joint in rover.roles.passive_joints:
        # the wheels' forces and couples as per-link vectors (at the wheel centres: the
        # wheel links' centres of mass on El-Dorado II), the weights, less the inertia
        applied = np.zeros_like(ma)
        couples = np.zeros_like(ma)
        for li, k in wheel_of.items():
            applied[:, li] = F[:, k]
            couples[:, li] = d["torque"][:, k]
        weight = np.broadcast_to(-mass[None, :, None] * GRAVITY * np.array([0.0, 0.0, 1.0]),
                                 ma.shape)
        net[joint] = _passive_moment(d, rover, joint, (applied + weight - ma, couples - dH),
                                     subs[joint], index)
    a, b = rover.differential
    diff = net[a] + float(rover.differential_ratio) * net[b]
    return {"newton_euler_force_residual_rms_N": _rms(res_f[moving]),
            "newton_euler_moment_residual_rms_Nm": _rms(res_m[moving]),
            "inertial_force_rms_N": _rms(ma.sum(1)[moving]),
            "rocker_net_moment_rms_Nm": {j: _rms(v[moving]) for j, v in net.items()},
            "differential_residual_rms_Nm": _rms(diff[moving])}


def _rms(x: np.ndarray) -> float:
    """RMS of (n,) values, or of the lengths of (n, 3) vectors."""
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(np.sum(x ** 2, axis=-1)) if x.ndim > 1 else np.mean(x ** 2)))


def analyse(d: dict[str, np.ndarray], moving_from: float = 1.2) -> dict[str, Any]:
    """The gains and errors of the balance's variants (module docstring)."""
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.core.soil.chain_loads import (
        _constraints,
        _solve,
        _subtrees,
        contact_geometry,
        ground_normals,
    )
    from slipctl.core.terrain.heightfield import load_terrain

    rover = default_rover()
    table = rover.joint_table()
    index = {str(ln): i for i, ln in enumerate(d["names"])}     # link -> row (0: base)
    q = np.stack([d["q"][:, index[rover.urdf.joint(nm).child] - 1] for nm in table.names], 1)
    R, fr, F = d["R_base"], d["frame"], d["force"]
    N_true = d["wrench"][:, :, 2]
    T = np.einsum("nwi,nwi->nw", F, fr[:, :, 0])             # applied pull along f
    M = -np.einsum("nwi,nwi->nw", d["torque"], fr[:, :, 3])   # the couple is -M a
    moving = np.asarray((d["com"][:, 0, 0] > moving_from) & np.all(N_true > 1.0, axis=1),
                        bool)
    pos = d["com"][:, 0] - np.einsum("nij,j->ni", R, np.asarray(
        rover.link_masses[rover.base_link].com, float))
    terrain = load_terrain(str(d["terrain"]))
    ma, dH = _inertia(d)
    G = np.einsum("l,nli->ni", d["mass"], d["com"]) / float(d["mass"].sum())
    cons = _constraints(rover, {nm: i for i, nm in enumerate(table.names)})
    subs = _subtrees(rover)

    def dynamic(b: np.ndarray) -> np.ndarray:
        bb = np.array(b, dtype=float)
        bb[:, :3] += np.einsum("ni,nij->nj", ma.sum(1), R)          # along the body axes
        bb[:, 3:6] += np.cross(d["com"] - G[:, None], ma).sum(1) + dH.sum(1)
        for row, c in enumerate(cons, start=6):
            for joint, factor in c:
                bb[:, row] += factor * _passive_moment(d, rover, joint, (ma, dH),
                                                       subs[joint], index)
        return bb

    front = rover.positions[:, 0] > np.mean(rover.positions[:, 0])
    left = rover.positions[:, 1] > np.mean(rover.positions[:, 1])

    def stats(est: np.ndarray) -> dict[str, float]:
        out = {}
        for name, pat in (("front_rear", np.where(front, 1.0, -1.0)),
                          ("left_right", np.where(left, 1.0, -1.0))):
            e, t = est[moving] @ pat, N_true[moving] @ pat
            e, t = e - e.mean(), t - t.mean()
            out[f"{name}_gain"] = float(e @ t / (e @ e))
        out["rms_relative"] = float(np.sqrt(np.mean(((est - N_true) / N_true)[moving] ** 2)))
        return out

    res: dict[str, Any] = {"instants": len(R), "moving": int(moving.sum()),
                           "truth": _truth_checks(d, rover, moving)}
    # the force component along the balance's own normal (travel x axle: in the wheel's
    # plane) against the simulator's (along the ground's normal)
    n_plane = np.cross(fr[:, :, 0], fr[:, :, 3])
    n_plane /= np.linalg.norm(n_plane, axis=2)[:, :, None]
    res["in-plane normal component of the true force"] = stats(
        np.einsum("nwi,nwi->nw", F, n_plane))
    tilt = np.einsum("nwi,nwi->nw", fr[:, :, 2], fr[:, :, 3])
    res["ground_tilt_across_axle_rms_deg"] = float(np.degrees(np.arcsin(
        np.sqrt(np.mean(tilt[moving] ** 2)))))
    for label, normals in (("travel's normals", None),
                           ("the map's normals", ground_normals(rover, terrain, pos, R, q))):
        geo = contact_geometry(rover, R, q, fr[:, :, 0, :], ground_normals=normals)
        rows = slice(1, None)
        rhs = (np.einsum("new,nw->ne", geo.A_T[:, rows], T)
               + np.einsum("new,nw->ne", geo.A_M[:, rows], M))
        for kind, b in (("static", geo.b), ("dynamic", dynamic(geo.b))):
            res[f"{label}, {kind}"] = stats(_solve(geo.A[:, rows], b[:, rows] - rhs)[:, :4])
    return res


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="rough")
    p.add_argument("--every", type=int, default=10)
    p.add_argument("--out", default="")
    p.add_argument("--load", default="")
    p.add_argument("--t-limit", type=float, default=60.0)
    a = p.parse_args()
    if a.load:
        d = dict(np.load(a.load))
    else:
        d = simulate(a.case, a.every, t_limit=a.t_limit)
        if a.out:
            np.savez_compressed(a.out, allow_pickle=False, **d)
    print(json.dumps(analyse(d), indent=1), file=sys.stdout)


if __name__ == "__main__":
    main()
