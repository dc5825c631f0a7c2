"""Terrain families: a preset of ``config/terrains.yaml`` with parameters, as one string.

A terrain is named by a preset, optionally followed by family parameters in URL
query form: ``bumped_unsymmetrical?h_scale=2&grade_deg=5``.  The same string is the
sim bridge's ``terrain`` parameter, a run's ``terrain`` and a column of a sweep's
result table.  :func:`parse_terrain` checks the syntax, :func:`apply_params` the
names and ranges against the preset's kind; :func:`terrain_text` writes the
canonical form (parameters sorted by name, numbers in shortest form), so that two
spellings of one terrain give one string.

Parameters (SI units; a preset without parameters is exactly the preset):

===========  ============  ====================================================
kind         parameter     meaning
===========  ============  ====================================================
any          grade_deg     overall uphill grade along +x [deg], added to the
                           terrain from the slope presets' run-up (flat up to
                           x = 0.6 m, blended in over 0.4 m), in [-30, 30]
slope        angle_deg     the slope angle [deg], in [-45, 45]
bumps        h_scale       factor on every bump height [-], in [0, 10]
bumps        spacing       distance between bump centres along x [m], in
                           [0.05, 10]: the bumps are laid again from the first
                           preset bump over the preset's span (first to last
                           bump), their sizes cycled in the preset's x order
random       rms           RMS height of the rough part [m], in [0, 0.5]
random       corr_length   correlation length [m], in (0, 5]
===========  ============  ====================================================

No pybullet, no rclpy: pure parsing of strings and preset mappings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from slipctl.core.validation import ParameterError

#: (low, high, low-open) of every parameter, by name.
RANGES: dict[str, tuple[float, float, bool]] = {
    "grade_deg": (-30.0, 30.0, False),
    "angle_deg": (-45.0, 45.0, False),
    "h_scale": (0.0, 10.0, False),
    "spacing": (0.05, 10.0, False),
    "rms": (0.0, 0.5, False),
    "corr_length": (0.0, 5.0, True),
}
#: The parameters each terrain kind accepts (grade_deg: every kind).
KIND_PARAMS: dict[str, tuple[str, ...]] = {
    "flat": ("grade_deg",),
    "slope": ("angle_deg", "grade_deg"),
    "bumps": ("grade_deg", "h_scale", "spacing"),
    "random": ("corr_length", "grade_deg", "rms"),
}


@dataclass(frozen=True)
class TerrainRequest:
    """A preset name and its family parameters (sorted by name)."""

    preset: str
    params: tuple[tuple[str, float], ...] = ()

    @property
    def text(self) -> str:
        """The canonical terrain string."""
        return terrain_text(self.preset, dict(self.params))


def terrain_text(preset: str, params: Mapping[str, float] | None = None) -> str:
    """``preset?key=value&...`` with the keys sorted (just ``preset`` without parameters)."""
    if not params:
        return preset
    return preset + "?" + "&".join(f"{k}={float(params[k]):.12g}" for k in sorted(params))


def parse_terrain(text: str) -> TerrainRequest:
    """Split ``NAME`` or ``NAME?key=value&key=value`` into a :class:`TerrainRequest`.

    Raises ParameterError naming the string and what is wrong with it (empty name,
    a pair without ``=``, a repeated or unknown key, a value that is not a finite
    number or is outside its range).  Whether the keys suit the preset's kind is
    checked by :func:`apply_params`.
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError(f"terrain {text!r}: empty terrain name")
    name, sep, query = text.strip().partition("?")
    if not name:
        raise ParameterError(f"terrain {text!r}: no preset name before '?'")
    if sep and not query:
        raise ParameterError(f"terrain {text!r}: nothing after '?' (use NAME?key=value)")
    params: dict[str, float] = {}
    for pair in query.split("&") if query else []:
        key, eq, value = pair.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ParameterError(f"terrain {text!r}: {pair!r} is not key=value")
        if key in params:
            raise ParameterError(f"terrain {text!r}: parameter {key!r} given twice")
        params[key] = check_param(text, key, value)
    return TerrainRequest(name, tuple(sorted(params.items())))


def check_param(text: str, key: str, value: Any) -> float:
    """The value of family parameter ``key`` as a float, range-checked.

    Raises ParameterError naming the terrain, the parameter, the value and the range.
    """
    if key not in RANGES:
        raise ParameterError(
            f"terrain {text!r}: unknown parameter {key!r}; known: {', '.join(sorted(RANGES))}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"terrain {text!r}: parameter {key} = {value!r} is not a number") from None
    lo, hi, lo_open = RANGES[key]
    if not math.isfinite(v) or (v <= lo if lo_open else v < lo) or v > hi:
        raise ParameterError(
            f"terrain {text!r}: parameter {key} = {value!r} is outside "
            f"{'(' if lo_open else '['}{lo:g}, {hi:g}]")
    return v


def apply_params(text: str, entry: Mapping[str, Any],
                 params: Mapping[str, float]) -> dict[str, Any]:
    """A copy of the preset ``entry`` (one mapping of terrains.yaml) with ``params`` applied.

    Raises ParameterError when a parameter does not belong to the entry's kind.
    The returned entry may carry ``grade_deg``, which every kind honours.
    """
    kind = entry.get("kind")
    allowed = KIND_PARAMS.get(str(kind), ())
    for key in params:
        if key not in allowed:
            raise ParameterError(
                f"terrain {text!r}: parameter {key!r} does not apply to a {kind!r} terrain; "
                f"it takes {', '.join(allowed) or 'none'}")
    out = dict(entry)
    if "grade_deg" in params:
        out["grade_deg"] = float(params["grade_deg"])
    if kind == "slope" and "angle_deg" in params:
        out["angle_deg"] = float(params["angle_deg"])
    if kind == "random":
        for key in ("rms", "corr_length"):
            if key in params:
                out[key] = float(params[key])
    if kind == "bumps":
        out["bumps"] = _relaid_bumps(text, entry.get("bumps"), params)
    return out


def _relaid_bumps(text: str, bumps: Any, params: Mapping[str, float]) -> list[dict[str, Any]]:
    if not isinstance(bumps, list) or not bumps or not all(isinstance(b, dict) for b in bumps):
        raise ParameterError(f"terrain {text!r}: the preset has no list of bumps")
    items = [dict(b) for b in bumps]
    if "spacing" in params:
        ordered = sorted(items, key=lambda b: float(b["x"]))
        x_first, x_last = float(ordered[0]["x"]), float(ordered[-1]["x"])
        step = float(params["spacing"])
        count = math.floor((x_last - x_first) / step + 1e-9) + 1
        items = [{**ordered[k % len(ordered)], "x": x_first + k * step} for k in range(count)]
    scale = float(params.get("h_scale", 1.0))
    if scale != 1.0:
        items = [{**b, "h": float(b["h"]) * scale} for b in items]
    return items
