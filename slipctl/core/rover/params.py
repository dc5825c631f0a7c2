"""Model parameters: frozen, validated dataclasses and their YAML presets.

Every field is in SI units (m, N, Pa, rad) except where the name says otherwise
(``phi_deg`` in the YAML files).  A dataclass refuses a bad value on construction
with a :class:`ParameterError` that names the field and the value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from slipctl.core.validation import ParameterError, check_range
from slipctl.paths import config_dir

#: libyaml's safe loader where PyYAML has it (the same documents, ~10x faster:
#: config files are read at every run's start), else PyYAML's own.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass(frozen=True)
class WheelParams:
    """A rigid lugged wheel.

    Attributes
    ----------
    r : float
        Rim radius [m].
    b : float
        Width [m].
    h : float
        Lug height [m] (0 for a smooth wheel).
    n_lugs : int
        Number of lugs [-].
    lambda_s : float
        Lug-effect coefficient [-], 0 <= lambda_s <= 1: the soil shears at the
        radius ``r_s = r + lambda_s * h`` (Ding et al. 2009, ref. [18]).
    name : str
        Preset name, for reports.
    """

    r: float
    b: float
    h: float = 0.0
    n_lugs: int = 0
    lambda_s: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        check_range("wheel.r", self.r, 0.0, None, lo_open=True)
        check_range("wheel.b", self.b, 0.0, None, lo_open=True)
        check_range("wheel.h", self.h, 0.0, self.r)
        check_range("wheel.n_lugs", self.n_lugs, 0, None)
        if int(self.n_lugs) != self.n_lugs:
            raise ParameterError(f"wheel.n_lugs must be a whole number, got {self.n_lugs!r}")
        check_range("wheel.lambda_s", self.lambda_s, 0.0, 1.0)

    @property
    def r_s(self) -> float:
        """Shearing radius ``r + lambda_s * h`` [m]."""
        return self.r + self.lambda_s * self.h


@dataclass(frozen=True)
class SoilParams:
    """Wong-Reece soil with Ding's slip-sinkage and stress-distribution laws.

    Attributes
    ----------
    k_c : float
        Cohesive modulus of deformation [N/m^(n+1)] (may be negative in fits;
        ``k_c / b + k_phi`` must stay positive).
    k_phi : float
        Frictional modulus of deformation [N/m^(n+2)].
    n0, n1 : float
        Sinkage exponent ``n = n0 + n1 * |s|`` [-].
    c : float
        Cohesion [Pa].
    phi : float
        Internal friction angle [rad], 0 < phi < pi/2.
    K : float
        Shear deformation modulus [m] (Janosi-Hanamoto).
    c1, c2 : float
        Maximum-stress angle ``theta_m = (c1 + c2 * s) * theta1`` [-].
    c3 : float
        Leaving angle ``theta2 = -c3 * theta1`` [-], 0 <= c3 <= 1 (0: no rebound).
    K_y : float
        Lateral shear deformation modulus [m] (Ishigami 2007); defaults to ``K``.
    name : str
        Preset name, for reports.
    """

    k_c: float
    k_phi: float
    n0: float
    n1: float
    c: float
    phi: float
    K: float
    c1: float
    c2: float
    c3: float = 0.0
    K_y: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        check_range("soil.k_c", self.k_c)
        check_range("soil.k_phi", self.k_phi, 0.0, None)
        check_range("soil.n0", self.n0, 0.0, 3.0, lo_open=True)
        check_range("soil.n1", self.n1, 0.0, 3.0)
        check_range("soil.c", self.c, 0.0, None)
        check_range("soil.phi", self.phi, 0.0, math.pi / 2, lo_open=True, hi_open=True)
        check_range("soil.K", self.K, 0.0, None, lo_open=True)
        check_range("soil.c1", self.c1, 0.0, 1.0, lo_open=True)
        check_range("soil.c2", self.c2, -1.0, 1.0)
        check_range("soil.c3", self.c3, 0.0, 1.0)
        if self.K_y is not None:
            check_range("soil.K_y", self.K_y, 0.0, None, lo_open=True)

    @property
    def lateral_K(self) -> float:
        """Lateral shear deformation modulus [m]."""
        return self.K if self.K_y is None else self.K_y

    def symbols(self) -> dict[str, float]:
        """The parameters under their symbol names, SI (``phi`` in rad)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name != "name" and getattr(self, f.name) is not None}


def wheel_symbols(wheel: WheelParams) -> dict[str, float]:
    """The wheel parameters under their symbol names, SI, plus ``r_s`` [m]."""
    out: dict[str, float] = {f.name: getattr(wheel, f.name) for f in fields(wheel)
                             if f.name != "name"}
    out["r_s"] = wheel.r_s
    return out


_WHEEL_KEYS = {"r", "b", "h", "n_lugs", "lambda_s"}
_SOIL_KEYS = {"k_c", "k_phi", "n0", "n1", "c", "phi", "phi_deg", "K", "c1", "c2", "c3", "K_y"}


#: Parsed preset files by (path, modification time, size): a preset is read by every
#: node that starts (seven in one experiment run) and parsing it costs ~50 ms.
_YAML_CACHE: dict[tuple[str, int, int], dict[str, Any]] = {}


def load_yaml_mapping(path: Path) -> dict[str, Any]:
    """The mapping a YAML preset file holds (parsed once while the file is unchanged;
    callers must not modify it).  Raises ParameterError naming the file."""
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
        if key in _YAML_CACHE:
            return _YAML_CACHE[key]
        data = yaml.load(path.read_text(), Loader=_YAML_LOADER)
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f"cannot read preset file {path}: {exc}") from exc
    if not isinstance(data, dict):
        raise ParameterError(f"preset file {path} does not hold a mapping")
    _YAML_CACHE[key] = data
    return data


def soil_from_mapping(name: str, entry: Mapping[str, Any]) -> SoilParams:
    """Build a :class:`SoilParams` from a preset entry (``phi_deg`` or ``phi`` [rad])."""
    kw = {k: v for k, v in entry.items() if k in _SOIL_KEYS}
    if "phi_deg" in kw:
        deg = kw.pop("phi_deg")
        check_range(f"soil {name}: phi_deg", deg, 0.0, 90.0, lo_open=True, hi_open=True)
        kw["phi"] = math.radians(deg)
    missing = {"k_c", "k_phi", "n0", "n1", "c", "phi", "K", "c1", "c2"} - kw.keys()
    if missing:
        raise ParameterError(f"soil preset {name!r} lacks {sorted(missing)}")
    return SoilParams(name=name, **kw)


def wheel_from_mapping(name: str, entry: Mapping[str, Any]) -> WheelParams:
    """Build a :class:`WheelParams` from a preset entry."""
    kw = {k: v for k, v in entry.items() if k in _WHEEL_KEYS}
    missing = {"r", "b"} - kw.keys()
    if missing:
        raise ParameterError(f"wheel preset {name!r} lacks {sorted(missing)}")
    return WheelParams(name=name, **kw)


def load_soils(path: Path | None = None) -> dict[str, SoilParams]:
    """All soil presets of ``config/soils.yaml`` (or ``path``), by name."""
    data = load_yaml_mapping(path or config_dir() / "soils.yaml")
    return {k: soil_from_mapping(k, v) for k, v in (data.get("soils") or {}).items()}


def load_wheels(path: Path | None = None) -> dict[str, WheelParams]:
    """All wheel presets of ``config/wheels.yaml`` (or ``path``), by name."""
    data = load_yaml_mapping(path or config_dir() / "wheels.yaml")
    return {k: wheel_from_mapping(k, v) for k, v in (data.get("wheels") or {}).items()}


def _pick(kind: str, presets: Mapping[str, Any], name: str) -> Any:
    if name in presets:
        return presets[name]
    lowered = {k.lower(): k for k in presets}
    if name.lower() in lowered:
        return presets[lowered[name.lower()]]
    raise ParameterError(f"unknown {kind} {name!r}; known: {', '.join(sorted(presets))}")


def soil_preset(name: str, path: Path | None = None) -> SoilParams:
    """One soil preset by name (case-insensitive)."""
    result: SoilParams = _pick("soil", load_soils(path), name)
    return result


def wheel_preset(name: str, path: Path | None = None) -> WheelParams:
    """One wheel preset by name (case-insensitive)."""
    result: WheelParams = _pick("wheel", load_wheels(path), name)
    return result
