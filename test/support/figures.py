"""What a plot drew: the figures a command saved, and the data of their artists.

``record_saved(monkeypatch)`` wraps ``matplotlib.figure.Figure.savefig`` (every
``fig.savefig`` and ``plt.savefig`` goes through it): the file is still written,
and the Figure is kept by the path it was saved to, so a test can check the data
of its lines, scatters and bars against the inputs instead of a PNG's size.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure


def record_saved(monkeypatch: pytest.MonkeyPatch) -> dict[Path, Figure]:
    """Figures saved from now on, by the (resolved) path they were written to."""
    saved: dict[Path, Figure] = {}
    original = Figure.savefig

    def savefig(self: Figure, fname: Any, *args: Any, **kwargs: Any) -> None:
        saved[Path(fname).resolve()] = self
        original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return saved


def the_figure(saved: dict[Path, Figure], path: str | Path) -> Figure:
    """The one figure saved to ``path`` (and that a file was written there)."""
    p = Path(path).resolve()
    assert p in saved, f"no figure saved to {p} (saved: {sorted(map(str, saved))})"
    assert p.stat().st_size > 0
    return saved[p]


def lines(ax: Axes) -> dict[str, np.ndarray]:
    """The (N, 2) data of the axes' labelled lines, by label (unlabelled ones left out)."""
    return {ln.get_label(): np.asarray(ln.get_xydata(), dtype=float) for ln in ax.get_lines()
            if not str(ln.get_label()).startswith("_")}


@dataclass(frozen=True)
class Scatter:
    """One scatter of an axes: its label ("" if none), points and whether they are filled."""

    label: str
    xy: np.ndarray       # (N, 2)
    filled: bool         # False: hollow markers (face colour "none")


def scatters(ax: Axes) -> list[Scatter]:
    """The axes' scatters, in drawing order, empty ones (legend entries) left out."""
    out = []
    for c in ax.collections:
        xy = np.asarray(c.get_offsets(), dtype=float).reshape(-1, 2)
        if not isinstance(c, PathCollection) or not len(xy):
            continue
        face = np.asarray(c.get_facecolor())
        lab = str(c.get_label())
        out.append(Scatter("" if lab.startswith("_") else lab, xy,
                           bool(face.size and np.any(face[:, 3] > 0))))
    return out


def points(found: list[Scatter], *, label: str | None = None, filled: bool | None = None
           ) -> np.ndarray:
    """The (N, 2) points of the scatters with that label and fill, in drawing order."""
    sel = [s.xy for s in found if (label is None or s.label == label)
           and (filled is None or s.filled == filled)]
    return np.concatenate(sel) if sel else np.empty((0, 2))


def texts(ax: Axes) -> list[str]:
    """The text artists written on the axes (not the labels or the title)."""
    return [t.get_text() for t in ax.texts]


def vlines(ax: Axes) -> list[float]:
    """The x of the axes' vertical lines (``axvline``: two points at one x)."""
    out = []
    for ln in ax.get_lines():
        x = np.asarray(ln.get_xdata(), dtype=float)
        if x.size == 2 and x[0] == x[1]:
            out.append(float(x[0]))
    return out
