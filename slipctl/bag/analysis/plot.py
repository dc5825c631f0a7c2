"""Fig. 12 panels from bags: slip per wheel, resistance moment per wheel, body velocity.

``plot_run`` draws one run (three panels); ``plot_compare`` overlays several
runs (M1/M2/M3) panel by panel.  The horizontal axis is the body position x
[m] (the motion's position x, interpolated at each sample time), the time [s]
since the run's first sample, or the distance travelled along the path [m].
A panel whose signal the bag lacks says so; a run with none of them is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slipctl.bag.analysis.signals import Run, Series, SignalError

_WHEEL_STYLES = ("-", "--", "-.", ":")


def _has_effort(run: Run) -> bool:
    return run.effort is not None and bool(np.any(np.isfinite(run.effort.v)))


def check_plottable(run: Run) -> None:
    """Raise SignalError naming what is missing if the run has nothing to plot."""
    if run.slip is None and not _has_effort(run) and run.v_body is None:
        raise SignalError(f"{run.path}: nothing to plot: no slip (topic or estimate), no "
                          "wheel efforts, no body motion ("
                          + ("; ".join(run.notes) or "no such topics") + ")")


def _distance(run: Run) -> Series:
    m = run.motion
    assert m is not None
    if m.position is not None:
        step = np.linalg.norm(np.diff(m.position, axis=0), axis=1)
        seg = m.segments()
        step[np.diff(seg) != 0] = 0.0
    else:
        step = 0.5 * np.diff(m.t) * (np.linalg.norm(m.v_body[1:], axis=1)
                                     + np.linalg.norm(m.v_body[:-1], axis=1))
    return Series(m.t, np.concatenate([[0.0], np.cumsum(step)]))


def _axis(run: Run, s: Series, over: str, t0: float) -> np.ndarray:
    if over == "x":
        if run.x is None:
            raise SignalError(f"{run.path}: plotting over x needs positions (a motion topic "
                              "with poses), which the bag lacks; use --over t")
        return np.interp(s.t, run.x.t, run.x.v)
    if over == "s":
        if run.motion is None:
            raise SignalError(f"{run.path}: plotting over the path needs a motion topic; "
                              "use --over t")
        d = _distance(run)
        return np.interp(s.t, d.t, d.v)
    return s.t - t0


def _t0(run: Run) -> float:
    firsts = [s.t[0] for s in (run.effort, run.x, run.slip, run.v_body) if s is not None
              and len(s)]
    return float(min(firsts)) if firsts else 0.0


def _panels(axes: np.ndarray, run: Run, over: str, label: str, color: str | None,
            multi: bool) -> None:
    t0 = _t0(run)
    names = [j.replace("_joint", "") for j in run.wheel_joints]
    a_slip, a_eff, a_vel = axes
    if run.slip is not None:
        xs = _axis(run, run.slip, over, t0)
        for j, n in enumerate(names):
            a_slip.plot(xs, run.slip.v[:, j], _WHEEL_STYLES[j % 4] if multi else "-",
                        color=color, lw=1.0, label=f"{label} {n}" if label else n)
    elif not multi:
        a_slip.text(0.5, 0.5, "no slip topic, no estimate", transform=a_slip.transAxes,
                    ha="center")
    if _has_effort(run):
        assert run.effort is not None
        xs = _axis(run, run.effort, over, t0)
        for j, n in enumerate(names):
            a_eff.plot(xs, run.effort.v[:, j], _WHEEL_STYLES[j % 4] if multi else "-",
                       color=color, lw=1.0, label=f"{label} {n}" if label else n)
    elif not multi:
        a_eff.text(0.5, 0.5, "no wheel efforts recorded", transform=a_eff.transAxes,
                   ha="center")
    if run.v_body is not None:
        xs = _axis(run, run.v_body, over, t0)
        a_vel.plot(xs, run.v_body.v, color=color, lw=1.2,
                   label=f"{label} v" if label else f"v ({run.motion_topic})")
    if run.v_d is not None and len(run.v_d) and (over == "t" or run.motion is not None):
        a_vel.step(_axis(run, run.v_d, over, t0), run.v_d.v, where="post",
                   color=color or "k", lw=0.8, ls=":",
                   label=f"{label} v_d" if label else "v_d (/cmd_vel)")


def _finish(fig: object, axes: np.ndarray, over: str, title: str, out: str | Path,
            slip_topic: str | None) -> Path:
    axes[0].set_ylabel("slip ratio [-]" + (f"\n({slip_topic})" if slip_topic else ""))
    axes[1].set_ylabel("resistance moment\n(wheel effort) [N·m]")
    axes[2].set_ylabel("body velocity [m/s]")
    axes[2].set_xlabel({"x": "x [m]", "t": "t [s]", "s": "distance along the path [m]"}[over])
    for a in axes:
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, ncol=4, loc="best")
    fig.suptitle(title)  # type: ignore[attr-defined]
    fig.tight_layout()  # type: ignore[attr-defined]
    p = Path(out)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)  # type: ignore[attr-defined]
    import matplotlib.pyplot as plt

    plt.close(fig)  # type: ignore[arg-type]
    return p


def plot_run(run: Run, out: str | Path, over: str = "x", title: str = "") -> Path:
    """Fig. 12-style panels of one run into ``out`` (PNG); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    check_plottable(run)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    try:
        _panels(axes, run, over, "", None, False)
    except SignalError:
        plt.close(fig)
        raise
    return _finish(fig, axes, over, title or Path(run.path).name, out, run.slip_topic)


def plot_compare(runs: list[tuple[str, Run]], out: str | Path, over: str = "x",
                 title: str = "") -> Path:
    """Overlay several labelled runs (e.g. M1, M2, M3): one colour per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for _, run in runs:
        check_plottable(run)
    fig, axes = plt.subplots(3, 1, figsize=(9, 9.5), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    try:
        for i, (label, run) in enumerate(runs):
            _panels(axes, run, over, label, colors[i % len(colors)], True)
    except SignalError:
        plt.close(fig)
        raise
    slip_topics = {r.slip_topic for _, r in runs if r.slip_topic}
    return _finish(fig, axes, over, title or "compare: " + ", ".join(lb for lb, _ in runs),
                   out, ", ".join(sorted(slip_topics)) or None)

