"""The sampled loop and the twin with supports that differ in x and y.

References:
- the plant step: the real x/y equations of the full model (the independent computation
  of ``test_anisotropic_supports``) with the bearings' negative stiffness, a held x and y
  current, the static force and the rotating unbalance carried as states, stepped by one
  matrix exponential: the sampled plant's node displacements must follow it;
- the sampled loop: its eigenvalues tend to the continuous closed loop's as dt -> 0
  (the zero-order hold and Tustin's rule are first- and second-order accurate);
- the twin: the offline loop (the model's twin core and the controller's bank, stepped
  as the nodes step them) follows the sampled-loop transition matrix sample for sample.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la
from test_anisotropic_supports import real_xy_matrices, rig_with_a_seal

import amb_analysis as aa
from amb_analysis.sampled_loop import SampledLoop
from amb_analysis.simulate import simulate
from amb_model.amb_element import bearing_elements
from amb_model.loads import static_force, unbalance_force
from amb_model.machine import Machine
from amb_model.sampled import SampledPlant
from amb_model.twin import rigid_offset_state


def loaded_seal_rig() -> Machine:
    m = rig_with_a_seal()
    d = m.model_dump(exclude_unset=True)
    d["unbalance"] = [{"node": 3, "me": 5.0e-5, "phase": 0.4}]
    d["gravity"] = True
    return Machine.from_dict(d)


def exact_positions(A: np.ndarray, x: np.ndarray, dt: float, steps: int, n: int,
                    t: np.ndarray) -> np.ndarray:
    """``x`` stepped ``steps`` times by expm(A dt): the displacements u + j v of DOFs ``t``
    after each step, the state being [u', v', u, v, extra states] with ``n`` DOFs per
    direction."""
    E = la.expm(A * dt)
    out = []
    for _ in range(steps):
        x = E @ x
        out.append(x[2 * n + t] + 1j * x[3 * n + t])
    return np.array(out)


def test_the_sampled_plant_follows_the_real_xy_equations_with_held_current_and_loads():
    m = loaded_seal_rig()
    speed, dt, steps = 800.0, 2e-5, 40
    current = np.array([0.3 - 0.2j, -0.1 + 0.4j])  # held: x + j y per bearing [A]
    offset = 3e-5 - 2e-5j
    plant = SampledPlant(m, dt, speed)
    plant.x = rigid_offset_state(plant, offset)
    got = []
    for _ in range(steps):
        plant.step(current)
        got.append(plant.node_displacements())
    # the same in real coordinates: DOFs [u, v], state [w', w, cos, sin, 1]
    MM, CC, KK, model = real_xy_matrices(m, speed)
    n = model.n_dofs
    for e in bearing_elements(m, model):
        Ku = e.negative_stiffness(n).toarray()
        KK[:n, :n] += Ku
        KK[n:, n:] += Ku
    Minv = la.inv(MM)
    Fu = speed**2 * unbalance_force(m, model)
    Fs = static_force(m, model)
    f_current = np.zeros(2 * n)
    for e, i in zip(bearing_elements(m, model), current, strict=True):
        col = e.force_per_current(n)
        f_current[:n] += col * i.real
        f_current[n:] += col * i.imag
    n2 = 2 * n
    A = np.zeros((2 * n2 + 3, 2 * n2 + 3))
    A[:n2, :n2], A[:n2, n2:2 * n2] = -Minv @ CC, -Minv @ KK
    A[n2:2 * n2, :n2] = np.eye(n2)
    c, s, one = 2 * n2, 2 * n2 + 1, 2 * n2 + 2
    A[c, s], A[s, c] = -speed, speed  # cos' = -W sin, sin' = W cos
    # F e^{jWt} = (Fr c - Fi s) + j (Fi c + Fr s) on the u and v DOFs
    A[:n2, c] = Minv @ np.concatenate([Fu.real, Fu.imag])
    A[:n2, s] = Minv @ np.concatenate([-Fu.imag, Fu.real])
    A[:n2, one] = Minv @ (np.concatenate([Fs.real, Fs.imag]) + f_current)
    x = np.zeros(2 * n2 + 3)
    t = model.translation_dofs
    x[n2 + t], x[n2 + n + t] = offset.real, offset.imag
    x[c], x[one] = 1.0, 1.0
    ref = exact_positions(A, x, dt, steps, n, t)
    got = np.array(got)
    # measured 2e-8: the exponential of the unreduced real model (modes to 1e6 rad/s)
    assert np.max(np.abs(got - ref)) < 1e-7 * np.max(np.abs(ref))
    assert np.max(np.abs(ref - ref[0])) > 1e-3 * np.max(np.abs(ref))  # it moved


def test_the_sampled_loop_tends_to_the_continuous_loop_as_dt_goes_to_zero():
    m = rig_with_a_seal()
    s = aa.eigenvalues(m, 600.0)
    slow = s[(np.abs(s) < 3e3) & (s.imag > 1.0)]  # the rotor's and the loop's own modes

    def error(dt: float) -> float:
        d = SampledLoop(m, dt).eigenvalues(600.0)
        return max(np.min(np.abs(d - w)) / abs(w) for w in slow)

    e1, e2 = error(2e-5), error(5e-6)
    assert e2 < e1 / 3  # first order at least: dt / 4 gives a quarter of the error or less
    assert e2 < 5e-3  # measured 2.2e-3 (and 8.7e-3 at 2e-5 s)


def sampled_matrix_positions(m: Machine, dt: float, steps: int, offset: complex,
                             delay_steps: int = 0) -> np.ndarray:
    """Measured displacements per axis (A.x, A.y, B.x, ...) of samples 0..steps from the
    sampled loop's transition matrix alone, the rotor released at ``offset`` (rigid, at
    rest): the reference of the offline twin. The matrix is that of ``[state,
    conj(state)]`` when the machine differs in x and y (and ``[state, conj(state), r]``
    with laws on axes, ``r`` their real states); ``delay_steps`` samples of input delay."""
    loop = SampledLoop(m, dt, delay_steps=delay_steps)
    T = loop.matrix(0.0)
    nr = 0 if loop.axis_law is None else loop.axis_law.law.n_states
    doubled = loop.sensed.A_conj is not None or nr > 0
    n = (T.shape[0] - nr) // 2 if doubled else T.shape[0]
    plant = SampledPlant(m, dt)
    x0 = np.zeros(n, dtype=complex)
    x0[:plant.x.size] = rigid_offset_state(plant, offset)
    z = np.concatenate([x0, x0.conj(), np.zeros(nr)]) if doubled else x0
    gain = np.array([[a.gain for a in b.axis_sensors] for b in m.magnetic_bearings])
    Cv, Cvc = loop.sensed.C_voltage, loop.sensed.C_voltage_conj
    ref = []
    for _ in range(steps + 1):  # what the twin reports: metres at the sensor, per axis
        x = z[:Cv.shape[1]]
        v = Cv @ x + (0 if Cvc is None else Cvc @ x.conj())
        ref.append((np.column_stack([v.real, v.imag]) / gain).ravel())
        z = T @ z
    return np.array(ref)


def test_the_offline_twin_follows_the_sampled_loop_matrix_sample_for_sample():
    """The twin core and the controller bank (what the nodes run, linear law, answers in
    the same sample) against the doubled transition matrix of the sampled loop."""
    d = rig_with_a_seal().model_dump(exclude_unset=True)
    d["gravity"], d["unbalance"], d["static_loads"] = False, [], []  # T is homogeneous
    m = Machine.from_dict(d)
    dt, steps, offset = 2e-5, 300, 2e-5 - 1e-5j
    sim = simulate(m, dt, steps, initial_offset=offset)
    ref = sampled_matrix_positions(m, dt, steps, offset)
    assert sim.positions.shape == ref.shape
    assert np.max(np.abs(sim.positions - ref)) < 1e-9 * np.max(np.abs(ref))
