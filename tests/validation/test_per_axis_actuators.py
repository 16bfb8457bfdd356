"""Actuators given per axis (a gravity-loaded bearing: another bias current in y).

With ``ki`` and ``ks`` of each axis, the force ``[fx, fy] = -[ki_x i_x, ki_y i_y] +
[ks_x x, ks_y y]`` is, in complex coordinates, ``-(ki_plus i + ki_minus conj(i)) +
ks_plus q + ks_minus conj(q)`` with ``plus = (x + y)/2`` and ``minus = (x - y)/2``: the
model of ``[q, conj(q)]``, as for supports that differ in x and y.

Reference: the closed loop written in real x/y coordinates from the same pieces, each axis
with its own ki and ks (``test_anisotropic_supports.real_xy_closed_loop``), for the
spectrum, the unbalance ellipses, the static deflection under gravity, the sensitivity of
each axis and the root locus; the exponential of the real x/y plant for the sampled plant;
the sampled-loop matrix for the offline twin; and an actuator given per axis with the same
numbers twice, which must be the isotropic model bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as la
from test_anisotropic_sampled import exact_positions, sampled_matrix_positions
from test_anisotropic_supports import (
    matched,
    real_xy_closed_loop,
    real_xy_matrices,
    real_xy_orbits,
    sensitivities_match_the_real_loop,
)

import amb_analysis as aa
from amb_analysis.simulate import simulate
from amb_model.amb_element import bearing_elements
from amb_model.loads import static_force
from amb_model.machine import Machine, MachineError
from amb_model.sampled import SampledPlant
from amb_model.twin import Twin, rigid_offset_state

RIG = Path(__file__).resolve().parents[2] / "config" / "machines" / "rig_two_bearing.yaml"
RPM = np.pi / 30


def biased_rig(i0_y: float = 3.0, full: bool = True, **changes) -> Machine:
    """The rig with both actuators biased harder in y (2.5 A in x, ``i0_y`` in y); with
    ``full`` its full model (no reduction: the real x/y reference is unreduced)."""
    rig = Machine.from_yaml(RIG)
    d = (rig.with_model(guyan=False, n_modes=None) if full else rig).model_dump(
        exclude_unset=True)
    for b in d["magnetic_bearings"]:
        a = b["actuator"]
        b["actuator"] = {"x": a, "y": {**a, "i0": i0_y}}
    d.update(changes)
    return Machine.from_dict(d)


def test_an_actuator_given_per_axis_with_the_same_numbers_is_the_isotropic_model():
    """Bit for bit: the plant's matrices, the spectrum, the sampled step and the offline
    twin with the nonlinear law."""
    from amb_model.plant import modal_plant

    iso = Machine.from_yaml(RIG)
    same = biased_rig(i0_y=2.5, full=False)
    assert all(b.actuator_isotropic for b in same.magnetic_bearings)
    p, q = modal_plant(same), modal_plant(iso)
    assert p.A_conj is None and p.B_current_conj is None
    for k in ("A0", "A1", "B_current", "C_sensor"):
        assert np.array_equal(getattr(p, k), getattr(q, k)), k
    for speed in (0.0, 1500.0):
        assert np.array_equal(aa.eigenvalues(same, speed), aa.eigenvalues(iso, speed))
    assert np.array_equal(SampledPlant(same, 2e-5, 800.0)._F, SampledPlant(iso, 2e-5, 800.0)._F)
    runs = [simulate(m, 2e-5, 300, initial_offset=5e-5 - 3e-5j, actuator_law="nonlinear")
            for m in (same, iso)]
    assert np.array_equal(runs[0].positions, runs[1].positions)
    assert np.array_equal(runs[0].currents, runs[1].currents)


@pytest.mark.parametrize("speed_rpm", [0.0, 9000.0])
def test_the_closed_loop_with_biased_actuators_matches_the_real_xy_loop(speed_rpm):
    m = biased_rig()
    speed = speed_rpm * RPM
    got = aa.eigenvalues(m, speed)
    ref = la.eigvals(real_xy_closed_loop(m, speed)[0])
    assert got.size == ref.size
    err = np.abs(got - matched(got, ref)) / np.maximum(np.abs(ref), 1.0)
    assert err.max() < 1e-8  # measured ~1e-12
    # the y axis is stiffer: the rigid-body pairs split (not the isotropic spectrum)
    iso = aa.eigenvalues(biased_rig(i0_y=2.5), speed)  # isotropic: each mode once
    assert got.size == 2 * iso.size
    low = got[np.abs(got) < 2 * np.pi * 300]  # the rigid-body modes split in x and y
    assert np.min(np.abs(low[:, None] - iso[None, :]), axis=1).max() > 1.0


def test_unbalance_orbits_with_biased_actuators_are_the_real_xy_ellipses():
    m = biased_rig()
    speeds = np.array([400.0, 1200.0, 2000.0])
    nodes = list(range(m.n_nodes))
    r = aa.unbalance_response(m, speeds, nodes)
    assert r.elliptical
    for i, w in enumerate(speeds):
        zp, zm, _ = real_xy_orbits(real_xy_closed_loop(m, w), m, w)
        scale = np.max(np.abs(zp))
        assert np.max(np.abs(r.forward[i] - zp)) < 1e-8 * scale
        assert np.max(np.abs(r.backward[i] - zm)) < 1e-8 * scale
        assert np.max(np.abs(r.backward[i])) > 1e-3 * scale  # ellipses, not circles


def test_the_static_sag_with_biased_actuators_matches_the_real_xy_loop():
    """Gravity: the integrators bring both sensors back to zero whatever the actuators
    (the sag is the isotropic rig's), so each bearing carries the same force, held by
    another y current."""
    m = biased_rig()
    got = aa.static_response(m)
    A, Bf, Cq, model = real_xy_closed_loop(m, 0.0)
    F = static_force(m, model)
    q = Cq @ la.solve(-A, Bf @ np.concatenate([F.real, F.imag]))
    n, t = model.n_dofs, model.translation_dofs
    z = q[:n][t] + 1j * q[n:][t]
    assert np.max(np.abs(got.displacement - z)) < 1e-8 * np.max(np.abs(z))
    iso = aa.static_response(biased_rig(i0_y=2.5))
    assert np.max(np.abs(got.displacement - iso.displacement)) < 1e-9 * np.max(np.abs(z))
    # the same bearing force -ki i + ks x at the actuator, from other ki_y and ks_y
    for j, b in enumerate(m.magnetic_bearings):
        (ki, ks), (ki_y, ks_y) = b.axis_coefficients
        assert ki_y > 1.1 * ki
        x_a = got.displacement[b.actuator_node].imag
        f_iso = -ki * iso.current[j].imag + ks * x_a
        f = -ki_y * got.current[j].imag + ks_y * x_a
        assert f == pytest.approx(f_iso, rel=1e-9)
        assert abs(got.current[j].imag - iso.current[j].imag) > 1e-3 * abs(iso.current[j])


@pytest.mark.parametrize("speed_rpm", [0.0, 9000.0])
def test_the_sensitivity_of_each_axis_with_biased_actuators_matches_the_real_xy_loop(speed_rpm):
    m = biased_rig()
    speed = speed_rpm * RPM
    f = np.array([5.0, 60.0, 200.0, 900.0, 1350.0])
    A = real_xy_closed_loop(m, speed)[0]
    mags = sensitivities_match_the_real_loop(m, A, f, speed)
    assert np.max(np.abs(mags[0] - mags[1])) > 1e-3  # x and y differ


def test_the_root_locus_with_biased_actuators_is_the_real_xy_loop_at_each_gain():
    """The gain scales the currents, so ki_minus conj(i) carries it too."""
    m = biased_rig()
    gains = np.array([0.6, 1.0, 1.5])
    r = aa.root_locus(m, 3000 * RPM, gains)
    for i, g in enumerate(gains):
        d = m.model_dump(exclude_unset=True)
        for b in d["magnetic_bearings"]:
            b["controller"]["pid"]["kc"] *= g
        s = la.eigvals(real_xy_closed_loop(Machine.from_dict(d), 3000 * RPM)[0])
        want = s[s.imag > 1.0]
        got = r.eigenvalues[i][r.eigenvalues[i].imag > 1.0]
        assert got.size == want.size
        assert np.max(np.abs(got - matched(got, want)) / np.maximum(np.abs(want), 1.0)) < 1e-8


def test_the_sampled_plant_with_biased_actuators_follows_the_real_xy_equations():
    """A held x and y current through each axis's own ki, ks of each axis, gravity."""
    m = biased_rig()
    dt, steps = 2e-5, 40
    current = np.array([0.3 - 0.2j, -0.1 + 0.4j])
    offset = 3e-5 - 2e-5j
    plant = SampledPlant(m, dt, 0.0)
    plant.x = rigid_offset_state(plant, offset)
    got = []
    for _ in range(steps):
        plant.step(current)
        got.append(plant.node_displacements())
    MM, CC, KK, model = real_xy_matrices(m, 0.0)
    n = model.n_dofs
    elements = bearing_elements(m, model)
    f = np.zeros(2 * n)
    for e, i in zip(elements, current, strict=True):
        KK[:n, :n] += e.negative_stiffness(n, e.ks_axes[0]).toarray()
        KK[n:, n:] += e.negative_stiffness(n, e.ks_axes[1]).toarray()
        f[:n] += e.force_per_current(n, e.ki_axes[0]) * i.real
        f[n:] += e.force_per_current(n, e.ki_axes[1]) * i.imag
    Fs = static_force(m, model)
    f += np.concatenate([Fs.real, Fs.imag])
    n2 = 2 * n
    Minv = la.inv(MM)
    A = np.zeros((2 * n2 + 1, 2 * n2 + 1))
    A[:n2, :n2], A[:n2, n2:2 * n2] = -Minv @ CC, -Minv @ KK
    A[n2:2 * n2, :n2] = np.eye(n2)
    A[:n2, -1] = Minv @ f
    x = np.zeros(2 * n2 + 1)
    t = model.translation_dofs
    x[n2 + t], x[n2 + n + t] = offset.real, offset.imag
    x[-1] = 1.0
    ref = exact_positions(A, x, dt, steps, n, t)
    got = np.array(got)
    assert np.max(np.abs(got - ref)) < 1e-7 * np.max(np.abs(ref))  # the unreduced model
    assert np.max(np.abs(ref - ref[0])) > 1e-3 * np.max(np.abs(ref))


def test_the_offline_twin_with_biased_actuators_follows_the_sampled_loop_matrix():
    m = biased_rig(full=False, gravity=False, unbalance=[])
    dt, steps, offset = 2e-5, 300, 2e-5 - 1e-5j
    sim = simulate(m, dt, steps, initial_offset=offset)
    ref = sampled_matrix_positions(m, dt, steps, offset)
    assert np.max(np.abs(sim.positions - ref)) < 1e-9 * np.max(np.abs(ref))
    assert aa.discrete_eigenvalues(m, 0.0, dt).real.max() < 0


def test_the_nonlinear_law_per_axis_uses_each_axis_bias():
    """Eq. 6 per axis: at a small offset and zero current the nonlinear law is the
    linearised one of that axis, ks_x x and ks_y y (to second order in x / c)."""
    m = biased_rig(full=False)
    twin = Twin(m, 2e-5, actuator_law="nonlinear")
    off = 2e-7 + 3e-7j
    twin.plant.x = rigid_offset_state(twin.plant, off)
    twin._outputs()
    corr = twin._nonlinear_input(np.zeros(2, dtype=complex)).view(np.float64).copy()
    # i_eff = (ks x - F_nl) / ki: each axis's linear law holds to O((x/c)^2), so i_eff ~ 0
    # against the current ks x / ki that one axis's ks would stand for (the x axis's ks on
    # the y axis would leave (ks_y - ks_x) y / ki_y, 40 % of it)
    gap = twin._gap.view(np.float64)
    scale = np.max(np.abs(twin._ks_axis * gap / twin._ki_axis))
    assert np.max(np.abs(corr)) < 1e-3 * scale
    ks = twin._ks_axis.reshape(-1, 2)
    assert ks[0, 1] > 1.3 * ks[0, 0]  # y biased harder: a stiffer negative stiffness


def test_an_analysis_that_cannot_take_biased_actuators_says_so():
    with pytest.raises(MachineError, match=r"magnetic_bearings\[0\].actuator.*critical speed"):
        aa.critical_speed_map(biased_rig(full=False), [1e5, 1e6, 1e7])


def test_the_twin_clips_each_axis_at_its_own_current_limit():
    d = biased_rig(full=False).model_dump(exclude_unset=True)
    for b in d["magnetic_bearings"]:
        b["actuator"]["x"]["max_current"], b["actuator"]["y"]["max_current"] = 1.0, 2.5
    twin = Twin(Machine.from_dict(d), 2e-5)
    twin.step(np.array([5.0, 5.0, -5.0, -5.0]))  # A.x, A.y, B.x, B.y
    held = twin.plant._current  # the currents held this sample
    assert np.array_equal(held, [1.0 + 2.5j, -1.0 - 2.5j])


def test_the_auxiliary_bearing_force_goes_through_each_axis_ki():
    """In contact, the twin turns the contact force into the current that gives it, axis
    by axis: -ki_x i_x = f_x, -ki_y i_y = f_y (not one ki for both)."""
    m = biased_rig(full=False)
    twin = Twin(m, 2e-5)
    twin.plant.x = rigid_offset_state(twin.plant, 2.6e-4 + 0.6e-4j)  # past the clearance
    twin._outputs()
    assert twin.watch.in_contact
    z = twin._gap.copy()
    f = twin._contact_force(z, np.abs(z))
    twin.step(np.zeros(4))
    held = twin.plant._current
    ki = np.array([b.axis_coefficients[:, 0] for b in m.magnetic_bearings])  # (bearing, axis)
    want = -(f.real / ki[:, 0]) - 1j * (f.imag / ki[:, 1])
    assert held == pytest.approx(want, rel=1e-12)
    assert abs(f[0].imag) > 0 and abs(f[0].real) > 0
