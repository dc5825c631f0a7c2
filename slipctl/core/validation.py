"""Validation of numeric model fields: the one range check and the bounded field.

A frozen dataclass of the core refuses a bad value on construction with a
:class:`ParameterError` that names the field, the value and the allowed interval.
A field declared with :func:`bounded` carries its interval (and its description,
with its unit) so the dataclass (:func:`check_bounds`) and a ROS parameter built
from it (``slipctl.ros.paramspec.ParamSpec.from_field``) enforce the same range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from slipctl.core.errors import DomainError


class ParameterError(DomainError):
    """A model parameter is missing, non-finite or outside its allowed range."""


def all_finite(values: Any) -> bool:
    """Whether every value of the float array (or sequence of floats) ``values`` is
    finite: ``np.isfinite(values).all()``, at a third of its cost on the few values of
    a control period (numpy's reduction costs microseconds of set-up)."""
    items = values.ravel().tolist() if hasattr(values, "ravel") else values
    return all(map(math.isfinite, items))


def check_range(name: str, value: float, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, hi_open: bool = False) -> None:
    """Raise :class:`ParameterError` unless ``lo (<|<=) value (<|<=) hi``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {float(value)!r}")
    bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
    bad_hi = hi is not None and (value >= hi if hi_open else value > hi)
    if bad_lo or bad_hi:
        raise ParameterError(f"{name} = {float(value)!r} is outside "
                             f"{_interval(lo, hi, lo_open, hi_open)}")


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}{right}"


@dataclass(frozen=True)
class Bound:
    """The allowed interval and the description (with its unit) of a numeric field.

    Declared once on a dataclass field with :func:`bounded`; the dataclass checks it
    on construction (:func:`check_bounds`) and a ROS parameter built from the field
    (``slipctl.ros.paramspec.ParamSpec.from_field``) shows and enforces the same range.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    doc: str = ""

    def check(self, name: str, value: float) -> None:
        """Raise :class:`ParameterError` naming ``name`` unless ``value`` is inside."""
        check_range(name, value, self.lo, self.hi, self.lo_open, self.hi_open)

    def text(self) -> str:
        """The interval as text, e.g. ``(0, 10]``."""
        return _interval(self.lo, self.hi, self.lo_open, self.hi_open)


def bounded(default: float, doc: str, *, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False, hi_open: bool = False) -> Any:
    """A dataclass field with a default, a :class:`Bound` and a description ``doc``."""
    return field(default=default,
                 metadata={"bound": Bound(lo, hi, lo_open, hi_open, doc)})


def field_bound(cls: type, name: str) -> Bound:
    """The :class:`Bound` declared on field ``name`` of dataclass ``cls``."""
    for f in fields(cls):
        if f.name == name and "bound" in f.metadata:
            bound: Bound = f.metadata["bound"]
            return bound
    raise KeyError(f"{cls.__name__} has no bounded field {name!r}")


def field_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of dataclass ``cls``."""
    for f in fields(cls):
        if f.name == name:
            return f.default
    raise KeyError(f"{cls.__name__} has no field {name!r}")


def check_bounds(obj: Any, prefix: str) -> None:
    """Check every :func:`bounded` field of dataclass instance ``obj``.

    Raises :class:`ParameterError` naming ``prefix.field``, the value and the interval.
    """
    for f in fields(obj):
        bound = f.metadata.get("bound")
        if bound is not None:
            bound.check(f"{prefix}.{f.name}", getattr(obj, f.name))
