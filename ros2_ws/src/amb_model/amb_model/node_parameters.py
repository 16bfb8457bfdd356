"""Declared, bounded node parameters (ROS side, not core): one helper for every node.

Each node keeps its table ``PARAMETERS = {name: (default, description)}`` and adds a
parallel table ``LIMITS = {name: Limit(...)}``. :func:`declare` declares every parameter
with a descriptor carrying its range (``FloatingPointRange`` / ``IntegerRange``, so any
ROS tool shows it), its choices in the description, and ``read_only`` for what cannot
change at runtime; :func:`refusal` checks a set of new values against the same table
(rclpy does not enforce ranges on dynamically typed parameters, and not at all on
arrays), with a reason that names the parameter.

Adding a parameter: one line in ``PARAMETERS`` (default, description) and one in
``LIMITS``, e.g. ``"gain": Limit(0.0, 10.0)``, ``"count": Limit(0, 1000, integer=True)``,
``"mode": Limit(choices=("a", "b"), read_only=True)``, ``"file": Limit(read_only=True)``.
A numeric parameter without a ``Limit`` is a defect (a unit test checks every node).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

__all__ = ["Limit", "declare", "refusal", "check_value", "values", "usage"]


@dataclass(frozen=True)
class Limit:
    """What a parameter may hold: numbers in ``[lo, hi]`` (``integer`` for counts; lists
    element by element), strings from ``choices``, and whether it is ``read_only``."""

    lo: float | None = None
    hi: float | None = None
    integer: bool = False
    read_only: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None  # required list length (e.g. 2 for [x, y])
    max_length: int = 64  # longest accepted list

    def descriptor(self, description: str) -> ParameterDescriptor:
        text = description
        if self.choices:
            text += f" (one of: {', '.join(self.choices)})"
        if self.read_only:
            text += " (read-only: set at start)"
        d = ParameterDescriptor(description=text, dynamic_typing=True,
                                read_only=self.read_only)
        if self.lo is not None and self.hi is not None:
            if self.integer:
                d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi),
                                                step=1)]
            else:
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(self.lo), to_value=float(self.hi), step=0.0)]
            d.additional_constraints = f"{self.lo:g} <= value <= {self.hi:g}" + (
                " (integer)" if self.integer else "")
        return d


def _number(name: str, v: Any, limit: Limit) -> str | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        kind = "an integer" if limit.integer else "a number"
        return f"{name}: must be {kind}, got {type(v).__name__} {_short(v)}"
    if limit.integer and not isinstance(v, int):
        return f"{name}: must be an integer, got the float {v!r}"
    if not math.isfinite(v):
        return f"{name}: must be finite, got {v!r}"
    if limit.lo is not None and v < limit.lo or limit.hi is not None and v > limit.hi:
        unit = " (integer)" if limit.integer else ""
        return f"{name}: {v!r} is outside {limit.lo:g} .. {limit.hi:g}{unit}"
    return None


def _short(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:40] + "..."


def check_value(name: str, value: Any, default: Any, limit: Limit | None) -> str | None:
    """The reason ``value`` is refused for parameter ``name``, or None if it is fine.

    The type follows the default: a float default takes ints and floats, an int default
    ints only, a bool default bools only, a string default strings, a list default lists.
    """
    limit = limit or Limit()
    if isinstance(default, bool):
        return None if isinstance(value, bool) else \
            f"{name}: must be true or false, got {_short(value)}"
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)):
            if isinstance(value, (int, float)) and not isinstance(value, bool) \
                    and limit.length is None:
                value = [value]
            else:
                return f"{name}: must be a list, got {_short(value)}"
        if limit.length is not None and len(value) != limit.length:
            return f"{name}: must have {limit.length} entries, got {len(value)}"
        if len(value) > limit.max_length:
            return f"{name}: at most {limit.max_length} entries, got {len(value)}"
        for i, v in enumerate(value):
            reason = _number(f"{name}[{i}]", v, limit)
            if reason:
                return reason
        return None
    if isinstance(default, (int, float)):
        return _number(name, value, limit)
    if isinstance(default, str):
        if not isinstance(value, str):
            return f"{name}: must be a string, got {_short(value)}"
        if len(value) > 4096:
            return f"{name}: longer than 4096 characters"
        if limit.choices and value not in limit.choices:
            return f"{name}: expected one of {limit.choices}, got {_short(value)}"
        return None
    return None


def declare(node, parameters: dict[str, tuple],
            limits: dict[str, Limit]) -> tuple[dict[str, Any], list[str]]:
    """Declare every parameter of ``parameters`` on ``node`` with its ``limits``
    descriptor. Returns the values and the problems with the values given at start
    (rclpy refuses an out-of-range override: the parameter is then declared with its
    default and the problem listed, so the node can say why it refuses to run instead of
    dying in its constructor). Values are checked with :func:`refusal` as well."""
    from rclpy.exceptions import InvalidParameterValueException

    problems = []
    for name, entry in parameters.items():
        default, text = entry[0], entry[1]
        limit = limits.get(name)
        descriptor = limit.descriptor(text) if limit else ParameterDescriptor(
            description=text, dynamic_typing=True)
        try:
            node.declare_parameter(name, default, descriptor)
        except InvalidParameterValueException as exc:
            detail = " ".join(str(exc).split())
            problems.append(f"{name}: the value given at start is refused ({detail[-160:]})")
            node.declare_parameter(name, default, descriptor, ignore_override=True)
    current = values(node, parameters)
    reason = refusal(current, parameters, limits)
    if reason:
        problems.append(reason)
    return current, problems


def values(node, parameters: dict[str, tuple]) -> dict[str, Any]:
    """The current value of every parameter in ``parameters``."""
    return {name: node.get_parameter(name).value for name in parameters}


def refusal(new: dict[str, Any], parameters: dict[str, tuple], limits: dict[str, Limit],
            changed: list | None = None) -> str | None:
    """The first reason to refuse ``new`` (values by name), or None.

    ``changed``: the rclpy Parameters being set; a read-only one among them, or an unknown
    name, is refused too (rclpy refuses read-only ones itself; this says so in words).
    """
    if changed is not None:
        for prm in changed:
            if prm.name not in parameters:
                continue  # e.g. use_sim_time: rclpy's own
            limit = limits.get(prm.name)
            if limit is not None and limit.read_only:
                return f"{prm.name}: read-only (set it at start, with --ros-args -p)"
    for name, entry in parameters.items():
        if name not in new:
            continue
        reason = check_value(name, new[name], entry[0], limits.get(name))
        if reason:
            return reason
    return None


def usage(module: str, doc: str, parameters: dict[str, tuple],
          limits: dict[str, Limit]) -> str:
    """The ``--help`` text of node ``module`` (``pkg.node``): the first paragraph of its
    docstring ``doc``, how parameters are given, and one line per parameter (default,
    range or choices, read-only, description)."""
    pkg, _, node = module.rpartition(".")
    first = doc.strip().split("\n\n")[0]
    lines = [f"usage: python -m {module} --ros-args [-p NAME:=VALUE ...] "
             "[--params-file FILE]",
             f"       (ros2 run {pkg} {node} on a full ROS install)", "", first, "",
             "parameters (docs/twin_contract.md, docs/machine_file.md):"]
    width = max(map(len, parameters))
    for name, entry in parameters.items():
        default, text = entry[0], entry[1]
        limit = limits.get(name) or Limit()
        extra = []
        if limit.lo is not None and limit.hi is not None:
            extra.append(f"{limit.lo:g}..{limit.hi:g}" + (" integer" if limit.integer else ""))
        if limit.choices:
            extra.append("one of " + "|".join(limit.choices))
        if limit.read_only:
            extra.append("read-only")
        more = f" [{', '.join(extra)}]" if extra else ""
        lines.append(f"  {name:<{width}}  {default!r}{more}: {text}")
    return "\n".join(lines)
