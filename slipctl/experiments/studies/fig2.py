"""Fig. 2 of the paper: tractive efficiency and power against slip, six wheels.

The paper (Sec. II-B) states: TE peaks between s = 0.05 and 0.2; the power
needed at constant travel speed rises with slip, and its slope rises markedly
past s = 0.4.  :func:`run_fig2` computes the curves of the six Table 1 wheels
with the model and checks both statements.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from slipctl.core.rover.params import soil_preset, wheel_preset
from slipctl.core.terramechanics.performance import TractionCurve, traction_curve
from slipctl.core.terramechanics.wheel import WheelSoilModel

TABLE1_WHEELS = ("Wh31", "Wh32", "Wh21", "Wh22", "Wh11", "Wh12")
#: The paper does not give the vertical load of the Fig. 2 tests: an assumption.
DEFAULT_LOAD = 100.0
DEFAULT_SOIL = "hit_lss1_ding2015"


@dataclass(frozen=True)
class WheelVerdict:
    """What one wheel's curve says about the paper's two statements."""

    wheel: str
    te_peak_slip: float          # [-]
    te_peak: float               # [-]
    power_rises: bool            # P increases monotonically with s
    slope_low: float             # mean dP/ds over [0, 0.4] [W]
    slope_high: float            # mean dP/ds over [0.4, s_max] [W]
    eq2_max_error: float         # max relative difference Eq. 2 vs integrated M_R [-]

    @property
    def te_in_paper_band(self) -> bool:
        """TE peak within the paper's 0.05 <= s <= 0.2."""
        return 0.05 <= self.te_peak_slip <= 0.2

    @property
    def slope_rises(self) -> bool:
        """The power slope past s = 0.4 exceeds the one below it."""
        return self.slope_high > self.slope_low


def verdict(name: str, curve: TractionCurve) -> WheelVerdict:
    """Summarise a curve against the paper's statements."""
    ok = curve.converged
    s, p = curve.slip[ok], curve.power[ok]
    te = curve.tractive_efficiency
    i_peak = int(np.nanargmax(np.where(ok, te, np.nan)))

    def mean_slope(lo: float, hi: float) -> float:
        m = (s >= lo - 1e-9) & (s <= hi + 1e-9)
        if m.sum() < 2:
            return float("nan")
        return float((p[m][-1] - p[m][0]) / (s[m][-1] - s[m][0]))

    return WheelVerdict(
        wheel=name, te_peak_slip=float(curve.slip[i_peak]), te_peak=float(te[i_peak]),
        power_rises=bool(np.all(np.diff(p) > 0.0)),
        slope_low=mean_slope(0.0, 0.4), slope_high=mean_slope(0.4, float(s.max())),
        eq2_max_error=float(np.nanmax(curve.eq2_relative_error()[ok])))


def run_fig2(soil: str = DEFAULT_SOIL, load: float = DEFAULT_LOAD,
             slips: np.ndarray | None = None, speed: float = 0.01,
             wheels: tuple[str, ...] = TABLE1_WHEELS) -> dict[str, TractionCurve]:
    """The curves of the given wheels on one soil at one load [N] and speed [m/s]."""
    s = np.round(np.arange(0.0, 0.9001, 0.01), 10) if slips is None else slips
    soil_p = soil_preset(soil)
    return {w: traction_curve(WheelSoilModel(wheel_preset(w), soil_p), load, s, speed)
            for w in wheels}


def k_sensitivity(soil: str = DEFAULT_SOIL, load: float = DEFAULT_LOAD, wheel: str = "Wh31",
                  factors: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0)
                  ) -> list[tuple[float, float, float]]:
    """TE peak against the shear deformation modulus: rows (K [m], peak slip [-], TE max [-]).

    K sets how much shear displacement j the soil needs to mobilise its strength;
    j grows roughly like r_s * s * theta1, so the slip at which traction is
    mobilised, and with it the TE peak, scales with K / (r_s * theta1).
    """
    base = soil_preset(soil)
    s = np.round(np.arange(0.0, 0.9001, 0.01), 10)
    rows = []
    for f in factors:
        c = traction_curve(WheelSoilModel(wheel_preset(wheel), replace(base, K=base.K * f)),
                           load, s)
        rows.append((base.K * f, c.te_peak_slip(), float(np.nanmax(c.tractive_efficiency))))
    return rows


def plot_curves(curves: dict[str, TractionCurve], path: str | Path, title: str = "") -> None:
    """TE and P against slip (the two panels of Fig. 2), one line per wheel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_te, ax_p) = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, c in curves.items():
        ok = c.converged
        ax_te.plot(c.slip[ok], c.tractive_efficiency[ok], label=name)
        ax_p.plot(c.slip[ok], c.power[ok], label=name)
    ax_te.axvspan(0.05, 0.2, color="0.9", zorder=0, label="paper: TE peak band")
    ax_te.set_xlabel("slip ratio s [-]")
    ax_te.set_ylabel("tractive efficiency TE [-]")
    ax_te.set_ylim(bottom=0.0)
    ax_p.axvline(0.4, color="0.6", ls="--", lw=1, label="s = 0.4")
    ax_p.set_xlabel("slip ratio s [-]")
    ax_p.set_ylabel("power P [W]")
    for ax in (ax_te, ax_p):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(curves: dict[str, TractionCurve], soil: str, load: float) -> str:
    """Markdown report: per wheel, where TE peaks and how power grows, vs the paper."""
    verdicts = [verdict(k, v) for k, v in curves.items()]
    lines = [
        f"# Fig. 2 reproduction: {soil}, W = {load:g} N, v = 10 mm/s",
        "",
        "Generated by `slipctl experiment fig2 --write-docs`; the paper's statements (Sec. II-B): "
        "TE peaks between s = 0.05 and 0.2; power rises with slip, with a markedly "
        "steeper slope past s = 0.4.",
        "",
        "| wheel | TE peak at s | TE max | in 0.05-0.2 | P rises | dP/ds 0-0.4 [W] "
        "| dP/ds 0.4-0.9 [W] | slope rises | Eq. 2 max error |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for v in verdicts:
        lines.append(
            f"| {v.wheel} | {v.te_peak_slip:.2f} | {v.te_peak:.3f} | "
            f"{'yes' if v.te_in_paper_band else 'no'} | {'yes' if v.power_rises else 'no'} | "
            f"{v.slope_low:.4f} | {v.slope_high:.4f} | {'yes' if v.slope_rises else 'no'} | "
            f"{100 * v.eq2_max_error:.1f} % |")
    n_band = sum(v.te_in_paper_band for v in verdicts)
    n_rise = sum(v.power_rises and v.slope_rises for v in verdicts)
    lines += [
        "",
        f"TE peak inside the paper's band for {n_band} of {len(verdicts)} wheels; power "
        f"rising with a steeper slope past s = 0.4 for {n_rise} of {len(verdicts)}.",
    ]
    if n_band < len(verdicts):
        rows = k_sensitivity(soil, load)
        lines += [
            "",
            "Where the TE peak falls outside the paper's band, the parameter that moves it is "
            "the shear deformation modulus K (Wh31, same load; other parameters as preset):",
            "",
            "| K [mm] | TE peak at s | TE max |",
            "|---|---|---|",
            *[f"| {1e3 * k:.2f} | {p:.2f} | {m:.3f} |" for k, p, m in rows],
            "",
            "c1, c2, n1, c, phi and k_phi each move the peak by at most about 0.05 over "
            "their plausible ranges. The preset's K is not verified against Ding et al.'s table "
            "(config/soils.yaml gives its status); a K of 3 to 6 mm would put the peak inside "
            "the band. We report the disagreement instead "
            "of tuning K to fit.",
        ]
    return "\n".join(lines) + "\n"
