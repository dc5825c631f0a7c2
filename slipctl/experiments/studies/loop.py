"""``experiment loop``: the M3 speed loop as a sampled system (issue 23, chatter).

The plant is measured, not modelled: the simulated rover (flat ground, the
experiment's soil) drives at ``v_d`` with M1's equal wheel speeds ``v_c / r_s``,
and ``v_c`` steps by ``step`` at ``t_step``.  Sampled as the lockstep graph does it
(the state of period k is published, the command computed from it is applied for
period k, its effect is seen at period k + 1), the step response ``y[n]`` is the
plant from ``v_c`` to the measured body speed with the one-period delay and the
zero-order hold counted (``y[0] = 0``).

The compensator is the core law itself (:class:`VelocityCompensator`): its
response to a unit impulse of the measurement is its feedback part ``K(z)``.  The
loop ``L = K(z) P(z)`` on the unit circle gives the gain and phase margins, and
the RMS of the command's period-to-period change for white odometry noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from slipctl.core.control.modes import RateLimiter, RateLimits
from slipctl.core.control.pid import PidParams, VelocityCompensator
from slipctl.experiments.engine.outputs import Outputs

DT = 0.01
#: The law before issue 23: the raw measurement, a first-order derivative filter.
BEFORE = PidParams(tau_m=0.0, tau_d=0.1)


def plant_step(v_d: float = 0.2, step: float = 0.005, t_step: float = 4.0,
               t_end: float = 8.0) -> np.ndarray:
    """The measured unit step response ``y[n]`` [-] of body speed to ``v_c``, n >= 0."""
    from sim_bridge.config import SimConfig
    from sim_bridge.world import SimWorld
    from slipctl.core.rover.limits import DEFAULT_WHEEL_ACCELERATION
    from slipctl.core.rover.rover_file import default_rover
    from slipctl.core.rover.top_speed import wheel_speed_limit

    # the mux's limits, as config/controller.yaml sets them: El-Dorado II's wheel
    # velocity limit (its URDF's, 3 rad/s) and the mux's acceleration limit (10 rad/s^2)
    limits = RateLimits(omega_max=wheel_speed_limit(default_rover()),
                        alpha_max=DEFAULT_WHEEL_ACCELERATION)

    def drive(with_step: bool) -> np.ndarray:
        limiter = RateLimiter(limits)
        with SimWorld(SimConfig()) as w:
            r_s = w.rover.wheel.r_s
            periods_per_step = round(DT / w.dt)
            v = []
            for k in range(round(t_end / DT)):
                v.append(float(w.state().linear_velocity_body[0]))
                v_c = v_d + (step if with_step and k * DT >= t_step else 0.0)
                w.set_wheel_velocity_targets(limiter.update(np.full(4, v_c / r_s), DT))
                w.step(periods_per_step)
        return np.asarray(v)

    k0 = round(t_step / DT)
    return np.asarray((drive(True) - drive(False))[k0:] / step)


def controller_impulse(params: PidParams, n: int = 3000) -> np.ndarray:
    """``-dv_c/dv_m`` [-] of the law for a unit impulse of the measurement, n samples.

    The difference of two runs that differ only in one sample of the measurement
    (the reference ramps and filters alike in both): the law is linear in ``v_m``
    inside its wide limits, so this is exactly its feedback part."""
    wide = replace(params, v_min=-10.0, v_max=10.0, stop_speed=-1.0, max_accel=1.0e4)
    base, kicked = VelocityCompensator(wide), VelocityCompensator(wide)
    base.update(0.1, 0.0, DT)
    kicked.update(0.1, 0.0, DT)
    out = [kicked.update(0.1, 1.0e-3 if k == 0 else 0.0, DT).v_c
           - base.update(0.1, 0.0, DT).v_c for k in range(n)]
    return -np.asarray(out) / 1.0e-3


#: FFT length: the grid is theta = 2 pi k / NFFT, k = 1 .. NFFT/2 (Nyquist last).
NFFT = 2 ** 15


def frequency_response(h: np.ndarray) -> np.ndarray:
    """``sum_n h[n] z^-n`` at ``z = exp(j theta)`` on the grid of :func:`grid`."""
    return np.asarray(np.fft.rfft(h, NFFT)[1:])


def grid() -> np.ndarray:
    """The normalised frequencies theta [rad/sample] of :func:`frequency_response`."""
    return 2.0 * math.pi * np.arange(1, NFFT // 2 + 1) / NFFT


@dataclass(frozen=True)
class Margins:
    """Margins of one loop: gain margin [dB] at the phase crossover [rad/s] (the
    smallest), phase margin [deg] at the gain crossover [rad/s] (None: |L| never
    crosses 1), and the noise-to-command figure."""

    gain_margin_db: float
    phase_crossover: float
    phase_margin_deg: float | None
    gain_crossover: float | None
    noise_gain: float   # RMS of dv_c per period / RMS of white noise on v_m [-]
    modulus_margin: float   # min |1 + L| [-]: the distance of L from -1


def margins(L: np.ndarray, K: np.ndarray, theta: np.ndarray) -> Margins:
    """Margins of ``L`` and the noise gain of ``K / (1 + L)`` on the grid ``theta``."""
    mag = np.abs(L)
    flips = np.flatnonzero(np.diff(np.sign(L.imag)) != 0)
    cross: list[int] = [int(j) for j in flips if L.real[j] < 0]
    cross.append(theta.size - 1)                    # Nyquist: L is real there
    j = min(cross, key=lambda i: -mag[i])
    gains = np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0)
    pm = wc = None
    if gains.size:
        g = int(gains[-1])
        pm = float(np.degrees(np.angle(-L[g])))
        wc = float(theta[g] / DT)
    d = np.abs((1.0 - np.exp(-1j * theta)) * K / (1.0 + L)) ** 2
    noise = math.sqrt(float(np.trapezoid(d, theta)) / math.pi)
    return Margins(-20.0 * math.log10(mag[j]), float(theta[j] / DT), pm, wc, noise,
                   float(np.min(np.abs(1.0 + L))))


@dataclass
class LoopReport:
    """The measured plant, the loops before and after, the plot."""

    step: np.ndarray
    rows: list[tuple[str, Margins]]
    r_s: float
    plot: Path | None = None

    def to_json(self) -> dict[str, Any]:
        """Plain data for ``--json``."""
        return {"plant_step": self.step[:60].tolist(), "shearing_radius": self.r_s,
                "loops": [{"law": k, **m.__dict__} for k, m in self.rows]}


def loop_study(outputs: Outputs, tau_m: tuple[float, ...] = (0.2, 0.3, 0.4, 0.5, 0.7)
               ) -> LoopReport:
    """Measure the plant, analyse the loops, write the plot and the report."""
    from slipctl.core.rover.rover_file import default_rover

    step = plant_step()
    h = np.diff(np.concatenate([[0.0], step]))
    theta = grid()
    P = frequency_response(h)
    laws = [("before: raw v_m, tau_d = 0.1 s", BEFORE),
            ("before, k_d = 0", replace(BEFORE, kd=0.0))]
    laws += [(f"tau_m = {t:g} s" + (" (default)" if t == PidParams().tau_m else ""),
              PidParams(tau_m=t)) for t in tau_m]
    rows, curves = [], {}
    for name, p in laws:
        K = frequency_response(controller_impulse(p))
        rows.append((name, margins(K * P, K, theta)))
        curves[name] = K * P
    rep = LoopReport(step, rows, default_rover().wheel.r_s)
    rep.plot = _plot(rep, theta, P, curves, outputs.path("loop_analysis.png"))
    outputs.report("loop", "loop-analysis", loop_markdown(rep), (rep.plot,))
    return rep


def _plot(rep: LoopReport, theta: np.ndarray, P: np.ndarray,
          curves: dict[str, np.ndarray], path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = theta / DT
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    ax[0].plot(np.arange(60) * DT, rep.step[:60], "k.-")
    ax[0].set(xlabel="time after the v_c step [s]", ylabel="body speed / v_c step [-]",
              title="measured plant (one period of delay: y[0] = 0)")
    shown = {k: v for k, v in curves.items() if "k_d = 0" not in k and
             ("before" in k or "default" in k or "0.3" in k)}
    for name, L in {"plant P": P, **shown}.items():
        ax[1].semilogx(w, 20 * np.log10(np.abs(L)), label=name)
        ax[2].semilogx(w, np.degrees(np.unwrap(np.angle(L))), label=name)
    ax[1].axhline(0.0, color="grey", lw=0.8)
    ax[2].axhline(-180.0, color="grey", lw=0.8)
    for a in ax[1:]:
        a.axvline(math.pi / DT, color="grey", ls=":", lw=0.8)
        a.set_xlabel("frequency [rad/s] (dotted: Nyquist, 100 Hz loop)")
    ax[1].set(ylabel="|L| [dB]", title="loop gain L = K P")
    ax[2].set(ylabel="phase of L [deg]", title="loop phase", ylim=(-270, 45))
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def loop_markdown(rep: LoopReport) -> str:
    """The generated "loop-analysis" section of docs/results.md."""
    y = rep.step
    lines = [
        "## M3's speed loop at 100 Hz (issue 23: chatter)",
        "",
        "Generated by `slipctl experiment loop --write-docs`: the plant measured on the "
        "simulated rover (flat, v_d = 0.2 m/s, a 5 mm/s step of v_c with M1's equal "
        "wheel speeds, sampled as the lockstep graph samples it), the compensator's "
        "feedback K(z) from the core law's impulse response, L = K P on the unit "
        f"circle. Plant step response: y[0] = {y[0]:.3f} (one period of delay), "
        f"y[1] = {y[1]:.3f}, peak {y.max():.3f} at {int(np.argmax(y)) * DT:.2f} s, "
        f"DC {y[-50:].mean():.3f}; |P| at the Nyquist frequency "
        f"{abs(np.sum(np.diff(np.concatenate([[0.0], y])) * (-1.0) ** np.arange(y.size))):.3f}.",
        "",
        "| law | gain margin [dB] | at [rad/s] | phase margin [deg] | crossover [rad/s] | "
        "min abs(1 + L) | command change per 5 mm/s of white odometry noise [rad/s RMS] |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, m in rep.rows:
        pm = "-" if m.phase_margin_deg is None else f"{m.phase_margin_deg:.0f}"
        wc = "-" if m.gain_crossover is None else f"{m.gain_crossover:.0f}"
        noise = (f"{0.005 * m.noise_gain / rep.r_s:.3f}" if m.gain_margin_db > 0.0
                 else "unstable")
        lines.append(f"| {name} | {m.gain_margin_db:+.1f} | {m.phase_crossover:.0f} | {pm} | "
                     f"{wc} | {m.modulus_margin:.2f} | {noise} |")
    lines += [
        "",
        "A negative gain margin is an unstable loop: |L| > 1 where its phase is -180 deg "
        "(at the Nyquist frequency, a period-2 cycle), held to a limit cycle by the mux's "
        "acceleration limit (0.1 rad/s a period). The noise column is linear (the mux's "
        "limit caps the real figure at 0.1 rad/s). The delay counted: the plant's y[0] = 0 "
        "is the period between the /odom sample the compensator steps on and the "
        "command's first effect, the ZOH is in the measured response.",
        "",
        "![loop analysis](loop_analysis.png)",
    ]
    return "\n".join(lines)
