"""The design views against independent computations.

- Loop transfer: for a rigid rotor on two collocated AMBs (tests/validation/
  rigid_rotor_amb.md), the loop of bearing A broken at its amplifier input, B closed, is
  the product of SISO blocks ``L = ki Ga C Gs G_A`` with ``G_A`` the mechanical compliance
  at A of the rigid body carrying A's negative stiffness and B's closed-loop stiffness
  H(s) (D3): built here from 2x2 matrices, not from the project's closed loop. Also
  ``S = 1/(1 + L)`` against the closed form (D15). Tolerance 1e-6 relative (the machine
  keeps only its two rigid-body modes: round-off only).
- Margins: L(s) = 2 / (s (s + 1) (s + 2)) by hand. Phase crossover at w = sqrt(2) rad/s
  where |L| = 2 / 6, so the gain margin is 3. Gain crossover where w^2 = x with
  x (x + 1) (x + 4) = 4, i.e. (x + 2)(x^2 + 3x - 2) = 0, x = (sqrt(17) - 3) / 2; the phase
  margin is 90 deg - atan(w) - atan(w / 2) = 32.6131 deg. Tolerance 1e-6.
- Compliance: x_A / F_A of the same rigid rotor with both bearings closed,
  ``e_A^T Z(s)^-1 e_A``, Z the 2x2 dynamic stiffness (D3 for each bearing). 1e-6.
- Critical speed map: a uniform Euler-Bernoulli shaft (VALIDATION case 1 geometry,
  D 0.2 m, L 1 m, 20 elements) on two bearings at its ends. Very stiff (1e13 N/m): the
  pinned-pinned frequencies (n pi / L)^2 sqrt(EI / (rho A)) = 2564.99, 10259.96 rad/s
  (0.1 %). Very soft (1e3 N/m): a rigid body on two springs, cylindrical sqrt(2k/m) and
  conical sqrt(2 k a^2 / Jt) = sqrt(6 k / m) (Jt = m L^2/12, a = L/2, no shaft gyroscopics
  in Euler-Bernoulli) (0.1 %). Rayleigh beam, very stiff: the synchronous forward whirl of
  (rho A + rho I k^2) w^2 - 2 rho I k^2 Omega w - E I k^4 = 0 at Omega = w, that is
  w^2 = E I k^4 / (rho A - rho I k^2) (0.1 %): checks the sign of the gyroscopic term.
  The overlay K_eq(j w) against the closed form H(j w) (D3), 1e-10.
- Mode shapes at rest of the mechanical model equal the eigenvectors of eigh(K, M) of
  the assembled model (1e-8) and, for the pinned-pinned shaft, sin(n pi z / L) (1e-3);
  the closed-loop rigid rotor's two lowest shapes are a uniform translation and a tilt
  about the centre (1e-6); at a critical speed the shape's whirl equals the spin (1 %).
- Rotor geometry: the total mass equals r^T M r of the assembled model (rigid
  translation r), 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest
import rigid_rotor_closed_form as cf
import scipy.linalg as la
from test_rigid_rotor_amb import A_HALF, closed_form_params, machine_dict

import amb_analysis as aa
from amb_analysis.compliance import compliance
from amb_analysis.critical_speed_map import critical_speed_map
from amb_analysis.loop_transfer import loop_transfer, stability_margins
from amb_analysis.mode_shapes import critical_mode_shapes, mode_shapes, normalise
from amb_analysis.rotor_geometry import rotor_geometry
from amb_model.assembly import assemble
from amb_model.machine import Machine

FREQS = np.logspace(-0.5, 3.5, 400)


@pytest.fixture(scope="module")
def rigid():
    return Machine.from_dict(machine_dict(model="rigid_modes")), closed_form_params()


def _compliance_at_a(p: cf.RigidRotorAMB, s: np.ndarray, h_a, h_b) -> np.ndarray:
    """x_A / F_A of the rigid body (z_c, theta) with stiffness h_a at -a and h_b at +a."""
    e_a, e_b = np.array([1.0, -p.a]), np.array([1.0, p.a])
    out = []
    for x, ha, hb in zip(s, np.broadcast_to(h_a, s.shape), np.broadcast_to(h_b, s.shape),
                         strict=True):
        Z = np.diag([p.m * x**2, p.jt * x**2]).astype(complex)
        Z = Z + ha * np.outer(e_a, e_a) + hb * np.outer(e_b, e_b)
        out.append(e_a @ np.linalg.solve(Z, e_a))
    return np.array(out)


def test_loop_of_a_rigid_rotor_is_the_product_of_its_siso_blocks(rigid):
    m, p = rigid
    lt = loop_transfer(m, "A", FREQS)
    s = 2j * np.pi * FREQS
    cn, cd = cf.pid_num_den(p)
    C = np.polyval(cn, s) / np.polyval(cd, s)
    chain = p.ki * p.amp_gain / (p.amp_tau * s + 1) * p.sensor_gain / (p.sensor_tau * s + 1)
    G_A = _compliance_at_a(p, s, -p.ks, cf.bearing_stiffness(p, s))
    np.testing.assert_allclose(lt.C, C, rtol=1e-6)
    np.testing.assert_allclose(lt.P, chain * G_A, rtol=1e-6)
    np.testing.assert_allclose(lt.L, C * chain * G_A, rtol=1e-6)
    np.testing.assert_allclose(1 / (1 + lt.L), cf.sensitivity(p, 2 * np.pi * FREQS), rtol=1e-6)
    # the plant with A's negative stiffness has one unstable pole; Nyquist agrees
    assert lt.open_loop_unstable_poles == 1
    assert lt.closed_loop_stable
    assert lt.nyquist_encirclements == lt.open_loop_unstable_poles


def test_margins_of_a_hand_computed_loop():
    m = stability_margins(lambda s: 2.0 / (s * (s + 1) * (s + 2)), np.logspace(-3, 1, 300))
    w_pc = np.sqrt(2.0)
    w_gc = np.sqrt((np.sqrt(17.0) - 3.0) / 2.0)
    assert m.phase_crossings_hz == pytest.approx([w_pc / (2 * np.pi)], rel=1e-6)
    assert m.gain_margins == pytest.approx([3.0], rel=1e-6)
    assert m.gain_crossings_hz == pytest.approx([w_gc / (2 * np.pi)], rel=1e-6)
    pm = 90.0 - np.degrees(np.arctan(w_gc) + np.arctan(w_gc / 2))
    assert pm == pytest.approx(32.6131, abs=1e-4)
    assert m.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert m.upper_gain_margin == pytest.approx(3.0, rel=1e-6)
    assert m.lower_gain_margin == 0.0


def test_margins_of_the_rigid_rotor_loop_match_its_closed_form(rigid):
    m, p = rigid
    lt = loop_transfer(m, "A", FREQS)
    cn, cd = cf.pid_num_den(p)

    def L(s):
        chain = p.ki * p.amp_gain / (p.amp_tau * s + 1) * p.sensor_gain / (p.sensor_tau * s + 1)
        return np.polyval(cn, s) / np.polyval(cd, s) * chain * _compliance_at_a(
            p, np.atleast_1d(s), -p.ks, cf.bearing_stiffness(p, s))

    ref = stability_margins(L, FREQS)
    assert lt.margins.phase_margin_deg == pytest.approx(ref.phase_margin_deg, rel=1e-5)
    assert lt.margins.gain_margins == pytest.approx(ref.gain_margins, rel=1e-5)
    assert 0 < lt.margins.lower_gain_margin < 1 < lt.margins.upper_gain_margin


def test_compliance_of_a_rigid_rotor_matches_the_two_by_two_closed_form(rigid):
    m, p = rigid
    c = compliance(m, FREQS)
    s = 2j * np.pi * FREQS
    h = cf.bearing_stiffness(p, s)
    np.testing.assert_allclose(c.G[:, 0], _compliance_at_a(p, s, h, h), rtol=1e-6)
    # symmetric machine: B sees the same (mirror image)
    np.testing.assert_allclose(c.G[:, 1], c.G[:, 0], rtol=1e-6)
    np.testing.assert_allclose(c.dynamic_stiffness, 1 / c.G)
    peak = c.peaks()[0]
    assert peak["peak_compliance_m_per_n"] == pytest.approx(np.abs(c.G[:, 0]).max())


def _uniform_shaft(theory: str, n: int = 20) -> Machine:
    bearing = {"actuator": {"ki": 100.0, "ks": 1.0e5}, "sensor": {"gain": 1e4},
               "amplifier": {"gain": 1.0}, "controller": {"pid": {"kc": 1.0}}}
    return Machine.from_dict({
        "name": "uniform_shaft",
        "materials": {"steel": {"E": 211e9, "G": 81.2e9, "rho": 7810.0}},
        "rotor": {"beam_theory": theory,
                  "elements": [{"length": 1.0, "od": 0.2, "material": "steel", "n": n}]},
        "magnetic_bearings": [{"name": "A", "actuator_node": 0, "sensor_node": 0, **bearing},
                              {"name": "B", "actuator_node": n, "sensor_node": n, **bearing}],
        "model": {"guyan": False},
    })


def test_critical_speed_map_tends_to_pinned_pinned_and_rigid_body_limits():
    shaft = _uniform_shaft("euler_bernoulli")
    r = critical_speed_map(shaft, [1e3, 1e13], n_modes=2)
    E, rho, D, L = 211e9, 7810.0, 0.2, 1.0
    A, Ia = np.pi * D**2 / 4, np.pi * D**4 / 64
    pinned = [(n * np.pi / L) ** 2 * np.sqrt(E * Ia / (rho * A)) for n in (1, 2)]
    assert pinned == pytest.approx([2564.99, 10259.96], rel=1e-5)  # VALIDATION case 1
    assert r.critical_speeds[1] == pytest.approx(pinned, rel=1e-3)
    mass = rho * A * L
    assert r.critical_speeds[0] == pytest.approx([np.sqrt(2e3 / mass), np.sqrt(6e3 / mass)],
                                                 rel=1e-3)


def test_critical_speed_map_takes_gyroscopics_with_the_forward_sign():
    shaft = _uniform_shaft("rayleigh")
    r = critical_speed_map(shaft, [1e13], n_modes=1)
    E, rho, D = 211e9, 7810.0, 0.2
    A, Ia, k = np.pi * D**2 / 4, np.pi * D**4 / 64, np.pi
    forward = np.sqrt(E * Ia * k**4 / (rho * A - rho * Ia * k**2))
    assert r.critical_speeds[0, 0] == pytest.approx(forward, rel=1e-3)
    still = np.sqrt(E * Ia * k**4 / (rho * A + rho * Ia * k**2))  # 2533.92 at rest
    assert r.critical_speeds[0, 0] > still * 1.01  # the forward line stiffens


def test_map_overlay_is_each_bearings_closed_loop_stiffness(rigid):
    m, p = rigid
    r = critical_speed_map(m, np.logspace(4, 9, 11), overlay_speeds=np.logspace(1, 4, 50))
    np.testing.assert_allclose(r.K_eq[:, 0], cf.bearing_stiffness(p, 1j * r.overlay_speeds),
                               rtol=1e-10)
    # an intersection sits on the bearing's curve and on a map line
    for hit in r.intersections():
        w = hit["speed_rpm"] * np.pi / 30
        k_curve = cf.bearing_stiffness(p, 1j * w).real
        assert hit["stiffness_n_per_m"] == pytest.approx(k_curve, rel=2e-2)


def test_mode_shapes_at_rest_are_the_eigenvectors():
    shaft = _uniform_shaft("euler_bernoulli")
    ms = mode_shapes(shaft, closed_loop=False, n_shapes=3)
    model = assemble(shaft)
    w2, V = la.eigh(model.K.toarray(), model.M.toarray())
    # no supports: the two rigid-body modes come first (w ~ 0), then the free-free bends
    flexible = V[model.translation_dofs][:, 2:5].T
    np.testing.assert_allclose(ms.shapes, normalise(flexible), atol=1e-8)
    np.testing.assert_allclose((2 * np.pi * ms.frequencies_hz) ** 2, w2[2:5], rtol=1e-8)


def test_pinned_mode_shapes_are_sines():
    data = _uniform_shaft("euler_bernoulli").model_dump()
    data["supports"] = [{"node": 0, "k": 1e13}, {"node": 20, "k": 1e13}]
    shaft = Machine.from_dict(data)
    ms = mode_shapes(shaft, closed_loop=False, n_shapes=2)
    z = shaft.node_positions
    for n in (1, 2):
        ref = np.sin(n * np.pi * z / z[-1])
        ref = ref / ref[np.argmax(np.abs(ref))]
        np.testing.assert_allclose(ms.shapes[n - 1].real, ref, atol=1e-3)
        np.testing.assert_allclose(ms.shapes[n - 1].imag, 0.0, atol=1e-9)


def test_closed_loop_rigid_rotor_shapes_are_translation_and_tilt(rigid):
    m, _ = rigid
    ms = mode_shapes(m, n_shapes=2)
    z = m.node_positions - A_HALF
    np.testing.assert_allclose(ms.shapes[0], np.ones(3), atol=1e-6)  # cylindrical
    np.testing.assert_allclose(ms.shapes[1], z / z[np.argmax(np.abs(z))], atol=1e-6)  # conical


def test_critical_speed_shapes_whirl_at_the_spin_speed():
    rig = Machine.from_yaml(aa.__file__.rsplit("/ros2_ws/", 1)[0]
                            + "/config/machines/rig_two_bearing.yaml")
    speeds = np.linspace(0, 20000, 41) * np.pi / 30
    ms = critical_mode_shapes(rig, speeds)
    # one shape per critical speed: the lightly damped crossings (zeta < 0.2, API 684)
    assert ms.shapes.shape[0] == len(aa.campbell(rig, speeds).critical_speeds) >= 1
    np.testing.assert_allclose(ms.eigenvalues.imag, ms.speeds, rtol=1e-2)
    assert np.allclose(np.abs(ms.shapes).max(axis=1), 1.0)


@pytest.mark.parametrize("name", ["rig_two_bearing", "five_axis_motor"])
def test_rotor_mass_is_the_rigid_translation_mass_of_the_model(name):
    root = aa.__file__.rsplit("/ros2_ws/", 1)[0]
    m = Machine.from_yaml(f"{root}/config/machines/{name}.yaml")
    g = rotor_geometry(m)
    model = assemble(m)
    r = np.zeros(model.n_dofs)
    r[model.translation_dofs] = 1.0
    assert g.total_mass == pytest.approx(r @ (model.M @ r), rel=1e-12)
    assert g.length == pytest.approx(m.node_positions[-1])
    assert g.sections.shape == (m.rotor.n_elements, 4)
