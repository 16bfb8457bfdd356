"""The plant as the twin steps it: exact ZOH, rotating unbalance phasor, sensor lag."""

import numpy as np
import pytest
import scipy.linalg as la

import amb_analysis as aa
from amb_controller.laws import first_order_lag
from amb_model.machine import Machine
from amb_model.sampled import SampledPlant, sensed_plant, zoh
from amb_model.sensor import sensor_lag


def rotor_on_springs(**extra) -> Machine:
    return Machine.from_dict({
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
        "rotor": {"elements": [{"length": 0.4, "od": 0.03, "material": "steel", "n": 4}],
                  "masses": [{"node": 2, "m": 3.0, "jp": 0.004, "jt": 0.003}]},
        "supports": [{"node": 0, "k": 2.0e5, "c": 60.0}, {"node": 4, "k": 2.0e5, "c": 60.0}],
        "unbalance": [{"node": 2, "me": 1.0e-5, "phase": 0.3}],
        "model": {"n_modes": 6},
        **extra,
    })


@pytest.mark.parametrize("tau", [0.0, 3.0e-5])
def test_sensor_lag_is_realised_as_the_controller_realises_it(tau):
    ours = sensor_lag(1.0e4, tau)
    theirs = first_order_lag(1.0e4, tau).to_state_space()
    for a, b in zip(ours, (theirs.A, theirs.B, theirs.C, theirs.D), strict=True):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=1e-15)


def test_zoh_equals_the_integral_of_the_matrix_exponential():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(4, 4)) - 3 * np.eye(4) + 1j * rng.normal(size=(4, 4))
    B = rng.normal(size=(4, 2))
    dt = 1e-3
    Ad, Bd = zoh(A, B, dt)
    np.testing.assert_allclose(Ad, la.expm(A * dt), rtol=1e-12)
    # Bd = A^-1 (e^{A dt} - I) B for invertible A
    np.testing.assert_allclose(Bd, la.solve(A, (Ad - np.eye(4)) @ B), rtol=1e-10, atol=1e-14)


def test_unbalance_orbit_after_transients_is_the_steady_state_response():
    m = rotor_on_springs()
    speed, dt = 400.0, 2.0e-4
    plant = SampledPlant(m, dt, speed)
    n = int(3.0 / dt)  # decay rates ~10 1/s: 3 s leaves e^-30 of the transient
    for _ in range(n):
        plant.step(np.zeros(0))
    Z = aa.unbalance_response(m, [speed], [2]).displacement[0, 0]
    expected = Z * np.exp(1j * speed * n * dt)
    assert plant.node_displacements()[2] == pytest.approx(expected, rel=1e-9)


def test_step_matches_continuous_solution_under_a_held_static_force():
    m = rotor_on_springs(static_loads=[{"node": 2, "fy": -30.0}], unbalance=[])
    plant = SampledPlant(m, 1.0e-3)
    sensed = sensed_plant(m)
    for _ in range(50):
        plant.step(np.zeros(0))
    # x(t) = int_0^t e^{A (t - tau)} b dtau for a constant force: one ZOH step of length t
    _, Bt = zoh(sensed.A(0.0), (sensed.B_force @ plant.f_static)[:, None], 50 * 1.0e-3)
    np.testing.assert_allclose(plant.x, Bt[:, 0], rtol=1e-9, atol=1e-18)
