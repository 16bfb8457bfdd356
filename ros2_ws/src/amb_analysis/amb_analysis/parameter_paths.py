"""Machine parameters named by their path in the machine description.

A path is the one :class:`~amb_model.machine.MachineError` messages use:
``magnetic_bearings[0].controller.pid.kc``, ``rotor.masses[1].m``; ``[*]`` matches every
element of a list (``magnetic_bearings[*].sensor.gain``). Paths are resolved against the
machine's dict (``Machine.model_dump``) and set on a copy of it, which the schema then
validates like a file.
"""

from __future__ import annotations

import copy
import re
from typing import Any

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+|\*)\]|(\.)")

Token = str | int  # a key, a list index, or "*" for every index


def parse(path: str) -> tuple[Token, ...]:
    """``"a.b[0].c[*]"`` -> ``("a", "b", 0, "c", "*")``; ValueError for a malformed path."""
    if not isinstance(path, str) or not path:
        raise ValueError(f"parameter path: expected a non-empty string, got {path!r}")
    out: list[Token] = []
    pos, expect_key = 0, True
    while pos < len(path):
        m = _TOKEN.match(path, pos)
        if m is None:
            raise ValueError(f"parameter path {path!r}: unexpected {path[pos:]!r}")
        key, index, dot = m.groups()
        if key is not None:
            if not expect_key:
                raise ValueError(f"parameter path {path!r}: a '.' must separate names")
            out.append(key)
            expect_key = False
        elif index is not None:
            if not out or expect_key:
                raise ValueError(f"parameter path {path!r}: an index must follow a name")
            out.append("*" if index == "*" else int(index))
        else:
            if expect_key:
                raise ValueError(f"parameter path {path!r}: empty name")
            expect_key = True
        pos = m.end()
    if expect_key:
        raise ValueError(f"parameter path {path!r}: ends without a name")
    return tuple(out)


def format_path(tokens: tuple[Token, ...]) -> str:
    """Inverse of :func:`parse`."""
    text = ""
    for t in tokens:
        text += f"[{t}]" if isinstance(t, int) or t == "*" else (f".{t}" if text else t)
    return text


def expand(data: dict[str, Any], path: str) -> list[str]:
    """The concrete paths (no ``[*]``) that ``path`` names in ``data``; ValueError naming the
    first missing part when it names nothing."""
    tokens = parse(path)
    found: list[tuple[Token, ...]] = []

    def walk(node: Any, done: tuple[Token, ...], rest: tuple[Token, ...]) -> None:
        if not rest:
            found.append(done)
            return
        t = rest[0]
        where = format_path(done) or "machine"
        if t == "*":
            if not isinstance(node, list):
                raise ValueError(f"parameter path {path!r}: {where} is not a list")
            for i, item in enumerate(node):
                walk(item, (*done, i), rest[1:])
        elif isinstance(t, int):
            if not isinstance(node, list):
                raise ValueError(f"parameter path {path!r}: {where} is not a list")
            if t >= len(node):
                raise ValueError(f"parameter path {path!r}: {where} has {len(node)} "
                                 f"entries, no [{t}]")
            walk(node[t], (*done, t), rest[1:])
        else:
            if not isinstance(node, dict) or node.get(t) is None:
                raise ValueError(f"parameter path {path!r}: {where} has no {t!r}")
            walk(node[t], (*done, t), rest[1:])

    walk(data, (), tokens)
    if not found:
        raise ValueError(f"parameter path {path!r}: matches no entry (an empty list?)")
    return [format_path(f) for f in found]


def get(data: dict[str, Any], path: str) -> Any:
    """The value at a concrete ``path``."""
    node: Any = data
    for t in parse(path):
        node = node[t]
    return node


def set_values(data: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of ``data`` with each concrete path of ``values`` set."""
    out = copy.deepcopy(data)
    for path, value in values.items():
        tokens = parse(path)
        node: Any = out
        for t in tokens[:-1]:
            node = node[t]
        node[tokens[-1]] = value
    return out
