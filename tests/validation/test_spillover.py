"""Non-collocation and spillover (paper: 'the collocation problem').

A 0.6 m shaft on two AMBs whose actuators sit at nodes 2 and 10. The first free-free
bending mode has its nodes between nodes 3 and 4 and between 8 and 9. With the sensor
at the actuator the PID damps that mode; moving the sensor across the mode's node flips
the sign of the measured modal displacement, the feedback on that mode turns positive
and the derivative action pumps energy in: the mode goes unstable while the rigid-body
modes stay stable. The monotone trend is the effect, not a tuning accident.
"""

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Machine
from amb_model.plant import modal_plant


def machine(sensor_a: int, sensor_b: int) -> Machine:
    bearing = {
        "actuator": {"K": 2.5e-6, "i0": 2.0, "c": 5.0e-4},
        "sensor": {"gain": 1.0e4, "tau": 3.0e-5},
        "amplifier": {"gain": 1.0, "tau": 1.5e-4},
        "controller": {"pid": {"kc": 1.0, "ti": 0.05, "td": 1.0e-3, "tau_d": 1.0e-4}},
    }
    return Machine.from_dict({
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
        "rotor": {"elements": [{"length": 0.6, "od": 0.04, "material": "steel", "n": 12}],
                  "masses": [{"node": 6, "m": 4.0, "jp": 0.01, "jt": 0.008}]},
        "magnetic_bearings": [
            {"name": "A", "actuator_node": 2, "sensor_node": sensor_a, **bearing},
            {"name": "B", "actuator_node": 10, "sensor_node": sensor_b, **bearing},
        ],
        "model": {"guyan": True, "n_modes": 8},
    })


def first_bending(m: Machine) -> complex:
    """Closed-loop forward eigenvalue nearest the first free-free bending frequency."""
    omega_b = modal_plant(m, bearings=False).reduction.basis.frequencies[2]
    s = aa.eigenvalues(m, 0.0)
    s = s[s.imag > 0]
    return s[np.argmin(np.abs(s.imag - omega_b))]


def test_sensor_across_the_mode_node_sees_the_bending_mode_with_opposite_sign():
    p = modal_plant(machine(2, 10), bearings=False)
    shape = p.reduction.Psi[p.model.translation_dofs][:, 2]  # first bending mode
    assert np.sign(shape[2]) != np.sign(shape[5])  # actuator node 2 vs sensor node 5
    assert np.sign(shape[2]) == np.sign(shape[3])


def test_moving_the_sensor_across_the_node_destabilises_the_first_bending_mode():
    decay = [-first_bending(machine(a, 12 - a)).real for a in (2, 3, 4, 5)]
    # collocated: well damped; across the node (sensor at 4, 5): negative decay (unstable)
    assert decay[0] > 40.0
    assert decay[2] < -5.0 and decay[3] < -20.0
    assert np.all(np.diff(decay) < 0)


@pytest.mark.parametrize("sensor", [2, 3, 4])
def test_rigid_body_modes_stay_stable_while_the_bending_mode_is_lost(sensor):
    # (with the sensors at nodes 5 and 7 the conical mode is lost too: they barely see tilt)
    s = aa.eigenvalues(machine(sensor, 12 - sensor), 0.0)
    low = s[np.abs(s.imag) < 1000.0]
    low = low[np.abs(low) < 1000.0]
    assert low.size >= 4
    assert np.all(low.real < 0)
