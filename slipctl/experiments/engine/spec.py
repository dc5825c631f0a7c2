"""What one closed-loop run is: :class:`RunSpec`, its key and its plain-data form.

A spec is a frozen dataclass validated on construction.  It crosses process
boundaries (the ``experiment run --spec-json`` subprocess, a dask worker, a sweep's
result table) as the plain mapping of :meth:`RunSpec.to_dict`, and comes back
through :meth:`RunSpec.from_dict`, which refuses unknown fields by name.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import PurePath
from typing import Any

from slipctl.core.control.modes import METHODS as CONTROL_METHODS
from slipctl.core.errors import DomainError
from slipctl.core.terrain.family import parse_terrain
from slipctl.core.validation import ParameterError

#: The controller graph's laws and RATIO (fixed front/rear wheel speed ratio, Fig. 7).
METHODS = (*CONTROL_METHODS, "RATIO")
#: The paper measures between x0 = 1.5 m and 4 m (Table 3).
X_FROM, X_TO = 1.5, 4.0
#: Fields that say where and how a run is executed, not what it is (not in the key).
PLACEMENT = ("bag", "domain_id")


class RunSpecError(DomainError):
    """A run specification has a missing, unknown or out-of-range field."""


Scalar = bool | int | float | str


@dataclass(frozen=True)
class RunSpec:
    """What to run.

    Attributes
    ----------
    terrain : terrain of config/terrains.yaml, optionally with family parameters
        (``bumped_unsymmetrical?h_scale=2&grade_deg=5``); stored in canonical form.
    method : M1, M2, M3, SLIP_FF (controller graph) or RATIO (fixed front/rear wheel
        speed ratio, Fig. 7); stored upper-case.
    seed : terrain and odometry-noise seed (None: the preset's)
    v_d : desired body speed [m/s] (controller methods)
    x_end : the run ends when the body passes this x [m]
    t_limit : the run ends after this much simulated time [s] at the latest
    x_from, x_to : metric window [m]
    ratio : omega_front / omega_rear (RATIO)
    omega_base : the slower wheel pair's speed [rad/s] (RATIO)
    start_x : start position [m]
    odom_noise : standard deviation of the odometry twist noise [m/s]
    soil : soil preset of config/soils.yaml the simulated rover drives on (None: the
        rover file's)
    rover : rover file (docs/rovers.md) the run simulates and controls, or the name of a
        shipped one of config/rovers/ (``rocker_bogie6``); None: the default rover,
        El-Dorado II (config/rovers/eldorado2.yaml), as before rover files
    overrides : ROS parameters of the graph's nodes as ``("node_name.parameter", value)``
        pairs, sorted, e.g. ``(("velocity_compensator.kd", 0.0),)``; they win over the
        params files
    bag : bag path (.mcap); None: no bag is kept (a temporary one is used)
    domain_id : ROS domain of the run (isolation between parallel runs)
    """

    terrain: str
    method: str
    seed: int | None = None
    v_d: float = 0.2
    x_end: float = 4.1
    t_limit: float = 60.0
    x_from: float = X_FROM
    x_to: float = X_TO
    ratio: float = 1.0
    omega_base: float = 1.5
    start_x: float = 0.0
    odom_noise: float = 0.0
    soil: str | None = None
    rover: str | None = None
    overrides: tuple[tuple[str, Scalar | tuple[Scalar, ...]], ...] = ()
    bag: str | None = None
    domain_id: int = 0

    def __post_init__(self) -> None:
        try:
            terrain = parse_terrain(self.terrain).text
        except ParameterError as exc:
            raise RunSpecError(str(exc)) from exc
        object.__setattr__(self, "terrain", terrain)
        method = str(self.method).upper()
        if method not in METHODS:
            raise RunSpecError(f"method {self.method!r} is not one of {', '.join(METHODS)}")
        object.__setattr__(self, "method", method)
        if self.seed is not None and (isinstance(self.seed, bool)
                                      or not isinstance(self.seed, int) or self.seed < 0):
            raise RunSpecError(f"seed = {self.seed!r} must be a whole number >= 0 or None")
        for name in ("v_d", "x_end", "t_limit", "ratio", "omega_base"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
                raise RunSpecError(f"{name} = {v!r} must be finite and > 0")
        for name in ("x_from", "x_to", "start_x", "odom_noise"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v)):
                raise RunSpecError(f"{name} = {v!r} must be a finite number")
        if self.odom_noise < 0.0:
            raise RunSpecError(f"odom_noise = {self.odom_noise!r} must be >= 0")
        if not self.x_from < self.x_to:
            raise RunSpecError(f"x_from = {self.x_from!r} must be below x_to = {self.x_to!r}")
        if self.soil is not None and not (isinstance(self.soil, str) and self.soil):
            raise RunSpecError(f"soil = {self.soil!r} must be a preset name or None")
        if self.rover is not None and not (isinstance(self.rover, str) and self.rover):
            raise RunSpecError(f"rover = {self.rover!r} must be a rover file, a shipped "
                               "rover's name or None")
        object.__setattr__(self, "overrides", _overrides(self.overrides))
        if not 0 <= self.domain_id <= 232:
            raise RunSpecError(f"domain_id = {self.domain_id!r} is outside [0, 232]")

    @property
    def label(self) -> str:
        """Short name for progress lines and file names."""
        extra = f"_r{self.ratio:g}" if self.method == "RATIO" else ""
        seed = "" if self.seed is None else f"_s{self.seed}"
        terrain = re.sub(r"[^A-Za-z0-9_.-]+", "_", self.terrain.replace("=", ""))
        rover = "" if self.rover is None else re.sub(
            r"[^A-Za-z0-9_-]+", "_", PurePath(self.rover).stem) + "_"
        return f"{rover}{terrain}{seed}_{self.method}{extra}"

    @property
    def key(self) -> str:
        """16 hex digits naming what the run is (every field but bag and domain_id).

        ``rover`` None is left out, so the runs from before rover files keep their keys
        (and a resumed table its finished runs)."""
        data = {k: v for k, v in self.to_dict().items() if k not in PLACEMENT
                and not (k == "rover" and v is None)}
        text = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def placed(self, *, bag: str | None = None, domain_id: int | None = None) -> RunSpec:
        """The same run with another bag path and/or ROS domain."""
        return replace(self, bag=self.bag if bag is None else bag,
                       domain_id=self.domain_id if domain_id is None else domain_id)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-ready): overrides as a mapping."""
        d = asdict(self)
        d["overrides"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.overrides}
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        """The spec of :meth:`to_dict`'s mapping; RunSpecError names unknown fields."""
        if not isinstance(data, Mapping):
            raise RunSpecError(f"a run spec must be a mapping, got {data!r}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise RunSpecError(f"unknown run spec field(s) {', '.join(map(repr, unknown))}; "
                               f"known: {', '.join(sorted(known))}")
        for name in ("terrain", "method"):
            if name not in data:
                raise RunSpecError(f"run spec lacks {name!r}")
        d = dict(data)
        over = d.get("overrides", ())
        if isinstance(over, Mapping):
            d["overrides"] = tuple(over.items())
        elif isinstance(over, list | tuple):
            d["overrides"] = tuple(tuple(p) for p in over)
        try:
            return cls(**d)
        except TypeError as exc:
            raise RunSpecError(f"bad run spec {dict(data)!r}: {exc}") from exc


def _overrides(items: Any) -> tuple[tuple[str, Scalar | tuple[Scalar, ...]], ...]:
    """Sorted ``(node.parameter, value)`` pairs; lists become tuples (hashable)."""
    pairs = items.items() if isinstance(items, Mapping) else items
    out: dict[str, Scalar | tuple[Scalar, ...]] = {}
    for pair in pairs:
        if not (isinstance(pair, tuple | list) and len(pair) == 2):
            raise RunSpecError(f"override {pair!r} is not a (name, value) pair")
        key, value = pair
        if not isinstance(key, str) or key.count(".") != 1 or key.startswith(".") \
                or key.endswith("."):
            raise RunSpecError(f"override {key!r} is not 'node_name.parameter'")
        if key in out:
            raise RunSpecError(f"override {key!r} given twice")
        if isinstance(value, list | tuple):
            value = tuple(value)
            if not all(isinstance(v, Scalar) for v in value):
                raise RunSpecError(f"override {key} = {value!r}: elements must be numbers, "
                                   "booleans or strings")
        elif not isinstance(value, Scalar):
            raise RunSpecError(f"override {key} = {value!r} must be a number, boolean, "
                               "string or a list of them")
        if isinstance(value, float) and not math.isfinite(value):
            raise RunSpecError(f"override {key} = {value!r} must be finite")
        out[key] = value
    return tuple(sorted(out.items()))
