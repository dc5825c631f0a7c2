"""Terrains as heightfields: generation (numpy/scipy) and height/normal look-up.

A :class:`Heightfield` is a regular grid of heights ``z[j, i]`` [m] at
``x = x0 + i*dx``, ``y = y0 + j*dy`` [m].  Between the samples the surface is
the triangulation that Bullet's ``btHeightfieldTerrainShape`` builds (each cell
split along the diagonal from ``(i+1, j)`` to ``(i, j+1)``), so the height and
normal returned here are those of the surface pybullet holds
(``test_sim_world.py`` checks it with ray casts).  Outside the grid the edge
heights extend flat.

Terrain kinds (``config/terrains.yaml``): a flat plane, a uniform slope of any
angle (with a flat run-up and a circular-arc-like smooth blend), the "bumped
unsymmetrical" terrain of the paper's Fig. 11 (smooth bumps under one side
only), and a seeded random rough terrain (Gaussian-filtered white noise, RMS
height and correlation length as parameters).  Every kind is flat (z = 0) near
the start pose, and every kind takes an overall uphill grade.  A preset with
family parameters (bump height and spacing, rms and correlation length, grade)
is named by one string, ``bumped_unsymmetrical?h_scale=2&grade_deg=5``
(:mod:`slipctl.core.terrain.family`).

No pybullet, no rclpy: this module is pure computation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import gaussian_filter

from slipctl.core.terrain.family import apply_params, parse_terrain
from slipctl.core.validation import ParameterError, check_range
from slipctl.paths import config_dir

#: libyaml's safe loader where PyYAML has it (the same documents, ~10x faster:
#: config files are read at every run's start), else PyYAML's own.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

FloatArray = NDArray[np.float64]

KINDS = ("flat", "slope", "bumps", "random")


@njit(cache=True, nogil=True)
def height_and_slope(px: float, py: float, x0: float, y0: float, inv_dx: float, inv_dy: float,
            H: np.ndarray) -> tuple[float, float, float]:
    """(z [m], dz/dx [-], dz/dy [-]) of the triangulated grid at (px, py) [m]."""
    ny, nx = H.shape
    gx = (px - x0) * inv_dx
    gy = (py - y0) * inv_dy
    # outside the grid: clamp to the edge (flat extension, zero slope across it)
    fx = True
    fy = True
    if gx <= 0.0:
        gx = 0.0
        fx = False
    elif gx >= nx - 1:
        gx = nx - 1.0
        fx = False
    if gy <= 0.0:
        gy = 0.0
        fy = False
    elif gy >= ny - 1:
        gy = ny - 1.0
        fy = False
    i = min(int(gx), nx - 2)
    j = min(int(gy), ny - 2)
    u = gx - i
    v = gy - j
    z00 = H[j, i]
    z10 = H[j, i + 1]
    z01 = H[j + 1, i]
    z11 = H[j + 1, i + 1]
    if u + v <= 1.0:
        sx = z10 - z00
        sy = z01 - z00
        z = z00 + u * sx + v * sy
    else:
        sx = z11 - z01
        sy = z11 - z10
        z = z11 - (1.0 - u) * sx - (1.0 - v) * sy
    return z, (sx * inv_dx if fx else 0.0), (sy * inv_dy if fy else 0.0)


# a numba nopython kernel: the terrain packed as flat arrays and scalars, by design
@njit(cache=True, nogil=True)
def lookup_many(px: np.ndarray, py: np.ndarray, x0: float, y0: float, inv_dx: float,  # noqa: PLR0913
                inv_dy: float, H: np.ndarray, z: np.ndarray, n: np.ndarray) -> None:
    """Fill z[k] [m] and the unit upward normal n[k, :] [-] at points (px[k], py[k]) [m]."""
    for k in range(px.shape[0]):
        zk, gx, gy = height_and_slope(px[k], py[k], x0, y0, inv_dx, inv_dy, H)
        z[k] = zk
        inv = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
        n[k, 0] = -gx * inv
        n[k, 1] = -gy * inv
        n[k, 2] = inv


@dataclass(frozen=True)
class Heightfield:
    """A terrain: heights [m] on a regular grid (rows = y, columns = x).

    Attributes
    ----------
    heights : (ny, nx) array [m], read-only; ``heights[j, i]`` at ``(x0 + i*dx, y0 + j*dy)``.
    x0, y0 : grid origin [m] (world / odom frame).
    dx, dy : sample spacing [m].
    name : for reports.
    """

    heights: FloatArray
    x0: float
    y0: float
    dx: float
    dy: float
    name: str = ""
    _inv: tuple[float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        h = np.ascontiguousarray(self.heights, dtype=float)
        if h.ndim != 2 or min(h.shape) < 2:
            raise ParameterError(f"terrain heights must be a 2-D grid >= 2x2, got {h.shape}")
        if not np.all(np.isfinite(h)):
            raise ParameterError("terrain heights must be finite")
        for name in ("x0", "y0"):
            check_range(f"terrain.{name}", getattr(self, name))
        for name in ("dx", "dy"):
            check_range(f"terrain.{name}", getattr(self, name), 0.0, None, lo_open=True)
        h.setflags(write=False)
        object.__setattr__(self, "heights", h)
        object.__setattr__(self, "_inv", (1.0 / self.dx, 1.0 / self.dy))

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` samples."""
        ny, nx = self.heights.shape
        return ny, nx

    @property
    def x_max(self) -> float:
        """Largest x of the grid [m]."""
        return self.x0 + (self.shape[1] - 1) * self.dx

    @property
    def y_max(self) -> float:
        """Largest y of the grid [m]."""
        return self.y0 + (self.shape[0] - 1) * self.dy

    def height_normal(self, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Height [m] and unit upward normal [-] (last axis x, y, z) at points (x, y) [m]."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        shape = xb.shape
        px = np.ascontiguousarray(xb.ravel())
        py = np.ascontiguousarray(yb.ravel())
        z = np.empty(px.size)
        n = np.empty((px.size, 3))
        lookup_many(px, py, self.x0, self.y0, self._inv[0], self._inv[1], self.heights, z, n)
        return z.reshape(shape), n.reshape((*shape, 3))

    def height(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Height [m] of the surface at points (x, y) [m]."""
        return self.height_normal(x, y)[0]

    def kernel_args(self) -> tuple[float, float, float, float, FloatArray]:
        """``(x0, y0, 1/dx, 1/dy, heights)`` for :func:`lookup_many` in compiled callers."""
        return self.x0, self.y0, self._inv[0], self._inv[1], self.heights


# ---------------------------------------------------------------------- generators
@dataclass(frozen=True)
class Grid:
    """Extent [m] and spacing [m] of a generated terrain grid."""

    x_min: float = -1.5
    x_max: float = 7.0
    y_min: float = -1.5
    y_max: float = 1.5
    resolution: float = 0.02

    def __post_init__(self) -> None:
        check_range("grid.resolution", self.resolution, 1e-3, 1.0)
        if not (self.x_max - self.x_min >= 2 * self.resolution
                and self.y_max - self.y_min >= 2 * self.resolution):
            raise ParameterError(
                f"grid extent x [{self.x_min}, {self.x_max}], y [{self.y_min}, {self.y_max}] "
                f"is smaller than two cells of {self.resolution} m")

    def axes(self) -> tuple[FloatArray, FloatArray]:
        """Sample coordinates ``(xs, ys)`` [m]."""
        nx = round((self.x_max - self.x_min) / self.resolution) + 1
        ny = round((self.y_max - self.y_min) / self.resolution) + 1
        xs = self.x_min + self.resolution * np.arange(nx, dtype=float)
        ys = self.y_min + self.resolution * np.arange(ny, dtype=float)
        return np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)


def _from_grid(grid: Grid, z: FloatArray, name: str) -> Heightfield:
    return Heightfield(heights=z, x0=grid.x_min, y0=grid.y_min, dx=grid.resolution,
                       dy=grid.resolution, name=name)


def smoothstep(t: FloatArray) -> FloatArray:
    """C1 ramp from 0 (t <= 0) to 1 (t >= 1): ``3t^2 - 2t^3`` [-]."""
    c = np.clip(t, 0.0, 1.0)
    return np.asarray(c * c * (3.0 - 2.0 * c), dtype=float)


def flat(grid: Grid | None = None, name: str = "flat") -> Heightfield:
    """The plane z = 0."""
    g = grid or Grid()
    xs, ys = g.axes()
    return _from_grid(g, np.zeros((ys.size, xs.size)), name)


def slope(angle: float, x_start: float = 0.6, blend: float = 0.4, grid: Grid | None = None,
          name: str = "slope") -> Heightfield:
    """A uniform slope of ``angle`` [rad] rising along +x from ``x_start`` [m].

    Flat (z = 0) for ``x <= x_start``; over ``[x_start, x_start + blend]`` [m] the
    gradient grows smoothly (as a smoothstep) from 0 to ``tan(angle)``, beyond it is
    constant: ``z' = tan(angle) * smoothstep((x - x_start)/blend)``, integrated
    in closed form.
    """
    check_range("slope.angle", angle, -math.radians(45.0), math.radians(45.0))
    check_range("slope.blend", blend, 0.0, None)
    g = grid or Grid()
    xs, ys = g.axes()
    t = np.tan(angle)
    u = np.where(xs - x_start > 1e-9, xs - x_start, 0.0)  # exactly flat up to x_start
    if blend > 0.0:
        c = np.clip(u / blend, 0.0, 1.0)
        # integral of smoothstep over [0, c] * blend = blend*(c^3 - c^4/2)
        ramp = blend * (c ** 3 - 0.5 * c ** 4)
        z = t * np.where(u > blend, 0.5 * blend + (u - blend), ramp)
    else:
        z = t * np.maximum(u, 0.0)
    return _from_grid(g, np.broadcast_to(z, (ys.size, xs.size)).copy(), name)


@dataclass(frozen=True)
class Bump:
    """A smooth raised-cosine bump: height ``h`` [m] at ``(x, y)`` [m], radii ``rx, ry`` [m].

    ``z = h * (1 + cos(pi*rho))/2`` for ``rho = sqrt(((x-xc)/rx)^2 + ((y-yc)/ry)^2) < 1``.
    """

    x: float
    y: float
    h: float
    rx: float
    ry: float

    def __post_init__(self) -> None:
        check_range("bump.h", self.h, -0.5, 0.5)
        check_range("bump.rx", self.rx, 0.0, None, lo_open=True)
        check_range("bump.ry", self.ry, 0.0, None, lo_open=True)


def bumps(items: tuple[Bump, ...], grid: Grid | None = None,
          name: str = "bumps") -> Heightfield:
    """A flat plane with smooth bumps added (they may overlap; heights add)."""
    g = grid or Grid()
    xs, ys = g.axes()
    X, Y = np.meshgrid(xs, ys)
    z = np.zeros_like(X)
    for b in items:
        rho = np.hypot((X - b.x) / b.rx, (Y - b.y) / b.ry)
        z += np.where(rho < 1.0, 0.5 * b.h * (1.0 + np.cos(np.pi * np.minimum(rho, 1.0))), 0.0)
    return _from_grid(g, z, name)


def random_rough(rms: float, corr_length: float, seed: int, x_flat: float = 0.6,
                 ramp: float = 0.5, grid: Grid | None = None,
                 name: str = "random") -> Heightfield:
    """Seeded random rough terrain: Gaussian-filtered white noise.

    Parameters
    ----------
    rms : RMS height [m] of the rough part.
    corr_length : correlation length L [m]: the height autocorrelation is
        ``exp(-r^2/L^2)``, obtained by filtering white noise with a Gaussian of
        standard deviation ``L/2`` (a Gaussian kernel of std sigma gives the
        autocorrelation ``exp(-r^2/(4 sigma^2))``).
    seed : seed of ``numpy.random.default_rng`` (same seed, same terrain).
    x_flat, ramp : flat (z = 0) for ``x <= x_flat`` [m], full roughness from
        ``x_flat + ramp`` [m], a smoothstep window between.
    """
    check_range("random.rms", rms, 0.0, 0.5)
    check_range("random.corr_length", corr_length, 0.0, None, lo_open=True)
    check_range("random.ramp", ramp, 0.0, None)
    g = grid or Grid()
    xs, ys = g.axes()
    rng = np.random.default_rng(int(seed))
    noise = rng.standard_normal((ys.size, xs.size))
    sigma = 0.5 * corr_length / g.resolution
    field_ = gaussian_filter(noise, sigma=sigma, mode="wrap")
    std = float(field_.std())
    field_ *= rms / std if std > 0.0 else 0.0
    window = smoothstep((xs - x_flat) / ramp) if ramp > 0.0 else np.ones(xs.size)
    window[xs <= x_flat + 1e-9] = 0.0  # exactly flat (no 1e-33 residue of the ramp)
    return _from_grid(g, field_ * window[None, :], name)


# ---------------------------------------------------------------------- presets
def terrain_from_dict(name: str, spec: Mapping[str, Any], grid: Grid | None = None,
                      seed: int | None = None) -> Heightfield:
    """Build a terrain from one entry of ``config/terrains.yaml``.

    ``seed`` overrides the entry's seed (random kind only).  An entry's
    ``grade_deg`` [deg] adds an overall uphill grade along +x to any kind (the
    profile of :func:`slope` with its default run-up: flat up to x = 0.6 m,
    blended in over 0.4 m).
    """
    base = _terrain_kind(name, spec, grid, seed)
    grade = float(spec.get("grade_deg", 0.0) or 0.0)
    if grade == 0.0:
        return base
    ramp = slope(math.radians(grade), grid=grid or Grid())
    return Heightfield(heights=base.heights + ramp.heights, x0=base.x0, y0=base.y0,
                       dx=base.dx, dy=base.dy, name=name)


def _terrain_kind(name: str, spec: Mapping[str, Any], grid: Grid | None,
                  seed: int | None) -> Heightfield:
    kind = spec.get("kind")
    try:
        if kind == "flat":
            return flat(grid, name)
        if kind == "slope":
            return slope(math.radians(float(spec["angle_deg"])),
                         float(spec.get("x_start", 0.6)), float(spec.get("blend", 0.4)),
                         grid, name)
        if kind == "bumps":
            items = tuple(Bump(x=float(b["x"]), y=float(b["y"]), h=float(b["h"]),
                               rx=float(b["rx"]), ry=float(b["ry"])) for b in spec["bumps"])
            return bumps(items, grid, name)
        if kind == "random":
            return random_rough(float(spec["rms"]), float(spec["corr_length"]),
                                int(spec["seed"] if seed is None else seed),
                                float(spec.get("x_flat", 0.6)), float(spec.get("ramp", 0.5)),
                                grid, name)
    except (KeyError, TypeError) as exc:
        raise ParameterError(f"terrain {name!r}: bad or missing field {exc!r}") from exc
    raise ParameterError(f"terrain {name!r}: kind {kind!r} is not one of {KINDS}")


def terrain_names(path: Path | None = None) -> list[str]:
    """Names of the terrains in ``config/terrains.yaml`` (or ``path``)."""
    return sorted(_read(path)["terrains"])


def _read(path: Path | None) -> dict[str, Any]:
    p = path or config_dir() / "terrains.yaml"
    try:
        data = yaml.load(p.read_text(), Loader=_YAML_LOADER)
        if not isinstance(data, dict) or not isinstance(data.get("terrains"), dict):
            raise ParameterError(f"{p}: no 'terrains' mapping")
        return data
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f"cannot read terrain presets {p}: {exc!r}") from exc


def load_terrain(name: str, seed: int | None = None, path: Path | None = None) -> Heightfield:
    """The terrain ``name`` of ``config/terrains.yaml`` (or ``path``).

    ``name`` is a preset, optionally with family parameters
    (``bumped_unsymmetrical?h_scale=2&grade_deg=5``, :mod:`slipctl.core.terrain.family`).
    ``seed`` overrides the preset's seed (random terrains).  Raises ParameterError
    naming the string and the allowed presets or parameters.
    """
    request = parse_terrain(name)
    data = _read(path)
    presets = data["terrains"]
    if request.preset not in presets:
        raise ParameterError(
            f"parameter 'terrain' = {name!r} is not allowed: must be one of "
            f"{', '.join(sorted(presets))}, optionally with family parameters "
            "(NAME?key=value&...: grade_deg, h_scale, spacing, rms, corr_length, angle_deg)")
    entry = presets[request.preset]
    if not isinstance(entry, Mapping):
        raise ParameterError(f"terrain {request.preset!r}: the preset is not a mapping")
    if request.params:
        entry = apply_params(name, entry, dict(request.params))
    g = {**(data.get("grid") or {}), **(entry.get("grid") or {})}   # a preset's own wins
    try:
        grid = Grid(**{k: float(v) for k, v in g.items()}) if g else Grid()
    except TypeError as exc:
        raise ParameterError(f"terrain {request.preset!r}: bad grid {g!r}: {exc}") from None
    return terrain_from_dict(request.text, entry, grid, seed)
