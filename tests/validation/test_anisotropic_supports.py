"""Supports that differ in x and y, or cross-couple them (Friswell et al., Dynamics of
Rotating Machines, Examples 5.9.2 and 5.9.4, on the two-disk rotor of Example 5.9.1).

A support force ``[fx, fy] = -K [x, y]`` is, in complex coordinates ``q = x + j y``,
``-(K_plus q + K_minus conj(q))``; any ``K_minus`` couples ``q`` to ``conj(q)``, so the model
becomes that of ``[q, conj(q)]`` and ``aa.eigenvalues`` gives the real system's spectrum
(conjugate pairs, each mode once in the upper half plane).

References:
- the book's natural frequencies of Examples 5.9.2 (kxx = 1 MN/m, kyy = 0.8 MN/m) and
  5.9.4 (direct 1 MN/m, kxy = 0.5 MN/m), at 0 and 4000 rev/min; for 5.9.4, |s| (the
  cross-coupling is not conservative, so the roots leave the imaginary axis);
- where the book gives no numbers (strong anisotropy, damping, rotating damping, speed),
  an independent computation: the real x/y equations written directly from the beam and
  disk matrices, ``M u'' + C u' + Omega G v' + K u + Omega C_r v = f_x`` and
  ``M v'' + C v' - Omega G u' + K v - Omega C_r u = f_y`` (``u = [x, phi_y]``,
  ``v = [y, -phi_x]``), with the 2 x 2 support matrices added at the translations as
  written in the file, solved as one real first-order system.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg as la
from test_two_disk_rotor import RPM, two_disk_rotor

import amb_analysis as aa
from amb_model.assembly import assemble
from amb_model.machine import Machine, MachineError
from amb_model.plant import modal_plant

TOL = 1e-3  # the book's rounding (0.1 %), as for Example 5.9.1
# Friswell Examples 5.9.2 and 5.9.4 [rad/s]
ANISOTROPIC_AT_REST = np.array([82.65, 86.66, 254.52, 274.31, 679.49, 716.79])
ANISOTROPIC_AT_4000 = np.array([82.33, 86.86, 239.64, 287.25, 583.49, 806.89])
CROSS_COUPLED_AT_REST = np.array([86.66, 86.66, 274.31, 274.31, 716.79, 716.79])
CROSS_COUPLED_AT_4000 = np.array([84.20, 89.03, 246.44, 301.09, 594.82, 834.04])


def rotor(*supports: dict, **model) -> Machine:
    d = two_disk_rotor(**model).model_dump(exclude_unset=True)
    d["supports"] = [{"node": n, **s} for n, s in zip((0, 6), supports, strict=True)]
    return Machine.from_dict(d)


def upper(s: np.ndarray, count: int = 6) -> np.ndarray:
    """The lowest ``count`` roots with Im s > 0, by |s| (each mode of the real system once)."""
    s = s[s.imag > 1e-6]
    return s[np.argsort(np.abs(s))][:count]


def real_xy_matrices(machine: Machine, speed: float):
    """The independent computation: mass, damping and stiffness of the real x/y equations
    of the full model (no reduction, no magnetic bearings), DOFs ``[u, v]``, the
    supports' 2 x 2 matrices added as written."""
    bare = Machine.from_dict({**machine.model_dump(exclude_unset=True), "supports": []})
    m = assemble(bare)
    M, C, G, K, Cr = (X.toarray() for X in (m.M, m.C, m.G, m.K, m.Cr))
    n = M.shape[0]
    Z = np.zeros((n, n))
    MM = np.block([[M, Z], [Z, M]])
    CC = np.block([[C, speed * G], [-speed * G, C]])
    KK = np.block([[K, speed * Cr], [-speed * Cr, K]])
    for s in machine.supports:
        i = 2 * s.node  # translation DOF of the node in u (x) and in v (y)
        for (a, b), kv, cv in zip(((0, 0), (0, 1), (1, 0), (1, 1)), s.stiffness.ravel(),
                                  s.damping.ravel(), strict=True):
            KK[i + a * n, i + b * n] += kv
            CC[i + a * n, i + b * n] += cv
    return MM, CC, KK, m


def real_xy_spectrum(machine: Machine, speed: float) -> np.ndarray:
    """Eigenvalues of the real x/y equations (:func:`real_xy_matrices`)."""
    MM, CC, KK, _ = real_xy_matrices(machine, speed)
    n2 = MM.shape[0]
    A = np.block([[-la.solve(MM, CC), -la.solve(MM, KK)],
                  [np.eye(n2), np.zeros((n2, n2))]])
    return la.eigvals(A)


def real_xy_closed_loop_spectrum(machine: Machine, speed: float) -> np.ndarray:
    """Eigenvalues of :func:`real_xy_closed_loop`."""
    return la.eigvals(real_xy_closed_loop(machine, speed)[0])


INJECTIONS: list[tuple[np.ndarray, np.ndarray]] = []  # per bearing and axis, last loop built


def real_xy_closed_loop(machine: Machine, speed: float):
    """The closed loop written in real x/y coordinates from the same pieces: every
    bearing's negative stiffness in both directions (ks of each axis), its x current
    driving the x forces with ki of x and its y current the y forces with ki of y, and
    one real SISO chain (the axis's own sensor, law and amplifier) per axis. Returns
    ``(A, force_input, displacement_output, model)``: the state matrix, the map from nodal forces
    ``[f_u, f_v]`` to the state derivative, and the map from the state to the DOFs
    ``[u, v]``."""
    from amb_controller.laws import controller_tf, first_order_lag
    from amb_model.amb_element import bearing_elements

    MM, CC, KK, model = real_xy_matrices(machine, speed)
    n = model.n_dofs
    elements = bearing_elements(machine, model)
    INJECTIONS.clear()
    for e in elements:  # each axis with its own ks (an actuator may differ in x and y)
        KK[:n, :n] += e.negative_stiffness(n, e.ks_axes[0]).toarray()
        KK[n:, n:] += e.negative_stiffness(n, e.ks_axes[1]).toarray()
    chains = []  # (sensor row over [u, v], force column over [u, v], SISO blocks)
    for e, b in zip(elements, machine.magnetic_bearings, strict=True):
        for axis in (0, 1):  # each axis with its own law (a per-axis controller)
            c = b.axis_controllers[axis]
            amp, sen = b.axis_amplifiers[axis], b.axis_sensors[axis]
            loop = (first_order_lag(sen.gain, sen.tau).to_state_space(),
                    controller_tf(c.pid.model_dump() if c.pid else None,
                                  c.tf.model_dump() if c.tf else None).to_state_space(),
                    first_order_lag(amp.gain, amp.tau).to_state_space())
            row, col = np.zeros(2 * n), np.zeros(2 * n)
            row[axis * n:(axis + 1) * n] = e.sensor_row(n)
            col[axis * n:(axis + 1) * n] = e.force_per_current(n, e.ki_axes[axis])
            chains.append((row, col, loop))
    n2 = 2 * n
    sizes = [sum(block.n_states for block in c[2]) for c in chains]
    N = 2 * n2 + sum(sizes)
    A = np.zeros((N, N))
    Minv = la.inv(MM)
    A[:n2, :n2], A[:n2, n2:2 * n2] = -Minv @ CC, -Minv @ KK
    A[n2:2 * n2, :n2] = np.eye(n2)
    r = 2 * n2
    for (row, col, loop), k in zip(chains, sizes, strict=True):
        sen, law, amp = loop
        ks, kc = sen.n_states, law.n_states
        js, jc, ja = slice(r, r + ks), slice(r + ks, r + ks + kc), slice(r + ks + kc, r + k)
        y = np.zeros(N)
        y[n2:2 * n2] = row  # measured displacement
        vt = sen.D[0, 0] * y
        vt[js] += sen.C[0]
        vc = law.D[0, 0] * vt
        vc[jc] += law.C[0]
        i = amp.D[0, 0] * vc
        i[ja] += amp.C[0]
        A[js] += np.outer(sen.B[:, 0], y)
        A[js, js] += sen.A
        A[jc] += np.outer(law.B[:, 0], vt)
        A[jc, jc] += law.A
        A[ja] += np.outer(amp.B[:, 0], vc)
        A[ja, ja] += amp.A
        A[:n2] += np.outer(Minv @ col, i)
        inject = np.zeros(N)  # a signal added at this axis's amplifier input
        inject[ja] = amp.B[:, 0]
        inject[:n2] += Minv @ col * amp.D[0, 0]
        INJECTIONS.append((vc, inject))
        r += k
    force_input = np.zeros((N, n2))
    force_input[:n2] = Minv
    displacement_output = np.zeros((n2, N))
    displacement_output[:, n2:2 * n2] = np.eye(n2)
    return A, force_input, displacement_output, model


def real_xy_orbits(loop, machine: Machine, w: float):
    """The unbalance response at ``w`` [rad/s] of a real x/y closed loop ``loop`` =
    (A, Bf, Cq, model) forced by f_x = Re(F e^{jwt}), f_y = Im(F e^{jwt}): ``Z+`` =
    (X + j Y)/2 and ``Z-`` = (conj X + j conj Y)/2 at every rotor node, and the state."""
    from amb_model.loads import unbalance_force

    A, Bf, Cq, model = loop
    F = w**2 * unbalance_force(machine, model)  # complex, per DOF
    with warnings.catch_warnings():  # the unbalanced real matrix: rcond ~1e-18
        warnings.simplefilter("ignore", la.LinAlgWarning)
        X = la.solve(1j * w * np.eye(A.shape[0]) - A, Bf @ np.concatenate([F, -1j * F]))
    q = Cq @ X
    n, t = model.n_dofs, model.translation_dofs
    Xu, Yv = q[:n][t], q[n:][t]
    return (Xu + 1j * Yv) / 2, (Xu.conj() + 1j * Yv.conj()) / 2, X


def matched(got: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``ref`` reordered to pair each of ``got`` with its nearest (both full spectra)."""
    out = np.empty_like(got)
    pool = list(ref)
    for i, g in enumerate(got):
        j = int(np.argmin([abs(g - r) for r in pool]))
        out[i] = pool.pop(j)
    return out


# --- the book ------------------------------------------------------------------------------

def test_anisotropic_bearings_give_the_books_frequencies_at_rest_and_at_4000_rpm():
    m = rotor({"kxx": 1.0e6, "kyy": 0.8e6}, {"kxx": 1.0e6, "kyy": 0.8e6})
    assert upper(aa.eigenvalues(m, 0.0, closed_loop=False)).imag == pytest.approx(
        ANISOTROPIC_AT_REST, rel=TOL)
    assert upper(aa.eigenvalues(m, 4000 * RPM, closed_loop=False)).imag == pytest.approx(
        ANISOTROPIC_AT_4000, rel=TOL)


def test_cross_coupled_bearings_give_the_books_frequencies_at_rest_and_at_4000_rpm():
    m = rotor({"kxx": 1.0e6, "kyy": 1.0e6, "kxy": 0.5e6},
              {"kxx": 1.0e6, "kyy": 1.0e6, "kxy": 0.5e6})
    rest = upper(aa.eigenvalues(m, 0.0, closed_loop=False))
    # K = [[k, kxy], [0, k]] is defective: each pair is a double root, split by round-off
    # to about sqrt(eps) (the book lists each twice)
    assert np.abs(rest) == pytest.approx(CROSS_COUPLED_AT_REST, rel=TOL)
    fast = upper(aa.eigenvalues(m, 4000 * RPM, closed_loop=False))
    assert np.abs(fast) == pytest.approx(CROSS_COUPLED_AT_4000, rel=TOL)
    assert np.any(fast.real > 0)  # the cross-coupling destabilises one whirl direction


# --- the independent computation ---------------------------------------------------------

# The supports' conj(q) terms differ in phase from one support to the other (a common
# phase is only a rotation of the x/y frame and leaves the spectrum as it is).
CASES = {
    "strongly anisotropic": ({"kxx": 1.0e6, "kyy": 0.2e6}, {"kxx": 2.0e6, "kyy": 0.1e6}),
    "cross-coupled both ways": ({"kxx": 1.0e6, "kyy": 0.8e6, "kxy": 0.3e6, "kyx": -0.1e6},
                                {"kxx": 1.0e6, "kyy": 1.2e6, "kxy": 0.25e6, "kyx": 0.15e6}),
    "damped, anisotropic damping": (
        {"kxx": 1.0e6, "kyy": 0.8e6, "cxx": 3.0e3, "cyy": 1.0e3, "cxy": 200.0},
        {"kxx": 1.0e6, "kyy": 0.8e6, "cxx": 2.0e3, "cyy": 2.0e3, "cyx": -500.0}),
    "isotropic direct, skew cross-coupling": (
        {"kxx": 1.0e6, "kyy": 1.0e6, "kxy": 0.2e6, "kyx": -0.2e6},
        {"k": 1.0e6, "c": 500.0}),
}


@pytest.mark.parametrize("speed_rpm", [0.0, 2500.0, 4000.0])
@pytest.mark.parametrize("case", list(CASES))
def test_the_q_and_conj_q_model_matches_the_real_xy_equations(case, speed_rpm):
    m = rotor(*CASES[case])
    speed = speed_rpm * RPM
    got = aa.eigenvalues(m, speed, closed_loop=False)
    ref = real_xy_spectrum(m, speed)
    if case.startswith("isotropic"):  # stays a complex-coordinate model: s, and conj(s)
        assert modal_plant(m, bearings=False).A_conj is None
        got = np.concatenate([got, got.conj()])
    assert got.size == ref.size
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(got - matched(got, ref))) < 1e-9 * scale


def test_rotating_damping_with_anisotropic_supports_matches_the_real_xy_equations():
    d = rotor(*CASES["strongly anisotropic"]).model_dump(exclude_unset=True)
    d["rotor"]["rotating_damping"] = 2e-4
    m = Machine.from_dict(d)
    got = aa.eigenvalues(m, 4000 * RPM, closed_loop=False)
    ref = real_xy_spectrum(m, 4000 * RPM)
    assert np.max(np.abs(got - matched(got, ref))) < 1e-9 * np.max(np.abs(ref))


# --- the isotropic limit -------------------------------------------------------------------

def test_equal_axis_terms_are_the_isotropic_model_bit_for_bit():
    iso = rotor({"k": 1.0e6, "c": 300.0}, {"k": 1.0e6})
    axis = rotor({"kxx": 1.0e6, "kyy": 1.0e6, "cxx": 300.0, "cyy": 300.0},
                 {"kxx": 1.0e6, "kyy": 1.0e6})
    a, b = modal_plant(iso, bearings=False), modal_plant(axis, bearings=False)
    assert b.A_conj is None
    assert np.array_equal(a.A0, b.A0) and np.array_equal(a.A1, b.A1)


@pytest.mark.parametrize("speed_rpm", [0.0, 4000.0])
def test_a_vanishing_anisotropy_gives_the_isotropic_spectrum_and_its_mirror(speed_rpm):
    """kyy = kxx (1 - 1e-12) takes the q and conj(q) path; its spectrum is the complex
    model's and the conjugate of it, to round-off."""
    speed = speed_rpm * RPM
    iso = rotor({"k": 1.0e6}, {"k": 1.0e6}, guyan=True, n_modes=8)
    near = rotor({"kxx": 1.0e6, "kyy": 1.0e6 * (1 - 1e-12)}, {"k": 1.0e6}, guyan=True,
                 n_modes=8)
    assert modal_plant(near, bearings=False, anisotropic=True).A_conj is not None
    s_iso = aa.eigenvalues(iso, speed, closed_loop=False)
    ref = np.concatenate([s_iso, s_iso.conj()])
    got = aa.eigenvalues(near, speed, closed_loop=False)
    assert got.size == ref.size
    assert np.max(np.abs(got - matched(got, ref))) < 1e-6 * np.max(np.abs(ref))


def test_the_reduced_model_keeps_the_books_values_within_its_tolerance():
    m = rotor({"kxx": 1.0e6, "kyy": 0.8e6}, {"kxx": 1.0e6, "kyy": 0.8e6}, n_modes=10)
    assert upper(aa.eigenvalues(m, 4000 * RPM, closed_loop=False)).imag == pytest.approx(
        ANISOTROPIC_AT_4000, rel=TOL)


# --- what does not take it yet -------------------------------------------------------------

def test_an_analysis_that_cannot_take_anisotropy_yet_says_so_naming_the_supports():
    m = rig_with_a_seal()
    with pytest.raises(MachineError,
                       match=r"^supports\[0\]: supports or actuators that differ in x and y"):
        aa.mode_shapes(m, 0.0)
    with pytest.raises(MachineError, match=r"the design views and studies do not yet"):
        aa.compliance(m, np.linspace(1.0, 100.0, 5))


@pytest.mark.parametrize("closed", [False, True], ids=["mechanical", "closed loop"])
def test_the_modal_convergence_of_an_anisotropic_machine_compares_real_spectra(closed):
    """The reference run is the real spectrum of the unreduced machine; in closed loop more
    modes get closer to it (the free-free mechanical model's near-zero rigid-body roots
    make its relative change no measure of convergence)."""
    m = rig_with_a_seal()
    speed = 3000 * RPM
    conv = aa.modal_convergence(m, [4, 8, None], speed=speed, closed_loop=closed)
    full = aa.eigenvalues(m.with_model(n_modes=None), speed, closed_loop=closed)
    ref = conv.reference
    assert ref.size > 4 and np.all(np.min(np.abs(full[:, None] - ref[None, :]), axis=0) == 0)
    # both members of each conjugate pair: the real system's spectrum
    assert np.min(np.abs(ref[:, None] - ref.conj()[None, :]), axis=1).max() < 1e-6 * abs(ref).max()
    change = conv.max_relative_change
    assert change[-1] == 0
    if closed:  # measured 1.8e-2 with 4 modes, 3.7e-3 with 8
        assert change[0] > change[1] > 0, change


def test_the_complex_split_of_a_support_matrix_is_the_force_it_stands_for():
    """The spectrum cannot tell K_minus from conj(K_minus) (a mirror image and a
    transpose of the same machine), so the split itself is checked on forces:
    ``m_plus q + m_minus conj(q) = (m [x, y])_x + j (m [x, y])_y`` for any x, y."""
    from amb_model.assembly import complex_split

    rng = np.random.default_rng(7)
    for _ in range(20):
        m = rng.normal(size=(2, 2)) * 1e6
        xy = rng.normal(size=2)
        plus, minus = complex_split(m)
        q = complex(xy[0], xy[1])
        f = m @ xy
        assert plus * q + minus * q.conjugate() == pytest.approx(complex(f[0], f[1]),
                                                                 rel=1e-12)


def rig_with_a_seal() -> Machine:
    """The test rig on its two AMBs, full model, with a cross-coupled, anisotropic seal at
    mid-span (the kind of support that destabilises forward whirl)."""
    from pathlib import Path

    rig = Machine.from_yaml(Path(__file__).resolve().parents[2]
                            / "config/machines/rig_two_bearing.yaml")
    d = rig.with_model(guyan=False, n_modes=None).model_dump(exclude_unset=True)
    d["supports"] = [{"node": rig.n_nodes // 2, "kxx": 2.0e5, "kyy": 5.0e4, "kxy": 3.0e4,
                      "kyx": -8.0e4, "cxx": 40.0, "cyy": 10.0}]
    return Machine.from_dict(d)


@pytest.mark.parametrize("speed_rpm", [0.0, 12000.0])
def test_the_closed_loop_with_an_anisotropic_seal_matches_the_real_xy_loop(speed_rpm):
    m = rig_with_a_seal()
    speed = speed_rpm * RPM
    got = aa.eigenvalues(m, speed)
    ref = real_xy_closed_loop_spectrum(m, speed)
    assert got.size == ref.size
    err = np.abs(got - matched(got, ref)) / np.maximum(np.abs(ref), 1.0)
    assert np.max(err) < 1e-8, np.max(err)  # measured 2.9e-9 at most (near-double roots)


def seal_rig_with_unbalance(gravity: bool = False) -> Machine:
    m = rig_with_a_seal()
    d = m.model_dump(exclude_unset=True)
    d["unbalance"] = [{"node": m.n_nodes // 2 - 2, "me": 2.0e-5, "phase": 0.7}]
    d["gravity"] = gravity
    return Machine.from_dict(d)


def test_unbalance_orbits_are_ellipses_that_match_the_real_xy_loop():
    """Z+ and Z- against the real x/y loop forced by f_x = Re(F e^{jwt}),
    f_y = Im(F e^{jwt}): Z+ = (X + j Y)/2, Z- = (conj X + j conj Y)/2."""
    m = seal_rig_with_unbalance()
    speeds = np.array([300.0, 900.0, 1500.0, 2500.0])
    nodes = list(range(m.n_nodes))
    r = aa.unbalance_response(m, speeds, nodes)
    assert r.elliptical
    for i, w in enumerate(speeds):
        zp, zm, _ = real_xy_orbits(real_xy_closed_loop(m, w), m, w)
        scale = np.max(np.abs(zp))
        assert np.max(np.abs(r.forward[i] - zp)) < 1e-8 * scale
        assert np.max(np.abs(r.backward[i] - zm)) < 1e-8 * scale
        assert np.max(np.abs(r.backward[i])) > 1e-3 * scale  # the orbits really are ellipses
    assert r.major_semi_axis == pytest.approx(np.abs(r.forward) + np.abs(r.backward))
    assert np.all(r.minor_semi_axis <= r.major_semi_axis)
    assert np.array_equal(r.amplitude, r.major_semi_axis)


def test_an_isotropic_unbalance_response_has_circular_orbits_bit_for_bit():
    from pathlib import Path

    rig = Machine.from_yaml(Path(__file__).resolve().parents[2]
                            / "config/machines/rig_two_bearing.yaml")
    r = aa.unbalance_response(rig, np.array([500.0, 1500.0]), [0, 3])
    assert not r.elliptical and not np.any(r.backward)
    assert np.array_equal(r.amplitude, np.abs(r.displacement))
    assert np.array_equal(r.minor_semi_axis, r.major_semi_axis)


def test_the_static_deflection_with_an_anisotropic_seal_matches_the_real_xy_loop():
    m = seal_rig_with_unbalance(gravity=True)
    got = aa.static_response(m)
    A, Bf, Cq, model = real_xy_closed_loop(m, 0.0)
    from amb_model.loads import static_force

    F = static_force(m, model)
    q = Cq @ la.solve(-A, Bf @ np.concatenate([F.real, F.imag]))
    n = model.n_dofs
    z = q[:n][model.translation_dofs] + 1j * q[n:][model.translation_dofs]
    assert np.max(np.abs(got.displacement - z)) < 1e-8 * np.max(np.abs(z))
    assert np.max(np.abs(z.real)) > 1e-3 * np.max(np.abs(z))  # the seal's kyx pushes in x


# --- Campbell ------------------------------------------------------------------------------

def test_campbell_of_anisotropic_bearings_follows_the_book_with_the_orbit_direction():
    """Example 5.9.2 swept to 4000 rev/min: every whirl is Im s > 0; at 4000 rev/min the
    lower line of each pair whirls backward and the upper forward (the book's Campbell
    diagram), and the six lowest lines end at the book's frequencies."""
    m = rotor({"kxx": 1.0e6, "kyy": 0.8e6}, {"kxx": 1.0e6, "kyy": 0.8e6})
    c = aa.campbell(m, np.linspace(0.0, 4000 * RPM, 41))
    assert c.backward_share is not None
    assert np.all(c.whirl[:, [j for j, k in enumerate(c.kind) if not k.startswith("real")]]
                  > 0)
    end = c.eigenvalues[-1]
    lowest = np.argsort(end.imag)[:6]
    assert end[lowest].imag == pytest.approx(ANISOTROPIC_AT_4000, rel=TOL)
    kinds = [c.kind_at(40, int(j)).split()[0] for j in lowest]
    assert kinds == ["backward", "forward"] * 3
    # each line is one tracked mode: the same frequencies as the spectrum at every speed
    for i in (10, 25):
        ref = upper(aa.eigenvalues(m, c.speeds[i], closed_loop=False), 6).imag
        assert np.sort(c.whirl[i])[:6] == pytest.approx(ref, rel=1e-9)


def test_both_lines_of_a_split_pair_are_critical_speeds_as_the_unbalance_response_shows():
    """Anisotropic bearings split the lowest pair (Example 5.9.2): its lines meet 1x near
    82.5 rad/s (the backward-whirling one) and 86.7 rad/s (forward). The orbits are
    ellipses, so the unbalance excites both: the undamped response grows without bound at
    each, and both are critical speeds."""
    m = rotor({"kxx": 1.0e6, "kyy": 0.8e6}, {"kxx": 1.0e6, "kyy": 0.8e6})
    c = aa.campbell(m, np.linspace(0.0, 1200 * RPM, 61))
    crit = np.sort(c.critical_speeds)
    low = crit[crit < 100.0]
    assert low.size == 2
    assert low == pytest.approx([82.5, 86.7], abs=0.3)
    kinds = {r["speed"]: c.kind_at(int(np.argmin(np.abs(c.speeds - r["speed"]))), r["mode"])
             for r in c.crossings() if r["speed"] < 100.0}
    assert sorted(k.split()[0] for k in kinds.values()) == ["backward", "forward"]
    d = m.model_dump(exclude_unset=True)
    d["unbalance"] = [{"node": 4, "me": 1.0e-4}]
    heavy = Machine.from_dict(d)
    near = aa.unbalance_response(heavy, np.concatenate([low - 0.02, low + 0.02]), [4])
    away = aa.unbalance_response(heavy, np.array([70.0]), [4])
    assert np.min(near.major_semi_axis) > 50 * away.major_semi_axis[0, 0]


def test_a_vanishing_anisotropy_gives_the_isotropic_campbell():
    """kyy = kxx (1 - 1e-9): the same lines as the complex model, with backward whirl read
    from the orbit instead of the sign of Im s."""
    speeds = np.linspace(0.0, 4000 * RPM, 21)
    iso = aa.campbell(rotor({"k": 1.0e6}, {"k": 1.0e6}, guyan=True, n_modes=8), speeds)
    near = aa.campbell(rotor({"kxx": 1.0e6, "kyy": 1.0e6 * (1 - 1e-9)}, {"k": 1.0e6},
                             guyan=True, n_modes=8), speeds)
    assert near.eigenvalues.shape == iso.eigenvalues.shape
    for i in (5, 20):  # away from rest, where the pairs are apart
        want = sorted((round(abs(w), 3), iso.kind_at(i, j).split()[0])
                      for j, w in enumerate(iso.whirl[i]))
        got = sorted((round(abs(w), 3), near.kind_at(i, j).split()[0])
                     for j, w in enumerate(near.whirl[i]))
        assert got == want


def test_campbell_of_the_rig_with_an_anisotropic_seal_is_the_upper_half_spectrum():
    m = rig_with_a_seal()
    c = aa.campbell(m, np.linspace(0.0, 12000 * RPM, 7))
    for i in (0, 6):
        s = aa.eigenvalues(m, c.speeds[i])
        tiny = 1e-3 * np.abs(s)
        want = np.sort_complex(s[(s.imag > tiny) | (np.abs(s.imag) <= tiny)])
        got = np.sort_complex(c.eigenvalues[i])
        assert got.size == want.size
        assert np.max(np.abs(got - matched(got, want)) / np.maximum(np.abs(want), 1.0)) < 1e-8


def test_root_locus_with_an_anisotropic_seal_is_the_upper_half_spectrum_at_each_gain():
    """Gain factors scale every law; at each one the tracked modes are the closed loop's
    spectrum with that gain (each oscillating mode once, Im s > 0)."""
    from amb_analysis.closed_loop import closed_loop, with_gain

    m = rig_with_a_seal()
    gains = np.array([0.5, 1.0, 2.0])
    r = aa.root_locus(m, 3000 * RPM, gains)
    assert r.backward_share is not None and r.eigenvalues.shape[0] == 3
    loop = closed_loop(m, anisotropic=True)
    for i, g in enumerate(gains):
        s = la.eigvals(with_gain(loop, g).real_A(3000 * RPM))
        # oscillating modes: each once, Im s > 0 (a pair that meets on the real axis along
        # the gain, Im s within a few hundredths, is counted with the non-oscillating)
        want = s[s.imag > 1.0]
        got = r.eigenvalues[i][r.eigenvalues[i].imag > 1.0]
        assert got.size == want.size
        assert np.max(np.abs(got - matched(got, want)) / np.maximum(np.abs(want), 1.0)) < 1e-8
    at_one = np.sort_complex(r.eigenvalues[1])
    s1 = aa.eigenvalues(m, 3000 * RPM)
    assert np.max(np.real(at_one)) == pytest.approx(np.max(s1.real), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("speed_rpm", [0.0, 9000.0])
def test_the_sensitivity_of_each_axis_with_an_anisotropic_seal_matches_the_real_xy_loop(
        speed_rpm):
    """S = 1 + (amplifier input) (sI - A)^-1 (injection there), each bearing and axis of
    the real x/y loop, against aa.sensitivity (the other loops closed)."""
    m = rig_with_a_seal()
    speed = speed_rpm * RPM
    f = np.array([5.0, 40.0, 150.0, 600.0, 2000.0])
    A = real_xy_closed_loop(m, speed)[0]
    peaks = sensitivities_match_the_real_loop(m, A, f, speed)
    assert np.max(np.abs(peaks[0] - peaks[1])) > 1e-3  # x and y differ: the seal is seen


def sensitivities_match_the_real_loop(m: Machine, A: np.ndarray, f: np.ndarray,
                                      speed: float) -> list[np.ndarray]:
    """Each bearing's and axis's aa.sensitivity against S = 1 + (amplifier input)
    (j 2 pi f - A)^-1 (injection there) of the real x/y loop ``A`` (:data:`INJECTIONS`
    of the last loop built), within 1e-8 of its peak; returns each |S| of the reference."""
    eye = np.eye(A.shape[0])
    out = []
    for k, (b, axis) in enumerate((b, a) for b in m.magnetic_bearings for a in ("x", "y")):
        read, inject = INJECTIONS[k]
        with warnings.catch_warnings():  # the unbalanced real matrix: rcond ~1e-18
            warnings.simplefilter("ignore", la.LinAlgWarning)
            ref = np.array([1.0 + read @ la.solve(2j * np.pi * v * eye - A, inject) for v in f])
        got = aa.sensitivity(m, b.name, f, speed=speed, axis=axis).S
        assert np.max(np.abs(got - ref)) < 1e-8 * np.max(np.abs(ref)), (b.name, axis)
        out.append(np.abs(ref))
    return out


def test_the_unbalance_figure_of_elliptical_orbits_says_what_it_plots():
    from amb_analysis.figures import unbalance_figure

    r = aa.unbalance_response(seal_rig_with_unbalance(), np.linspace(100.0, 2000.0, 12),
                              [2, 6])
    fig = unbalance_figure(r)
    ax = next(a for a in fig.axes if a.get_label() == "amplitude")
    assert "major semi-axis |Z+| + |Z-|" in ax.get_ylabel()
    assert "elliptical orbits" in ax.get_title()
    line = ax.get_lines()[1]  # node 6, as drawn [um]
    assert np.allclose(line.get_ydata(), r.major_semi_axis[:, 1] * 1e6)


def test_both_axes_are_checked_where_they_differ():
    from pathlib import Path

    from amb_analysis.sensitivity import sensitivity_axes

    rig = Machine.from_yaml(Path(__file__).resolve().parents[2]
                            / "config/machines/rig_two_bearing.yaml")
    assert sensitivity_axes(rig) == ("x",)
    assert sensitivity_axes(rig_with_a_seal()) == ("x", "y")
    skew = rotor({"kxx": 1.0e6, "kyy": 1.0e6, "kxy": 2.0e5, "kyx": -2.0e5}, {"k": 1.0e6})
    assert sensitivity_axes(skew) == ("x",)  # the same seen from every direction
