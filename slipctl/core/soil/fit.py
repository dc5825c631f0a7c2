"""Soil identification: the parameters of our wheel-soil model that torque, slip and load
determine, with an uncertainty each (docs/soil.md).

The model (:class:`~slipctl.core.terramechanics.wheel.WheelSoilModel`, Eq. 1-4): at slip s
and vertical load W the load solve gives the entrance angle and the resistance moment
``M_R(s, W; soil)``, which a steadily driven wheel's motor torque balances.  The fit:

1. **screen and bin** (:mod:`slipctl.core.soil.samples`): non-finite, saturated and
   unloaded samples are ignored and counted; the rest are averaged per wheel x slip x
   load cell, one residual per cell, whose std is the samples' noise over sqrt(count)
   combined with a model error floor (``model_error_relative``);
2. **gate by excitation** - what the data cannot tell apart whatever the noise:
   fewer than ``min_distinct_slips`` distinct slips: nothing (one torque level per load
   cannot separate friction from shear deformation and sinkage); ``K`` needs slips
   spread over ``min_slip_spread``; ``c`` needs the load (normal stress) to vary by
   ``min_load_spread`` (else it trades with ``phi``); ``n0`` needs sinkage; ``k_c``
   and ``k_phi`` are never apart (one wheel width b gives only the lumped
   ``k = k_c/b + k_phi``, fitted as one parameter and shared at the prior's ratio);
   ``n1``, ``c1``, ``c2``, ``c3`` are the stress-distribution and slip-sinkage shape,
   kept at the prior;
3. **stage 1, maximum a posteriori**: bounded nonlinear least squares
   (:func:`scipy.optimize.least_squares`, trust-region reflective) of
   ``(M_R - T)/sigma_T`` (``sigma_T``: the cell's std of step 1)
   plus ``(z_model - z)/sinkage_sigma`` with sinkage, plus broad priors
   ``(x - x_prior)/prior_std`` on every gated candidate (``phi`` in rad, ``log K``,
   ``c`` in Pa, ``log k``, ``n0``);
4. **identifiability**, one parameter at a time: the posterior covariance
   ``(J'J/chi2_scale + P^-1)^-1`` (J the data Jacobian, ``chi2_scale =
   max(1, chi2/dof)``, P the prior covariance); a parameter is identified when its
   posterior std is under ``max_std_ratio`` of its prior std (the data, not the prior,
   fix it) and, for ``phi``, ``K`` and ``k``, under
   ``max_relative_std`` of its value (``c``: under ``max_cohesion_std`` of the larger of
   its value and the prior's); while one fails, the earliest failing one of
   :data:`ELIMINATION` (cohesion first) is fixed at the prior and stage 1 repeated; the
   fixed ones of :data:`NUISANCE` stay in the fit within their priors, so their
   uncertainty (not the prior's value) enters the others' value and std;
5. **stage 2**: least squares of the identified parameters without a prior (the
   nuisance ones within theirs); the std reported is the marginal posterior std at that
   point.  The soil reported keeps every unidentified parameter at the prior; when that
   soil's torque RMS exceeds ``max_torque_rms`` nothing is identified (a misfit: the
   drive did not excite what was fixed, or the loads and slips are off).  A stage that
   does not converge says so and identifies nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from slipctl.core.errors import DomainError
from slipctl.core.rover.params import SoilParams, WheelParams
from slipctl.core.soil.samples import (
    Binned,
    Excitation,
    TorqueSamples,
    bin_samples,
    excitation,
    screen,
)
from slipctl.core.terramechanics.wheel import WheelSoilModel

FloatArray = NDArray[np.float64]

#: The parameters reported, with config/soils.yaml's names, and their units.
UNITS = {"phi": "rad", "K": "m", "n0": "-", "n1": "-", "k_c": "N/m^(n+1)",
         "k_phi": "N/m^(n+2)", "c": "Pa", "c1": "-", "c2": "-", "c3": "-", "k": "N/m^(n+2)"}
#: Why the shape constants are never fitted from torque.
SHAPE_REASON = ("stress-distribution / slip-sinkage shape constant: torque, slip and load "
                "do not determine it (Ding 2009 fits it from single-wheel sweeps with "
                "sinkage and stress); kept at the prior soil")
LUMPED_REASON = ("one wheel width b gives only the lumped k = k_c/b + k_phi (reported as "
                 "'k'); k_c and k_phi are scaled together at the prior soil's ratio")


#: The order in which failing parameters are fixed at the prior, one at a time: cohesion
#: first (it barely moves the torque of a sand, Hutangkabodee 2006, and trades with phi
#: unless the normal stress varies widely), then the sinkage parameters, then K, phi.
ELIMINATION = ("c", "n0", "k", "K", "phi")
#: The fixed parameters whose uncertainty still counts (their prior std) in the std of the
#: identified ones: a K the data cannot fix widens phi's std (they trade along the
#: torque-slip curve).  Cohesion is fixed outright (its torque effect is small).
NUISANCE = ("phi", "K", "k", "n0")


class SoilFitError(DomainError):
    """Bad fit settings."""


@dataclass(frozen=True)
class FitSettings:
    """Settings of the soil fit (see the module docstring).

    Attributes
    ----------
    torque_noise_relative : assumed torque noise per sample, relative [-]
    saturation_torque : motor torque limit [N*m] (None: none known)
    slip_bin : slip cell width [-]; load_bin_relative : load cell width over the median
        load [-]
    min_distinct_slips, min_slip_spread [-], min_load_spread [-] : the excitation gates
    max_std_ratio : posterior over prior std for "identified" [-]
    max_relative_std : std over value for phi, K, k [-]
    max_cohesion_std : std of c over the larger of its value and the prior's [-]
    max_torque_rms : largest torque RMS of an identifying fit, relative [-]
    model_error_relative : the model's error floor per cell (loads, slips), relative [-]
    sinkage_sigma : sinkage measurement std [m]
    max_nfev : evaluations per least-squares stage
    """

    torque_noise_relative: float = 0.03
    saturation_torque: float | None = None
    slip_bin: float = 0.02
    load_bin_relative: float = 0.03
    min_distinct_slips: int = 3
    min_slip_spread: float = 0.05
    min_load_spread: float = 0.15
    max_std_ratio: float = 0.3
    max_relative_std: float = 0.15
    max_cohesion_std: float = 0.5
    max_torque_rms: float = 0.10
    model_error_relative: float = 0.01
    sinkage_sigma: float = 0.002
    max_nfev: int = 200

    def __post_init__(self) -> None:
        for name in ("torque_noise_relative", "slip_bin", "load_bin_relative",
                     "min_slip_spread", "min_load_spread", "max_std_ratio",
                     "max_relative_std", "max_cohesion_std", "max_torque_rms",
                     "model_error_relative", "sinkage_sigma"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
                raise SoilFitError(f"fit setting {name} = {v!r} must be finite and > 0")
        if self.saturation_torque is not None and not self.saturation_torque > 0.0:
            raise SoilFitError(f"saturation_torque = {self.saturation_torque!r} N*m must be > 0")
        if self.min_distinct_slips < 1 or self.max_nfev < 1:
            raise SoilFitError("min_distinct_slips and max_nfev must be >= 1")


@dataclass(frozen=True)
class ParameterEstimate:
    """One soil parameter: value and std in its unit (:data:`UNITS`), identified or not
    (then the value is the prior's and ``reason`` says why)."""

    name: str
    value: float
    std: float
    identified: bool
    reason: str = ""

    @property
    def unit(self) -> str:
        """The parameter's unit."""
        return UNITS[self.name]


@dataclass(frozen=True)
class SoilFit:
    """The result of a soil fit.

    Attributes
    ----------
    parameters : by name: config/soils.yaml's names plus the lumped ``k``
    soil : the fitted soil (unidentified parameters at the prior's values)
    torque_rms_relative : RMS(M_R - T) / RMS(T) over the kept samples [-]
    converged : every least-squares stage converged
    message : one line on the outcome
    ignored : samples ignored, by reason
    excitation : what the kept samples can tell apart
    cells : cells fitted (one residual each)
    """

    parameters: dict[str, ParameterEstimate]
    soil: SoilParams
    torque_rms_relative: float
    converged: bool
    message: str
    ignored: dict[str, int]
    excitation: Excitation
    cells: int

    def identified(self) -> list[str]:
        """Names of the identified parameters."""
        return [n for n, p in self.parameters.items() if p.identified]


@dataclass(frozen=True)
class _Candidate:
    name: str
    log: bool           # fitted as log(value)
    lo: float           # bounds in fit space (relative to the prior for log ones)
    hi: float
    prior_std: float    # in fit space


_CANDIDATES = (
    _Candidate("phi", False, 0.05, 1.4, 0.15),
    _Candidate("K", True, math.log(1e-4), math.log(0.3), 1.0),
    _Candidate("c", False, 0.0, 5.0e4, 2000.0),
    _Candidate("k", True, -6.0, 6.0, 1.5),        # log(k / k_prior)
    _Candidate("n0", False, 0.3, 2.0, 0.3),
)


def lumped_k(soil: SoilParams, wheel: WheelParams) -> float:
    """``k_c/b + k_phi`` [N/m^(n+2)]: the one pressure-sinkage modulus torque can see."""
    return soil.k_c / wheel.b + soil.k_phi


class _Problem:
    """Residuals of the binned data for a set of free candidates."""

    def __init__(self, wheel: WheelParams, prior: SoilParams, cells: Binned,
                 settings: FitSettings) -> None:
        self.wheel, self.prior, self.cells, self.settings = wheel, prior, cells, settings
        self.k0 = lumped_k(prior, wheel)
        rms = float(np.sqrt(np.mean(cells.torque ** 2))) if cells.torque.size else 1.0
        # a cell mean: the samples' noise over sqrt(count), plus the model's own error
        # floor (loads, slips); chi2_scale widens both when the residuals say more
        t = np.abs(cells.torque)
        noise = settings.torque_noise_relative * t / np.sqrt(np.maximum(cells.count, 1))
        self.sigma = np.hypot(noise, settings.model_error_relative * t) + 0.005 * rms + 1e-9

    def x_prior(self, c: _Candidate) -> float:
        if c.name == "k":
            return 0.0
        v = getattr(self.prior, c.name)
        return math.log(v) if c.log else float(v)

    def soil(self, names: tuple[str, ...], x: FloatArray) -> SoilParams:
        kw: dict[str, float] = {}
        for name, v in zip(names, x, strict=True):
            if name == "k":
                f = math.exp(v)
                kw["k_c"], kw["k_phi"] = self.prior.k_c * f, self.prior.k_phi * f
            elif name == "K":
                kw["K"] = math.exp(v)
            else:
                kw[name] = float(v)
        return replace(self.prior, name=self.prior.name + " (fitted)", **kw)

    def predict(self, soil: SoilParams, slip: FloatArray, load: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
        st = WheelSoilModel(self.wheel, soil).solve_load(load, np.clip(slip, -1.0, 1.0))
        return np.asarray(st.M_R, float), np.asarray(st.sinkage, float)

    def data_residuals(self, names: tuple[str, ...], x: FloatArray) -> FloatArray:
        m_r, z = self.predict(self.soil(names, x), self.cells.slip, self.cells.load)
        res = (m_r - self.cells.torque) / self.sigma
        if self.cells.sinkage is not None:
            res = np.concatenate([res, (z - self.cells.sinkage) / self.settings.sinkage_sigma])
        return res

    def jacobian(self, names: tuple[str, ...], x: FloatArray) -> FloatArray:
        base = self.data_residuals(names, x)
        cand = {c.name: c for c in _CANDIDATES}
        jac = np.empty((base.size, len(names)))
        for j, name in enumerate(names):
            h = 1e-3 * cand[name].prior_std
            xp = x.copy()
            xp[j] += h
            jac[:, j] = (self.data_residuals(names, xp) - base) / h
        return jac


def _gate(name: str, ex: Excitation, settings: FitSettings, has_sinkage: bool) -> str:
    """Why the excitation cannot determine ``name`` ('' when it can)."""
    if ex.distinct_slips < settings.min_distinct_slips:
        return (f"only {ex.distinct_slips} distinct slip(s) (needs "
                f"{settings.min_distinct_slips}): one torque level per load cannot separate "
                "friction (phi) from shear deformation (K) and sinkage; low confidence, "
                "kept at the prior soil")
    if name == "K" and ex.slip_spread < settings.min_slip_spread:
        return (f"the slips do not spread (5-95 % range {ex.slip_spread:.3f} < "
                f"{settings.min_slip_spread:g}): K shapes the torque-slip curve")
    if name == "c" and ex.load_spread < settings.min_load_spread:
        return (f"the normal stress hardly varies (load 5-95 % range {100 * ex.load_spread:.0f} "
                f"% of the median < {100 * settings.min_load_spread:.0f} %): cohesion cannot "
                "be told from friction")
    if name == "n0" and not has_sinkage:
        return "needs sinkage measurements (from torque alone it trades with k)"
    return ""


def _posterior(prob: _Problem, names: tuple[str, ...], x: FloatArray,
               nuisance: tuple[str, ...] = (), x_nuisance: FloatArray | None = None
               ) -> tuple[FloatArray, FloatArray]:
    """(posterior std, prior std) in fit space of ``names`` at ``x``, marginal over the
    ``nuisance`` candidates (at ``x_nuisance``, default the prior, with their prior std)."""
    cand = {c.name: c for c in _CANDIDATES}
    every = names + nuisance
    x_n = (np.array([prob.x_prior(cand[n]) for n in nuisance]) if x_nuisance is None
           else np.asarray(x_nuisance, float))
    x_all = np.concatenate([x, x_n])
    jac = prob.jacobian(every, x_all)
    res = prob.data_residuals(every, x_all)
    dof = max(res.size - len(names), 1)
    scale = max(1.0, float(res @ res) / dof)
    prior_std = np.array([cand[n].prior_std for n in every])
    info = jac.T @ jac / scale + np.diag(1.0 / prior_std ** 2)
    cov = np.linalg.pinv(info)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return std[:len(names)], prior_std[:len(names)]


def _physical_std(name: str, value: float, std_x: float) -> float:
    return value * std_x if name in ("K", "k") else std_x


def fit_soil(wheel: WheelParams, prior: SoilParams, samples: TorqueSamples,
             settings: FitSettings = FitSettings()) -> SoilFit:
    """Fit the identifiable soil parameters to per-sample torque, slip and load.

    Parameters
    ----------
    wheel : the wheel (radius [m], width [m], lugs).
    prior : the soil the unidentified parameters keep, and the fit's starting point.
    samples : slip [-], load [N], torque [N*m] (and sinkage [m]) per wheel sample.
    settings : :class:`FitSettings`.

    Returns
    -------
    SoilFit
        Every parameter of config/soils.yaml with value, std, identified and reason.
    """
    kept, ignored = screen(samples, settings.saturation_torque)
    ex = excitation(kept, settings.slip_bin)
    has_z = kept.sinkage is not None
    load_width = settings.load_bin_relative * (float(np.median(kept.load)) if len(kept)
                                               else 1.0)
    cells = bin_samples(kept, settings.slip_bin, max(load_width, 1e-9))
    prob = _Problem(wheel, prior, cells, settings)
    reasons = {c.name: _gate(c.name, ex, settings, has_z) for c in _CANDIDATES}
    gated = tuple(n for n, r in reasons.items() if not r)
    converged, message = True, ""
    x_final = {c.name: prob.x_prior(c) for c in _CANDIDATES}
    r1: Any = None
    identified: tuple[str, ...] = ()
    nuisance: tuple[str, ...] = ()
    x_nuisance: FloatArray | None = None
    if len(kept) == 0:
        message = "no usable sample (" + (", ".join(f"{v} {k}" for k, v in ignored.items())
                                          or "none given") + ")"
        converged = False
    elif gated:
        free = gated
        while free:
            r1 = _map_fit(prob, free + nuisance)
            if not r1.success:
                converged = False
                message = f"the fit did not converge (stage 1: {r1.message})"
                break
            worst, score, why = _worst(prob, free, r1.x, nuisance)
            if score < 1.0:
                identified = free
                break
            reasons[worst] = why
            free = tuple(n for n in free if n != worst)
            if worst in NUISANCE:
                nuisance = (*nuisance, worst)
        if identified:
            r2 = _ls_fit(prob, identified, nuisance, r1.x)
            if not r2.success:
                converged = False
                message = f"the fit did not converge (stage 2: {r2.message})"
                identified = ()
            else:
                x_final.update(zip(identified, r2.x[:len(identified)], strict=True))
                x_nuisance = r2.x[len(identified):]
                rms = _rms_relative(prob, prob.soil(identified, r2.x[:len(identified)]), kept)
                if not rms <= settings.max_torque_rms:
                    why = (f"the model with the rest at the prior does not explain the torques "
                           f"(RMS {100 * rms:.1f} % > {100 * settings.max_torque_rms:.0f} % "
                           "of the measured): loads or slips the model does not see (rough "
                           "ground, transients) or parameters the drive did not excite; "
                           "kept at the prior soil")
                    reasons.update({n: why for n in identified})
                    x_final = {c.name: prob.x_prior(c) for c in _CANDIDATES}
                    identified, message = (), "no parameter identified (misfit): " + why
    return _result(prob, kept, ignored, ex, identified, x_final,
                   (reasons, converged, message), (nuisance, x_nuisance))


def map_soil(wheel: WheelParams, prior: SoilParams, samples: TorqueSamples,
             settings: FitSettings = FitSettings()) -> SoilParams | None:
    """The first stage's soil (maximum a posteriori, every parameter the excitation
    allows free within its broad prior), identified or not; None when nothing can be
    fitted or the stage does not converge.  A starting point for loads that depend on
    the soil (:func:`slipctl.core.soil.identify.identify`), not an estimate."""
    kept, _ = screen(samples, settings.saturation_torque)
    if len(kept) == 0:
        return None
    ex = excitation(kept, settings.slip_bin)
    load_width = settings.load_bin_relative * float(np.median(kept.load))
    cells = bin_samples(kept, settings.slip_bin, max(load_width, 1e-9))
    prob = _Problem(wheel, prior, cells, settings)
    free = tuple(c.name for c in _CANDIDATES
                 if not _gate(c.name, ex, settings, kept.sinkage is not None))
    if not free:
        return None
    r1 = _map_fit(prob, free)
    return prob.soil(free, r1.x) if r1.success else None


def _map_fit(prob: _Problem, names: tuple[str, ...]) -> Any:
    """Stage 1: data plus broad priors on ``names``, the rest at the prior."""
    cand = {c.name: c for c in _CANDIDATES}
    x0 = np.array([prob.x_prior(cand[n]) for n in names])
    p_std = np.array([cand[n].prior_std for n in names])
    lo, hi = _bounds(prob, names)

    def residuals(x: FloatArray) -> FloatArray:
        return np.concatenate([prob.data_residuals(names, x), (x - x0) / p_std])

    return least_squares(residuals, np.clip(x0, lo, hi), bounds=(lo, hi), x_scale=p_std,
                         max_nfev=prob.settings.max_nfev, method="trf")


def _ls_fit(prob: _Problem, names: tuple[str, ...], nuisance: tuple[str, ...],
            start: FloatArray) -> Any:
    """Stage 2: ``names`` free from ``start`` without a prior, the ``nuisance`` ones free
    within their priors (their uncertainty, not the prior's value, enters the fit)."""
    cand = {c.name: c for c in _CANDIDATES}
    every = names + nuisance
    lo, hi = _bounds(prob, every)
    x0 = np.array([prob.x_prior(cand[n]) for n in nuisance])
    p_std = np.array([cand[n].prior_std for n in nuisance])
    k = len(names)

    def residuals(x: FloatArray) -> FloatArray:
        return np.concatenate([prob.data_residuals(every, x), (x[k:] - x0) / p_std])

    return least_squares(residuals, np.clip(start, lo, hi), bounds=(lo, hi),
                         x_scale=np.array([cand[n].prior_std for n in every]),
                         max_nfev=prob.settings.max_nfev, method="trf")


def _worst(prob: _Problem, names: tuple[str, ...], x: FloatArray,
           nuisance: tuple[str, ...]) -> tuple[str, float, str]:
    """The least determined of ``names`` at ``x``: (name, score, reason); score < 1: every
    one passes (posterior/prior std under max_std_ratio, relative std under
    max_relative_std for phi, K, k, max_cohesion_std for c)."""
    st = prob.settings
    x_nuisance = x[len(names):]
    x = x[:len(names)]
    std_x, p_std = _posterior(prob, names, x, nuisance, x_nuisance)
    best = ("", -math.inf, "")
    failing: list[tuple[str, float, str]] = []
    for j, n in enumerate(names):
        ratio = std_x[j] / p_std[j]
        value = abs(_value(prob, n, x[j]))
        phys = _physical_std(n, value, std_x[j])
        rel = phys / value if value > 0.0 else math.inf
        score = ratio / st.max_std_ratio
        why = (f"the data determine it poorly: posterior std {ratio:.2f} x the prior's "
               f"(needs < {st.max_std_ratio:g}); kept at the prior soil")
        limit = st.max_relative_std
        if n == "c":    # of the larger of value and prior: a sand's c is near zero
            rel, limit = phys / max(value, prob.prior.c, 1.0), st.max_cohesion_std
        if n in ("phi", "K", "k", "c") and rel / limit > score:
            score = rel / limit
            why = (f"the data determine it poorly: std {100 * rel:.0f} % of the value (needs "
                   f"< {100 * limit:.0f} %); kept at the prior soil")
        if score > best[1]:
            best = (n, score, why)
        if score >= 1.0:
            failing.append((n, score, why))
    if failing:     # the nuisance first: the parameter fixed is the earliest of ELIMINATION
        return min(failing, key=lambda f: ELIMINATION.index(f[0]))
    return best


def _bounds(prob: _Problem, names: tuple[str, ...]) -> tuple[FloatArray, FloatArray]:
    cand = {c.name: c for c in _CANDIDATES}
    return (np.array([cand[n].lo for n in names], float),
            np.array([cand[n].hi for n in names], float))


def _value(prob: _Problem, name: str, x: float) -> float:
    if name == "k":
        return prob.k0 * math.exp(x)
    return math.exp(x) if name == "K" else float(x)


def _result(prob: _Problem, kept: TorqueSamples, ignored: dict[str, int], ex: Excitation,
            identified: tuple[str, ...], x_final: dict[str, float],
            outcome: tuple[dict[str, str], bool, str],
            nuisance: tuple[tuple[str, ...], FloatArray | None]) -> SoilFit:
    reasons, converged, message = outcome
    names = tuple(x_final)
    soil = prob.soil(names, np.array([x_final[n] for n in names]))
    std: dict[str, float] = {}
    if identified and converged:
        std_x, _ = _posterior(prob, identified, np.array([x_final[n] for n in identified]),
                              *nuisance)
        std = {n: _physical_std(n, _value(prob, n, x_final[n]), std_x[j])
               for j, n in enumerate(identified)}
    params: dict[str, ParameterEstimate] = {}
    for c in _CANDIDATES:
        v = _value(prob, c.name, x_final[c.name])
        s = std.get(c.name, _physical_std(c.name, v, c.prior_std)) if c.name in identified \
            else _physical_std(c.name, v, c.prior_std)
        why = reasons[c.name] or ("" if c.name in identified else
                                  message or "not fitted")
        params[c.name] = ParameterEstimate(c.name, v, float(s), c.name in identified, why)
    if identified and converged and "c" not in identified:
        c_est = params["c"]
        per = _cohesion_sensitivity(prob, identified, x_final)
        shown = ", ".join(f"{n} {100 * v:+.1f} %" for n, v in per.items())
        params["c"] = replace(c_est, reason=(
            f"{c_est.reason}; the identified values hold at c = {c_est.value:.0f} Pa: per "
            f"{COHESION_STEP:.0f} Pa more cohesion {shown}"))
    k_est = params["k"]
    for n in ("k_c", "k_phi"):
        v = getattr(soil, n)
        params[n] = ParameterEstimate(n, v, abs(v) * k_est.std / k_est.value, False,
                                      LUMPED_REASON)
    for n in ("n1", "c1", "c2", "c3"):
        params[n] = ParameterEstimate(n, float(getattr(soil, n)), float("nan"), False,
                                      SHAPE_REASON)
    order = ("phi", "K", "n0", "n1", "k_c", "k_phi", "k", "c", "c1", "c2", "c3")
    params = {n: params[n] for n in order}
    rms_rel = _rms_relative(prob, soil, kept)
    if not message:
        message = (f"identified {', '.join(identified)}" if identified
                   else "no parameter identified (low confidence): see the reasons")
    return SoilFit(params, soil, rms_rel, converged, message, ignored, ex,
                   len(prob.cells.count))


#: The cohesion step [Pa] of the sensitivity reported when c is not identified.
COHESION_STEP = 100.0


def _cohesion_sensitivity(prob: _Problem, identified: tuple[str, ...],
                          x_final: dict[str, float]) -> dict[str, float]:
    """Relative change [-] of each identified parameter per :data:`COHESION_STEP` more
    cohesion, the fit's linearisation at ``x_final`` (the least-squares refit's shift
    ``-(J'J)^-1 J' j_c``, J the identified parameters' columns, j_c cohesion's): how far
    the values identified with c at the prior depend on it (phi and c trade where the
    normal stress varies little)."""
    names = (*identified, "c")
    jac = prob.jacobian(names, np.array([x_final[n] for n in names]))
    shift = -np.linalg.lstsq(jac[:, :-1], jac[:, -1], rcond=None)[0] * COHESION_STEP
    out: dict[str, float] = {}
    for j, n in enumerate(identified):
        value = _value(prob, n, x_final[n])
        out[n] = (math.expm1(shift[j]) if n in ("K", "k")
                  else shift[j] / value if value else math.nan)
    return out


def _rms_relative(prob: _Problem, soil: SoilParams, kept: TorqueSamples) -> float:
    """RMS(M_R - T) / RMS(T) over ``kept`` [-] (NaN without samples)."""
    if not len(kept):
        return float("nan")
    m_r, _ = prob.predict(soil, kept.slip, kept.load)
    rms_t = float(np.sqrt(np.mean(kept.torque ** 2)))
    return float(np.sqrt(np.mean((m_r - kept.torque) ** 2)) / rms_t) if rms_t > 0 \
        else float("nan")


@dataclass
class SoilFitter:
    """Window-by-window feeding of :func:`fit_soil` (for a live node or a distance sweep).

    ``add`` appends a window of samples (the oldest are dropped beyond ``capacity``);
    ``fit`` fits everything held; ``reset`` forgets (a soil change).  Ignored-sample
    counts of :func:`fit_soil` refer to the samples held.
    """

    wheel: WheelParams
    prior: SoilParams
    settings: FitSettings = field(default_factory=FitSettings)
    capacity: int = 50_000
    _parts: list[TorqueSamples] = field(default_factory=list, repr=False)

    def add(self, samples: TorqueSamples) -> None:
        """Append a window of samples."""
        self._parts.append(samples)
        held = sum(len(p) for p in self._parts)
        while len(self._parts) > 1 and held - len(self._parts[0]) >= self.capacity:
            held -= len(self._parts.pop(0))

    @property
    def held(self) -> int:
        """Samples held [-]."""
        return sum(len(p) for p in self._parts)

    def fit(self) -> SoilFit:
        """:func:`fit_soil` of the samples held."""
        return fit_soil(self.wheel, self.prior, TorqueSamples.concatenate(self._parts),
                        self.settings)

    def reset(self) -> None:
        """Forget every sample."""
        self._parts.clear()
