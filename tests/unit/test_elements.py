"""Shaft element and assembly invariants: symmetry, definiteness, rigid-body content, shear
limit, Cowper's coefficient, gyroscopic sign, Guyan exactness, modal truncation.

Element DOFs (u1, phi1, u2, phi2); assembled DOFs: rotor node i -> translation 2i, slope
2i+1 (amb_model.assembly).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as la
import scipy.sparse.linalg as spla

import amb_analysis as aa
from amb_model import beam
from amb_model.assembly import assemble
from amb_model.guyan import guyan_transformation, project
from amb_model.machine import Machine
from amb_model.plant import reduce

THEORIES = ["euler_bernoulli", "rayleigh", "timoshenko"]
STEEL = {"E": 2.11e11, "nu": 0.3, "rho": 7810.0}
ALU = {"E": 70e9, "G": 26.9e9, "rho": 2700.0}  # nu from E and G: 0.3011
E, G, NU, RHO = 2.11e11, 2.11e11 / 2.6, 0.3, 7810.0

# element cases: (length, od, id), steel Phi = 0.55, 10, 0.01 and 166
ELEMENTS = [(0.1, 0.05, 0.0), (0.05, 0.08, 0.04), (0.3, 0.02, 0.0), (0.02, 0.1, 0.09)]


def element(theory: str, length: float, od: float, id: float, g: float = G) -> beam.BeamMatrices:
    return beam.beam_element(length, od, id, E, g, NU, RHO, theory)


def rotor_dict(theory: str = "timoshenko", supports: bool = False) -> dict:
    """A stepped, partly hollow two-material rotor with three disks."""
    d = {
        "materials": {"steel": STEEL, "alu": ALU},
        "rotor": {
            "beam_theory": theory,
            "elements": [
                {"length": 0.06, "od": 0.04, "material": "steel"},
                {"length": 0.20, "od": 0.06, "id": 0.02, "material": "steel", "n": 4},
                {"length": 0.12, "od": 0.05, "material": "alu", "n": 3},
                {"length": 0.05, "od": 0.03, "id": 0.01, "material": "steel", "n": 2},
            ],
            "masses": [
                {"node": 1, "m": 2.3, "jp": 0.010, "jt": 0.006},
                {"node": 5, "m": 4.1, "jp": 0.030, "jt": 0.017},
                {"node": 10, "m": 0.7, "jp": 0.002, "jt": 0.0012},
            ],
        },
    }
    if supports:
        d["supports"] = [{"node": 1, "k": 2e7}, {"node": 8, "k": 3e7}]
    return d


def sections(machine: Machine):
    """(z_centre, length, rho, area, I) per element [m, m, kg/m^3, m^2, m^4]."""
    z = machine.node_positions
    out = []
    i = 0
    for sec in machine.rotor.elements:
        mat = machine.materials[sec.material]
        area = np.pi * (sec.od**2 - sec.id**2) / 4
        inertia = np.pi * (sec.od**4 - sec.id**4) / 64
        for _ in range(sec.n):
            out.append(((z[i] + z[i + 1]) / 2, z[i + 1] - z[i], mat.rho, area, inertia))
            i += 1
    return out


def rigid_vectors(machine: Machine, about: float) -> tuple[np.ndarray, np.ndarray]:
    """Rigid translation r (u = 1, phi = 0) and rigid tilt about z = ``about``."""
    n = machine.n_nodes
    z = machine.node_positions
    r_t = np.zeros(2 * n)
    r_t[0::2] = 1.0
    r_r = np.zeros(2 * n)
    r_r[0::2] = z - about
    r_r[1::2] = 1.0
    return r_t, r_r


# --------------------------------------------------------------------------- the element


@pytest.mark.parametrize("theory", THEORIES)
@pytest.mark.parametrize("geometry", ELEMENTS)
def test_element_matrices_are_symmetric(theory, geometry):
    e = element(theory, *geometry)
    for X in (e.M, e.G, e.K):
        assert X == pytest.approx(X.T, rel=1e-14, abs=1e-14 * np.max(np.abs(X)))


@pytest.mark.parametrize("theory", THEORIES)
@pytest.mark.parametrize("geometry", ELEMENTS)
def test_free_element_stiffness_has_exactly_the_two_rigid_body_zero_eigenvalues(theory, geometry):
    e = element(theory, *geometry)
    lam = np.linalg.eigvalsh(e.K)
    scale = np.max(lam)
    assert np.all(lam > -1e-12 * scale)  # positive semi-definite
    assert np.sum(np.abs(lam) < 1e-10 * scale) == 2
    L = geometry[0]
    for rigid in ([1.0, 0.0, 1.0, 0.0], [-L / 2, 1.0, L / 2, 1.0]):  # translation, tilt
        assert np.abs(e.K @ rigid).max() < 1e-10 * scale


@pytest.mark.parametrize("theory", THEORIES)
@pytest.mark.parametrize("geometry", ELEMENTS)
def test_element_mass_is_positive_definite(theory, geometry):
    assert np.min(np.linalg.eigvalsh(element(theory, *geometry).M)) > 0


def test_euler_bernoulli_element_has_no_gyroscopic_matrix_and_rayleigh_twice_its_rotary_inertia():
    L, od, id = ELEMENTS[1]
    assert not np.any(element("euler_bernoulli", L, od, id).G)
    sec = beam.Section.annulus(od, id)
    ray = element("rayleigh", L, od, id)
    assert ray.G == pytest.approx(2 * beam.rotary_mass(RHO, sec.inertia, L), rel=1e-14)


def test_timoshenko_element_tends_to_euler_bernoulli_plus_rotary_inertia_as_phi_vanishes():
    L, od, id = 0.05, 0.08, 0.0  # Phi = 5.6 with steel's G
    ray = element("rayleigh", L, od, id)
    gaps = []
    for factor in (1e2, 1e4, 1e6):  # stiffer in shear: Phi = 12 E I / (kappa G A L^2) -> 0
        g = G * factor
        phi = beam.shear_parameter(E, g, NU, beam.Section.annulus(od, id), L)
        tim = element("timoshenko", L, od, id, g=g)
        gap = max(np.abs(tim.K - ray.K).max() / np.abs(ray.K).max(),
                  np.abs(tim.M - ray.M).max() / np.abs(ray.M).max(),
                  np.abs(tim.G - ray.G).max() / np.abs(ray.G).max())
        gaps.append((phi, gap))
    for phi, gap in gaps:
        assert gap < 10 * phi  # the difference is first order in Phi
    assert gaps[-1][1] < 1e-4
    assert gaps[0][1] / gaps[1][1] == pytest.approx(100, rel=0.1)  # linear in Phi


def test_cowper_shear_coefficient_of_a_solid_section_is_6_1_plus_nu_over_7_plus_6_nu():
    for nu in (0.0, 0.2993, 0.3, 0.45):
        # Cowper (1966), solid circle
        assert beam.shear_coefficient(nu) == pytest.approx(6 * (1 + nu) / (7 + 6 * nu), rel=1e-14)


def test_cowper_shear_coefficient_of_hollow_sections():
    # m = ID/OD = 0.5, nu = 0.3, by hand: 6 (1.3) (1.25)^2 / (8.8 (1.25)^2 + 23.6 (0.25))
    assert beam.shear_coefficient(0.3, 0.5) == pytest.approx(12.1875 / 19.65, rel=1e-12)
    # thin-walled tube limit m -> 1: Cowper's 2 (1 + nu) / (4 + 3 nu)
    assert beam.shear_coefficient(0.3, 1.0) == pytest.approx(2.6 / 4.9, rel=1e-12)
    # and the hollow kappa is the one that enters Phi
    sec = beam.Section.annulus(0.08, 0.04)
    phi = beam.shear_parameter(E, G, NU, sec, 0.05)
    kappa = beam.shear_coefficient(NU, 0.5)
    assert phi == pytest.approx(12 * E * sec.inertia / (kappa * G * sec.area * 0.05**2), rel=1e-14)


def test_hollow_section_area_and_second_moment():
    sec = beam.Section.annulus(0.06, 0.02)
    assert sec.area == pytest.approx(np.pi * (0.06**2 - 0.02**2) / 4, rel=1e-14)
    assert sec.inertia == pytest.approx(np.pi * (0.06**4 - 0.02**4) / 64, rel=1e-14)
    assert sec.ratio == pytest.approx(1 / 3)


# --------------------------------------------------------------------------- the assembly


@pytest.mark.parametrize("theory", THEORIES)
def test_rigid_translation_carries_the_whole_rotor_mass(theory):
    machine = Machine.from_dict(rotor_dict(theory))
    M = assemble(machine).M.toarray()
    r_t, _ = rigid_vectors(machine, 0.0)
    shaft = sum(rho * area * length for _, length, rho, area, _ in sections(machine))
    disks = sum(d.m for d in machine.rotor.masses)
    assert r_t @ M @ r_t == pytest.approx(shaft + disks, rel=1e-12)  # rho A L sum + disks


@pytest.mark.parametrize("theory", THEORIES)
def test_rigid_tilt_about_the_centre_of_mass_carries_the_transverse_inertia(theory):
    machine = Machine.from_dict(rotor_dict(theory))
    M = assemble(machine).M.toarray()
    secs = sections(machine)
    z = machine.node_positions
    masses = [(zc, rho * area * length) for zc, length, rho, area, _ in secs]
    masses += [(z[d.node], d.m) for d in machine.rotor.masses]
    total = sum(m for _, m in masses)
    z_cm = sum(zc * m for zc, m in masses) / total
    r_t, r_r = rigid_vectors(machine, z_cm)
    rotary = 0.0 if theory == "euler_bernoulli" else 1.0  # section's own rho I L
    jt = sum(rho * area * length * (length**2 / 12 + (zc - z_cm) ** 2)
             + rotary * rho * inertia * length for zc, length, rho, area, inertia in secs)
    jt += sum(d.m * (z[d.node] - z_cm) ** 2 + d.jt for d in machine.rotor.masses)
    assert r_r @ M @ r_r == pytest.approx(jt, rel=1e-12)
    assert abs(r_t @ M @ r_r) < 1e-12 * total  # first moment about the centre of mass


@pytest.mark.parametrize("theory", ["rayleigh", "timoshenko"])
def test_gyroscopic_matrix_carries_the_polar_inertia_of_shaft_and_disks(theory):
    machine = Machine.from_dict(rotor_dict(theory))
    Gm = assemble(machine).G.toarray()
    _, r_r = rigid_vectors(machine, 0.123)  # any axis: G acts on the slopes only
    ip = sum(rho * 2 * inertia * length for _, length, rho, _, inertia in sections(machine))
    # Ip = rho pi (od^4 - id^4) / 32 L, computed again from the schema to avoid 2 I circularity
    ip_direct = sum(
        machine.materials[s.material].rho * np.pi * (s.od**4 - s.id**4) / 32 * s.length
        for s in machine.rotor.elements)
    assert ip == pytest.approx(ip_direct, rel=1e-12)
    jp = sum(d.jp for d in machine.rotor.masses)
    assert r_r @ Gm @ r_r == pytest.approx(ip_direct + jp, rel=1e-12)


@pytest.mark.parametrize("theory", THEORIES)
def test_a_free_rotor_has_exactly_two_rigid_body_modes(theory):
    model = assemble(Machine.from_dict(rotor_dict(theory)))
    omega2 = la.eigh(model.K.toarray(), model.M.toarray(), eigvals_only=True)
    # complex coordinates: translation and tilt, each once
    assert np.sum(np.abs(omega2) < 1e-8 * omega2[2]) == 2
    assert omega2[2] > 1e4  # the first flexible mode is well clear of zero


def test_per_element_material_enters_each_elements_matrices():
    machine = Machine.from_dict(rotor_dict("timoshenko"))
    K = assemble(machine).K.toarray()
    alu = machine.materials["alu"]
    assert alu.poisson_ratio == pytest.approx(70 / (2 * 26.9) - 1, rel=1e-14)
    e = beam.beam_element(0.04, 0.05, 0.0, alu.youngs_modulus, alu.shear_modulus,
                          alu.poisson_ratio, alu.rho, "timoshenko")
    # the aluminium section is elements 5, 6, 7; the node 6 - node 7 coupling block (DOFs
    # 12, 13 against 14, 15) belongs to element 6 alone
    dofs = np.arange(12, 16)
    block = K[np.ix_(dofs, dofs)]
    assert block[0:2, 2:4] == pytest.approx(e.K[0:2, 2:4], rel=1e-12)
    steel = machine.materials["steel"]
    e_steel = beam.beam_element(0.04, 0.05, 0.0, steel.youngs_modulus, steel.shear_modulus,
                                steel.poisson_ratio, steel.rho, "timoshenko")
    assert not np.allclose(block[0:2, 2:4], e_steel.K[0:2, 2:4], rtol=0.1)


# --------------------------------------------------------------------------- physics


def test_forward_whirl_of_an_overhung_disk_stiffens_with_speed_and_backward_softens():
    # stiff shaft on two springs with a heavy disk overhung at the free end: the conical
    # modes carry Jp; forward (Im s > 0) lines rise with speed, backward lines fall
    machine = Machine.from_dict({
        "materials": {"steel": STEEL},
        "rotor": {"beam_theory": "rayleigh",
                  "elements": [{"length": 0.4, "od": 0.05, "material": "steel", "n": 4}],
                  "masses": [{"node": 4, "m": 5.0, "jp": 0.05, "jt": 0.03}]},
        "supports": [{"node": 0, "k": 1e7}, {"node": 2, "k": 1e7}],
        "model": {"guyan": False},
    })
    rest = aa.eigenvalues(machine, 0.0, closed_loop=False)
    spin = aa.eigenvalues(machine, 1500.0, closed_loop=False)
    f0, f1 = np.sort(rest.imag[rest.imag > 0])[:2], np.sort(spin.imag[spin.imag > 0])[:2]
    b0, b1 = np.sort(-rest.imag[rest.imag < 0])[:2], np.sort(-spin.imag[spin.imag < 0])[:2]
    assert np.all(f1 > f0 * 1.01)
    assert np.all(b1 < b0 * 0.99)


def test_guyan_condensation_reproduces_the_static_deflection_exactly():
    # static condensation is exact for loads on the masters (the translations)
    model = assemble(Machine.from_dict(rotor_dict("timoshenko", supports=True)))
    rng = np.random.default_rng(1)
    F = np.zeros(model.n_dofs, dtype=complex)
    F[model.translation_dofs] = rng.normal(size=model.n_rotor_nodes) + 1j * rng.normal(
        size=model.n_rotor_nodes)
    q_full = spla.spsolve(model.K.tocsc(), F)
    T = guyan_transformation(model.K, model.master_dofs)
    q_red = T @ np.linalg.solve(project(T, model.K), T.T @ F)
    assert np.linalg.norm(q_red - q_full) < 1e-10 * np.linalg.norm(q_full)


def test_modal_truncation_error_on_the_free_free_beam_falls_as_modes_are_added():
    machine = Machine.from_dict({
        "materials": {"steel": STEEL},
        "rotor": {"beam_theory": "euler_bernoulli",
                  "elements": [{"length": 1.5, "od": 0.05, "material": "steel", "n": 16}]},
    })
    model = assemble(machine)
    K, M = model.K.toarray(), model.M.toarray()
    omega = 300.0  # rad/s, below the first flexible mode (646 rad/s)
    F = np.zeros(model.n_dofs)
    F[0] = 1.0  # unit force at the free end
    exact = np.linalg.solve(K - omega**2 * M, F)[0]
    errors = []
    for n in (3, 4, 6, 10, 18, 34):
        psi = reduce(model, guyan=False, n_modes=n).Psi
        km, mm = psi.T @ K @ psi, psi.T @ M @ psi
        approx = (psi @ np.linalg.solve(km - omega**2 * mm, psi.T @ F))[0]
        errors.append(abs(approx / exact - 1))
    assert np.all(np.diff(errors) < 0)
    assert errors[0] > 1e-2
    assert errors[-1] < 1e-10  # all 34 modes: the full model
