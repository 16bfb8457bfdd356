"""Non-rotating stator nodes in the AMB element, and the documented machine file."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

import amb_analysis as aa
from amb_model.machine import Machine

ROOT = Path(__file__).resolve().parents[2]


def rig(stator: dict | None) -> Machine:
    bearing = {"actuator": {"ki": 80.0, "ks": 3.2e5}, "sensor": {"gain": 1e4, "tau": 3e-5},
               "amplifier": {"gain": 1.0, "tau": 1.5e-4},
               "controller": {"pid": {"kc": 1.0, "ti": 0.05, "td": 1e-3, "tau_d": 1e-4}}}
    bearings = []
    for j, (name, node) in enumerate((("A", 0), ("B", 4))):
        b = {"name": name, "actuator_node": node, "sensor_node": node, **bearing}
        if stator is not None:
            b |= {"stator_actuator_node": j, "stator_sensor_node": j}
        bearings.append(b)
    d = {"materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
         "rotor": {"elements": [{"length": 0.3, "od": 0.04, "material": "steel", "n": 4}],
                   "masses": [{"node": 2, "m": 5.0, "jp": 0.01, "jt": 0.02}]},
         "magnetic_bearings": bearings, "model": {"guyan": True}}
    if stator is not None:
        d["stator"] = stator
    return Machine.from_dict(d)


def low(s: np.ndarray) -> np.ndarray:
    s = s[(np.abs(s) < 3000.0) & (np.abs(s.imag) > 1.0)]
    return s[np.lexsort((s.real, s.imag))]


def test_a_heavy_stiff_stator_behaves_like_the_rigid_one():
    rigid = low(aa.eigenvalues(rig(None), 0.0))
    heavy = {"nodes": [{"m": 1.0e6, "k": 1.0e14}, {"m": 1.0e6, "k": 1.0e14}]}
    assert low(aa.eigenvalues(rig(heavy), 0.0)) == pytest.approx(rigid, rel=1e-6)


def test_a_compliant_stator_moves_the_rigid_body_modes():
    rigid = low(aa.eigenvalues(rig(None), 0.0))
    soft = {"nodes": [{"m": 20.0, "k": 2.0e6}, {"m": 20.0, "k": 2.0e6}]}
    moved = low(aa.eigenvalues(rig(soft), 0.0))
    assert moved.size > rigid.size  # the stator's own modes appear
    assert np.min(np.abs(moved[:, None] - rigid[None, :]), axis=0).max() > 1.0


def test_a_floating_stator_conserves_momentum_a_rigid_body_pair_at_zero():
    # stator masses on no springs: rotor and stator pushed apart by the bearings only,
    # so the total system floats freely: two zero eigenvalues per free complex DOF set
    free = rig({"nodes": [{"m": 20.0}, {"m": 20.0}], "links": [{"nodes": [0, 1], "k": 1e9}]})
    s = aa.eigenvalues(free, 0.0)
    assert np.sum(np.abs(s) < 1e-3) >= 2  # translation of the whole machine


def test_the_documented_machine_file_loads_and_closes_its_loop():
    text = (ROOT / "docs" / "machine_file.md").read_text()
    block = re.search(r"```yaml\n(.*?)```", text, re.S).group(1)
    m = Machine.from_dict(yaml.safe_load(block))
    assert m.stator is not None and m.magnetic_bearings[0].stator_actuator_node == 0
    assert aa.eigenvalues(m, 0.0).size > 0
