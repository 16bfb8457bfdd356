"""Modal convergence helper: n and more retained modes side by side."""

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Machine


@pytest.fixture(scope="module")
def flexible_amb_rotor() -> Machine:
    bearing = {"actuator": {"ki": 80.0, "ks": 3.2e5}, "sensor": {"gain": 1e4, "tau": 3e-5},
               "amplifier": {"gain": 1.0, "tau": 1.5e-4},
               "controller": {"pid": {"kc": 1.0, "ti": 0.05, "td": 1e-3, "tau_d": 1e-4}}}
    return Machine.from_dict({
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
        "rotor": {"elements": [{"length": 0.6, "od": 0.04, "material": "steel", "n": 12}],
                  "masses": [{"node": 6, "m": 4.0, "jp": 0.01, "jt": 0.008}]},
        "magnetic_bearings": [{"name": "A", "actuator_node": 2, "sensor_node": 2, **bearing},
                              {"name": "B", "actuator_node": 10, "sensor_node": 10, **bearing}],
    })


def test_more_modes_change_the_low_eigenvalues_less_and_less(flexible_amb_rotor):
    conv = aa.modal_convergence(flexible_amb_rotor, [4, 6, 8, None], speed=1000.0,
                                max_frequency=3000.0)
    change = conv.max_relative_change
    assert change[-1] == 0.0  # the reference against itself
    assert change[0] > change[1] > change[2] > 0
    assert change[2] < 3e-3  # 8 modes: the modes below 3000 rad/s within 0.3 % (0.20 % seen)
    assert conv.n_modes[-1] == 13  # None resolved to every Guyan DOF
    assert [r["n_modes"] for r in conv.table()] == [4, 6, 8, 13]
    assert np.all(np.abs(conv.reference.imag) < 3000.0)
