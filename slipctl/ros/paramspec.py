"""Validated ROS parameters, shared by the controller nodes, the tools and the sim bridge.

Nodes declare their parameters as :class:`ParamSpec` lists; :func:`declare_parameters`
turns them into ROS parameters with descriptors (description, ranges, read-only),
refuses bad initial values with a :class:`NodeParameterError` naming the parameter,
the value and the allowed range, and installs a set-parameters callback that refuses
bad run-time changes with the same message (returned as the failure reason, as
``ros2 param set`` shows it).  Choices are matched case-insensitively and handed to
the node in their canonical spelling.  A parameter that mirrors a field of a core
dataclass is built with :meth:`ParamSpec.from_field`, so its default, range and
description have one source: the field's :func:`~slipctl.core.validation.bounded`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from slipctl.core.errors import DomainError
from slipctl.core.validation import field_bound, field_default


class NodeParameterError(DomainError):
    """A ROS parameter has a value outside its allowed set."""


def plain(value: Any) -> str:
    """``value`` as a user reads it: plain numbers (no ``np.float64(...)``), lists, strings."""
    if isinstance(value, bool):
        return repr(value)
    if isinstance(value, int | float) and not isinstance(value, bool):
        return repr(float(value)) if isinstance(value, float) else repr(int(value))
    if isinstance(value, list | tuple):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    if hasattr(value, "tolist"):
        return plain(value.tolist())
    return repr(value)


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter: default, description and allowed values.

    ``lo``/``hi`` bound numbers (inclusive unless ``lo_open``/``hi_open``);
    ``choices`` lists allowed strings (matched case-insensitively, returned in the
    spelling given here); ``min_len``/``max_len`` bound array lengths, ``unique``
    refuses repeated entries; ``read_only`` parameters cannot change after start-up.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    min_len: int | None = None
    max_len: int | None = None
    finite: bool = True
    lo_open: bool = False
    hi_open: bool = False
    unique: bool = False

    @classmethod
    def from_field(cls, dataclass_type: type, field_name: str, name: str | None = None,
                   *, read_only: bool = False, default: Any = None) -> ParamSpec:
        """The parameter mirroring a :func:`~slipctl.core.validation.bounded` field.

        Default, interval and description come from the field (``default`` overrides
        the default, e.g. from the rover model); ``name`` defaults to the field name.
        """
        b = field_bound(dataclass_type, field_name)
        value = field_default(dataclass_type, field_name) if default is None else default
        return cls(name or field_name, value, b.doc, lo=b.lo, hi=b.hi, lo_open=b.lo_open,
                   hi_open=b.hi_open, read_only=read_only)

    def allowed(self) -> str:
        """Human-readable allowed set, for error messages."""
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        if self.lo is not None or self.hi is not None:
            left = "(" if self.lo_open else "["
            right = ")" if self.hi_open else "]"
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            text = f"{left}{lo}, {hi}{right}"
            if self.min_len is not None or self.max_len is not None:
                text += f", length in [{self.min_len or 0}, {self.max_len or 'inf'}]"
            return text
        if self.min_len is not None or self.max_len is not None:
            text = f"length in [{self.min_len or 0}, {self.max_len or 'inf'}]"
            return text + (", no repeats" if self.unique else "")
        if isinstance(self.default, bool):
            return "true or false"
        return "any finite value" if self.finite else "any value"

    def normalize(self, value: Any) -> Any:
        """``value`` in canonical form: a choice in the spelling of ``choices``."""
        if self.choices is not None and isinstance(value, str):
            for c in self.choices:
                if c.upper() == value.strip().upper():
                    return c
        return value

    def check(self, value: Any) -> str | None:
        """None if ``value`` is allowed, else the reason naming name, value and range."""
        bad = f"parameter '{self.name}' = {plain(value)} is not allowed: must be {self.allowed()}"
        if self.choices is not None:
            if not isinstance(value, str) or value.strip().upper() not in {
                    c.upper() for c in self.choices}:
                return bad
            return None
        values: Sequence[Any]
        if isinstance(value, list | tuple):
            if self.min_len is not None and len(value) < self.min_len:
                return bad
            if self.max_len is not None and len(value) > self.max_len:
                return bad
            if self.unique and len(set(value)) != len(value):
                return bad
            values = value
        else:
            values = [value]
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int | float):
                continue
            if self.finite and not math.isfinite(v):
                return bad
            if self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo):
                return bad
            if self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi):
                return bad
        return None

    def descriptor(self) -> ParameterDescriptor:
        """The rcl_interfaces descriptor (ranges only for scalar numbers)."""
        desc = ParameterDescriptor(description=self.description, read_only=self.read_only)
        extra = []
        if self.choices is not None:
            extra.append("one of: " + ", ".join(self.choices) + " (any case)")
        scalar = not isinstance(self.default, list | tuple | str | bool)
        if scalar and (self.lo is not None or self.hi is not None):
            if isinstance(self.default, int):
                desc.integer_range = [IntegerRange(
                    from_value=int(self.lo if self.lo is not None else -(2 ** 62)),
                    to_value=int(self.hi if self.hi is not None else 2 ** 62), step=0)]
            else:
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(self.lo if self.lo is not None else -sys.float_info.max),
                    to_value=float(self.hi if self.hi is not None else sys.float_info.max),
                    step=0.0)]
            if self.lo_open or self.hi_open:
                extra.append(f"in {self.allowed()}")
        elif self.lo is not None or self.hi is not None:
            extra.append(f"elements in {self.allowed()}")
        if self.min_len is not None or self.max_len is not None:
            extra.append(f"length in [{self.min_len or 0}, {self.max_len or 'inf'}]")
        if self.unique:
            extra.append("no repeated entries")
        desc.additional_constraints = "; ".join(extra)
        return desc


def _integer_override_as_float(node: Node, spec: ParamSpec) -> None:
    """``-p gear_ratio:=25`` for a floating-point parameter: the override is read as an
    integer; take it as the float it means (rclpy would refuse the type)."""
    if not isinstance(spec.default, float):
        return
    overrides = getattr(node, "_parameter_overrides", None)   # rclpy's, by name
    if not isinstance(overrides, dict):
        return
    given = overrides.get(spec.name)
    if given is not None and given.type_ is Parameter.Type.INTEGER:
        overrides[spec.name] = Parameter(spec.name, Parameter.Type.DOUBLE, float(given.value))


def declare_parameters(node: Node, specs: Sequence[ParamSpec],
                       on_change: Callable[[dict[str, Any]], None] | None = None
                       ) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` and return their (normalised) values by name.

    Raises
    ------
    NodeParameterError
        An initial value (default, params file or ``-p`` override) is outside
        its allowed set; the message names node, parameter, value and range.

    Later changes are checked the same way and refused with that reason;
    accepted changes are passed to ``on_change`` (name -> new value, normalised),
    which may refuse them too by raising a
    :class:`~slipctl.core.errors.DomainError` (e.g. v_min above v_max): it must then
    leave the node's state as it was.
    """
    by_name = {s.name: s for s in specs}
    values: dict[str, Any] = {}
    who = node.get_name()
    for spec in specs:
        _integer_override_as_float(node, spec)
        try:
            param = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except rclpy.exceptions.InvalidParameterValueException as exc:
            raise NodeParameterError(
                f"{who}: parameter '{spec.name}' refused: {exc}; "
                f"must be {spec.allowed()}") from exc
        except rclpy.exceptions.InvalidParameterTypeException as exc:
            raise NodeParameterError(
                f"{who}: parameter '{spec.name}' has the wrong type "
                f"(default {plain(spec.default)}): {exc}") from exc
        value = param.value
        reason = spec.check(value)
        if reason is not None:
            raise NodeParameterError(f"{who}: {reason}")
        values[spec.name] = spec.normalize(value)

    def callback(params: list[Parameter]) -> SetParametersResult:
        changed: dict[str, Any] = {}
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            reason = spec.check(p.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=f"{who}: {reason}")
            changed[p.name] = spec.normalize(p.value)
        if changed and on_change is not None:
            try:
                on_change(changed)
            except DomainError as exc:      # a combination the model refuses
                return SetParametersResult(successful=False, reason=f"{who}: {exc}")
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(callback)
    return values
