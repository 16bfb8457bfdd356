"""Hypothesis strategies for machine dicts: valid machines and hostile mutations of them.

A valid machine is small (a few elements, up to three bearings) so the analyses run in
milliseconds. A mutation replaces any value in the tree (numbers across many decades
including 0, negative, huge, nan, inf; wrong types; names with separators), drops a key,
adds an unknown key, or moves a node index out of range. Used by test_machine_fuzz.py.
"""

from __future__ import annotations

import copy
import math

from hypothesis import strategies as st

# numbers that break naive numerics: zero, signs, extremes, non-finite, near-bounds
SPECIAL = [0, 0.0, -0.0, 1, -1, 1e-300, -1e-300, 5e-324, 1e-30, 1e-9, 1e-6, 1e-4, 0.5,
           0.499999, -0.999, 1e6, 1e13, 1e30, 1e300, -1e300, 1.7976931348623157e308,
           math.inf, -math.inf, math.nan, 10**400, -(10**20), True, False]


def decades(lo: int = -12, hi: int = 13) -> st.SearchStrategy[float]:
    """Positive floats spread evenly over the decades 10^lo .. 10^hi."""
    return st.builds(lambda e, f: f * 10.0 ** e, st.integers(lo, hi - 1),
                     st.floats(1.0, 9.999, allow_nan=False))


hostile_number = st.one_of(
    st.sampled_from(SPECIAL),
    decades(-320, 308),
    decades(-320, 308).map(lambda v: -v),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
)
hostile_name = st.one_of(
    st.sampled_from(["", ".", "..", "x/../../../name", "a b", ".x", "A/B", "A\\B", "A\x00",
                     "\u00e9t\u00e9", "A" * 200, "-A", "1A", "A.x", "~", "$HOME", "con"]),
    st.text(max_size=40),
)
hostile_value = st.one_of(
    hostile_number, hostile_name,
    st.sampled_from([None, [], {}, [1, 2], {"a": 1}, "1e5", "nan", "inf", [math.nan]]),
)


@st.composite
def valid_machines(draw) -> dict:
    """A machine dict the schema accepts (most of the time: bounds are drawn near them)."""
    n_sections = draw(st.integers(1, 3))
    elements = []
    for _ in range(n_sections):
        od = draw(decades(-3, 0))
        elements.append({
            "length": draw(decades(-2, 1)), "od": od,
            "id": draw(st.sampled_from([0.0, 0.3 * od, 0.8 * od])),
            "material": draw(st.sampled_from(["steel", "alu"])),
            "n": draw(st.integers(1, 4)),
        })
    n_nodes = sum(e["n"] for e in elements) + 1
    node = st.integers(0, n_nodes - 1)
    materials = {"steel": {"E": draw(decades(10, 12)), "nu": draw(st.floats(-0.5, 0.49)),
                           "rho": draw(decades(3, 5))},
                 "alu": {"E": 7e10, "G": 2.6e10, "rho": 2700.0}}
    masses = [{"node": draw(node), "m": draw(decades(-2, 3)), "jp": draw(decades(-5, 1)),
               "jt": draw(decades(-5, 1))} for _ in range(draw(st.integers(0, 2)))]
    supports = [{"node": draw(node), "k": draw(decades(3, 9)), "c": draw(decades(0, 4))}
                for _ in range(draw(st.integers(0, 2)))]
    bearing_nodes = draw(st.lists(node, min_size=0, max_size=min(3, n_nodes), unique=True))
    bearings = []
    for i, k in enumerate(bearing_nodes):
        gap = draw(decades(-4, -2))
        if draw(st.booleans()):
            actuator = {"K": draw(decades(-7, -3)), "i0": draw(decades(-1, 1)), "c": gap}
        else:
            actuator = {"ki": draw(decades(0, 4)), "ks": draw(decades(3, 8))}
        law = {}
        if draw(st.booleans()):
            law["pid"] = {"kc": draw(decades(-1, 2)),
                          "ti": draw(st.one_of(st.none(), decades(-3, 0))),
                          "td": draw(decades(-5, -2)), "tau_d": draw(decades(-6, -3))}
        if not law or draw(st.booleans()):
            law["tf"] = {"num": [1.0], "den": [draw(decades(-6, -3)), 1.0]}
        bearings.append({
            "name": f"B{i}", "actuator_node": k, "sensor_node": draw(node),
            "actuator": actuator,
            "sensor": {"gain": draw(decades(2, 5)), "tau": draw(decades(-6, -3))},
            "amplifier": {"gain": draw(decades(-1, 1)), "tau": draw(decades(-5, -3))},
            "controller": law,
            **({"clearance": 0.5 * gap} if draw(st.booleans()) else {}),
        })
    d = {
        "name": "fuzz",
        "materials": materials,
        "rotor": {"beam_theory": draw(st.sampled_from(["timoshenko", "rayleigh",
                                                        "euler_bernoulli"])),
                  "elements": elements, "masses": masses,
                  "rotating_damping": draw(st.sampled_from([0.0, 1e-5]))},
        "supports": supports,
        "magnetic_bearings": bearings,
        "unbalance": [{"node": draw(node), "me": draw(decades(-7, -3)),
                       "phase": draw(st.floats(-7, 7))}],
        "static_loads": [{"node": draw(node), "fx": 0.0, "fy": -draw(decades(-1, 3))}],
        "gravity": draw(st.booleans()),
        "model": {"guyan": draw(st.booleans()),
                  "n_modes": draw(st.one_of(st.none(), st.integers(1, 12)))},
    }
    if draw(st.booleans()):
        d["stator"] = {"nodes": [{"m": draw(decades(-1, 2)), "k": draw(decades(5, 9)),
                                  "c": draw(decades(0, 3))}]}
        if bearings and draw(st.booleans()):
            bearings[0]["stator_actuator_node"] = 0
            bearings[0]["stator_sensor_node"] = 0
    return d


def _paths(tree, prefix=()):
    """Every (container path, key) in a nested dict/list."""
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield prefix, k
            yield from _paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield prefix, i
            yield from _paths(v, prefix + (i,))


def _get(tree, path):
    for p in path:
        tree = tree[p]
    return tree


@st.composite
def mutated_machines(draw) -> dict:
    """A valid machine with 1..3 hostile edits."""
    d = copy.deepcopy(draw(valid_machines()))
    for _ in range(draw(st.integers(1, 3))):
        spots = list(_paths(d))
        if not spots:
            break
        path, key = draw(st.sampled_from(spots))
        parent = _get(d, path)
        action = draw(st.sampled_from(["value", "value", "number", "number", "drop", "extra",
                                       "node", "scale"]))
        if action == "drop":
            del parent[key]
        elif action == "extra" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["extra", "colour", "E ", "__class__"]))] = \
                draw(hostile_value)
        elif action == "node":
            parent[key] = draw(st.sampled_from([-1, 10**6, 99, 2**63]))
        elif action == "scale" and isinstance(parent[key], (int, float)) \
                and not isinstance(parent[key], bool):
            parent[key] = parent[key] * 10.0 ** draw(st.integers(-40, 40))
        elif action == "number":
            parent[key] = draw(hostile_number)
        else:
            parent[key] = draw(hostile_value)
    return d
