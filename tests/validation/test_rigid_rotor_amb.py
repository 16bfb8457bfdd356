"""Rigid rotor on two collocated AMB loops (PID + amplifier + sensor lags) against
closed forms. Derivation: tests/validation/rigid_rotor_amb.md; closed forms and an
independent brute-force state-space build: rigid_rotor_closed_form.py.

The self-checks (closed form == brute force) run today; the tests against the
project's public API skip until ``amb_analysis`` exists.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import rigid_rotor_closed_form as cf

RPM = np.pi / 30.0
SPEEDS = [0.0, 10_000 * RPM, 30_000 * RPM]

# --------------------------------------------------------------------------- the machine
# Shaft: 2 x 0.1 m, OD 50 mm, steel density, E = 1e5 x steel ("numerically rigid").
# Its rigid-body inertia is NOT negligible and is added exactly to the closed form
# (consistent EB mass represents rigid motions exactly). Why not a massless shaft:
# rigid_rotor_amb.md section 7 (a 1e-6 kg/m^3 shaft puts parasitic modes at 2e12
# rad/s and a plain eig() then loses 1e-3 on the rigid roots).
A_HALF = 0.1  # m, bearings at -a and +a
OD, E_SHAFT, RHO_SHAFT = 0.05, 2.1e16, 7810.0
DISK = {"m": 10.0, "jp": 0.02, "jt": 0.06}
PID = {"kc": 0.75, "ti": 0.05, "td": 1.2e-3, "tau_d": 1.5e-4, "form": "parallel"}


def _bearing(name: str, node: int, pid: dict) -> dict:
    return {
        "name": name,
        "actuator_node": node,
        "sensor_node": node,
        "actuator": {"ki": 200.0, "ks": 5.0e5},
        "sensor": {"gain": 1.0e4, "tau": 3.0e-5},
        "amplifier": {"gain": 1.0, "tau": 1.5e-4},
        "controller": {"pid": dict(pid)},
    }


def machine_dict(*, ti="default", model="full", unbalance=None, gravity=False) -> dict:
    pid = dict(PID)
    if ti != "default":
        pid["ti"] = ti
    d = {
        "name": "rigid_rotor_two_amb",
        "materials": {"rigid_steel": {"E": E_SHAFT, "nu": 0.3, "rho": RHO_SHAFT}},
        "rotor": {
            "beam_theory": "euler_bernoulli",
            "elements": [
                {"length": A_HALF, "od": OD, "id": 0.0, "material": "rigid_steel"},
                {"length": A_HALF, "od": OD, "id": 0.0, "material": "rigid_steel"},
            ],
            "masses": [{"node": 1, **DISK}],
        },
        "magnetic_bearings": [_bearing("A", 0, pid), _bearing("B", 2, pid)],
        "gravity": gravity,
        "model": copy.deepcopy(MODEL_VARIANTS[model]),
    }
    if unbalance is not None:
        d["unbalance"] = [unbalance]
    return d


# model options -> (number of eigenvalues of A_CL, relative tolerance on roots/responses)
MODEL_VARIANTS = {
    "full": {"guyan": False, "n_modes": None},  # 3 nodes x 2 complex DOF
    "guyan": {"guyan": True, "n_modes": None},  # 3 translations
    "rigid_modes": {"guyan": True, "n_modes": 2},  # the two rigid-body modes only
}
N_EIG = {"full": 2 * 6 + 8, "guyan": 2 * 3 + 8, "rigid_modes": 2 * 2 + 8}
# full/guyan: shaft flexibility 1.4e-6 on the amplifier roots + eig round-off with
# parasitic modes at ~8e6 rad/s (measured with beam_fe_closed_loop, section 7);
# rigid_modes is the rigid rotor itself: round-off only.
RTOL = {"full": 1e-5, "guyan": 1e-5, "rigid_modes": 1e-7}


def shaft_mass() -> float:
    return RHO_SHAFT * np.pi * OD**2 / 4 * 2 * A_HALF


def closed_form_params(ti="default") -> cf.RigidRotorAMB:
    """Closed-form parameters of the machine above: disk + rigid EB shaft inertia."""
    ms, length = shaft_mass(), 2 * A_HALF
    return cf.RigidRotorAMB(
        m=DISK["m"] + ms,  # 10 + 3.0680 kg
        jp=DISK["jp"],  # EB shaft: no gyroscopics
        jt=DISK["jt"] + ms * length**2 / 12,  # + rho A L^3 / 12 (no rotary inertia)
        a=A_HALF, ki=200.0, ks=5.0e5, sensor_gain=1.0e4, sensor_tau=3.0e-5,
        amp_gain=1.0, amp_tau=1.5e-4, kc=PID["kc"],
        ti=PID["ti"] if ti == "default" else ti, td=PID["td"], tau_d=PID["tau_d"],
    )


P = closed_form_params()


def project():
    aa = pytest.importorskip("amb_analysis")
    machine = pytest.importorskip("amb_model.machine")
    return aa, machine.Machine


def rel_err(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.abs(a - b) / np.maximum(np.abs(b), 1e-300)


def forward_backward_conical(speed):
    """(forward, backward) conical rigid-body whirl roots: the pair with the largest |Im|
    among the mechanical ones (|s| < 2000 and Im != 0)."""
    r = cf.conical_roots(P, speed)
    mech = r[(np.abs(r) < 2000) & (np.abs(r.imag) > 50)]
    return mech[np.argmax(mech.imag)], mech[np.argmin(mech.imag)]


# =========================================================================== self-checks
# These verify the reference itself (closed form vs an independent block build).


@pytest.mark.parametrize("speed", SPEEDS)
@pytest.mark.parametrize("ti", ["default", None])
@pytest.mark.parametrize("gain", [0.5, 1.0, 5.0])
def test_characteristic_polynomial_roots_equal_a_block_built_state_space(speed, ti, gain):
    p = closed_form_params(ti)
    a = cf.brute_force_state_space(p, speed, gain)[0]
    ev = np.linalg.eigvals(a)
    ref = cf.closed_loop_roots(p, speed, gain)
    assert len(ev) == len(ref) == (12 if p.ti else 10)  # 4 mech + 2 x (1+2+1) [or 1+1+1]
    assert np.max(rel_err(cf.match_roots(ref, ev), ref)) < 1e-10


def test_closed_form_roots_at_standstill_are_the_documented_numbers():
    # rigid_rotor_amb.md, table 1 (rad/s)
    cyl_doc = np.array([-33314.35, -8096.32, -5002.62, -110.93 - 384.35j, -110.93 + 384.35j,
                        -31.50])
    con_doc = np.array([-33297.95, -8585.33, -4271.71, -240.03 - 519.94j, -240.03 + 519.94j,
                        -31.61])
    for mine, doc in [(cf.cylindrical_roots(P), cyl_doc), (cf.conical_roots(P, 0.0), con_doc)]:
        assert np.max(np.abs(cf.match_roots(doc, mine) - doc)) < 0.01


def test_gyroscopic_term_stiffens_forward_and_softens_backward_conical_whirl():
    f0, b0 = forward_backward_conical(0.0)
    f30, b30 = forward_backward_conical(30_000 * RPM)
    assert f0.imag == pytest.approx(-b0.imag, rel=1e-12)  # at rest: +-519.94 rad/s
    assert f30.imag == pytest.approx(1317.86, abs=0.01)  # forward, Jt s^2 - j W Jp s
    assert b30.imag == pytest.approx(-234.02, abs=0.01)  # backward
    # the other sign of the gyroscopic term would give the mirror image
    flipped = cf.conical_roots(P, -30_000 * RPM)
    assert np.min(np.abs(flipped - f30)) > 100.0
    assert np.min(np.abs(flipped - np.conj(f30))) < 1e-6
    # the cylindrical channel does not depend on speed: a centred disk does not tilt
    ev30 = np.linalg.eigvals(cf.brute_force_state_space(P, 30_000 * RPM)[0])
    cyl = cf.cylindrical_roots(P)
    assert np.max(rel_err(cf.match_roots(cyl, ev30), cyl)) < 1e-10


def test_gain_limits_from_imaginary_axis_crossings_agree_with_root_real_parts():
    cases = [("cyl", cf.cylindrical_polynomial_parts(P), lambda g: cf.cylindrical_roots(P, g)),
             ("con0", cf.conical_polynomial_parts(P, 0.0), lambda g: cf.conical_roots(P, 0.0, g)),
             ("con30k", cf.conical_polynomial_parts(P, 30_000 * RPM),
              lambda g: cf.conical_roots(P, 30_000 * RPM, g))]
    expected = {"cyl": (0.417326, 24.7229), "con0": (0.377916, 13.3222),
                "con30k": (0.670301, 10.92042)}  # rigid_rotor_amb.md, table 2
    for name, parts, roots in cases:
        lo, hi = cf.stable_gain_interval(parts)
        assert (lo, hi) == pytest.approx(expected[name], rel=1e-5), name
        for g, stable in [(lo * 0.999, False), (lo * 1.001, True), (1.0, True),
                          (hi * 0.999, True), (hi * 1.001, False)]:
            assert (cf.max_real_part(roots(g)) < 0) == stable, (name, g)
        # the crossings sit where H(jw) is real: +-140.109 and +-4934.14 rad/s whatever the
        # speed (the mechanical term is real on s = jw); at 30 krpm the low limit is set by
        # the backward whirl (w < 0), the high one by the forward whirl (w > 0)
        ws = {round(w, 2) for _, w in cf.imaginary_axis_crossings(parts)}
        assert ws == {140.11, -140.11, 4934.14, -4934.14}
        if name == "con30k":
            crossing = dict(cf.imaginary_axis_crossings(parts))
            assert crossing[lo] < 0 < crossing[hi]
        # at the limit one root sits on the imaginary axis
        assert abs(cf.max_real_part(roots(lo))) < 1e-6 * 100
        assert abs(cf.max_real_part(roots(hi))) < 1e-6 * 5000


@pytest.mark.parametrize("z_u", [0.0, -A_HALF])
def test_unbalance_closed_form_equals_brute_force_forced_response(z_u):
    speeds = np.linspace(50.0, 30_000 * RPM, 40)
    me, phase = 1.0e-5, 0.3
    z_out = np.array([-A_HALF, 0.0, A_HALF])
    ref = cf.unbalance_response(P, speeds, me, phase, z_u, z_out)
    got = np.empty_like(ref)
    for k, w in enumerate(speeds):
        ss = cf.brute_force_state_space(P, w)
        f = w**2 * me * np.exp(1j * phase)
        force = np.zeros(ss[1].shape[1], complex)
        force[0], force[1] = f, f * z_u  # generalised forces on (z_c, phi)
        x = np.linalg.solve(1j * w * np.eye(ss[0].shape[0]) - ss[0], ss[1] @ force)
        zc, tilt = x[0], x[1]
        got[k] = zc + tilt * z_out
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-16)


@pytest.mark.parametrize("ti", ["default", None])
def test_gravity_sag_closed_form_equals_brute_force_static_solution(ti):
    p = closed_form_params(ti)
    ss = cf.brute_force_state_space(p, 0.0)
    x = np.linalg.solve(-ss[0], ss[1] @ np.array([-1j * p.m * cf.G_ACC, 0.0]))
    sag = ss[2] @ x
    ref = cf.gravity_sag(p)
    if p.ti is None:
        assert ref == pytest.approx(-1j * 13.068 * 9.81 / (2 * (1.5e6 - 5e5)), rel=1e-4)  # -64.1 um
        np.testing.assert_allclose(sag, ref, rtol=1e-12)
    else:
        assert np.max(np.abs(sag)) < 1e-15


def test_sensitivity_closed_form_equals_the_loop_broken_at_the_amplifier_input():
    ss = cf.brute_force_state_space(P, 0.0, disturbance_at_a=True)
    w = 2 * np.pi * np.geomspace(0.5, 5000.0, 200)
    got = cf.brute_force_frequency_response(ss, w, inp=2, out=3)
    np.testing.assert_allclose(got, cf.sensitivity(P, w), rtol=1e-10)
    peak, f_peak = cf.sensitivity_peak(P)
    assert peak == pytest.approx(2.065794, rel=1e-6)  # rigid_rotor_amb.md, table 3
    assert f_peak == pytest.approx(66.04, rel=1e-3)
    assert cf.iso_14839_zone(peak) == "A"


@pytest.mark.parametrize("delay", [0, 1])
def test_sampled_loop_tends_to_the_continuous_roots_like_a_delay_of_half_a_sample(delay):
    ref = cf.closed_loop_roots(P, 0.0)
    slope = np.concatenate([
        cf.delay_sensitivity(cf.cylindrical_polynomial_parts(P), cf.cylindrical_roots(P)),
        cf.delay_sensitivity(cf.conical_polynomial_parts(P, 0.0), cf.conical_roots(P, 0.0))])
    errs = []
    for dt in [1e-5, 1e-6]:
        d = cf.brute_force_discrete_roots(P, 0.0, dt, delay)
        assert len(d) == 12 + 2 * delay
        err = cf.match_roots(ref, d) - ref
        errs.append(np.max(np.abs(err) / np.abs(ref)))
        pred = slope * dt * (0.5 + delay)  # (D17)
        if dt == 1e-6:
            assert np.max(np.abs(err - pred) / np.abs(pred)) < 0.05
    assert 8.0 < errs[0] / errs[1] < 12.0  # first order in dt


def test_tustin_and_zoh_helpers_are_what_they_claim():
    a, b, c, d = cf.ss_series(cf.tf_to_ss(*cf.pid_num_den(P)), cf.tf_to_ss([1.0], [1.5e-4, 1.0]))
    dt, w = 1e-4, 700.0
    ad, bd, cd, dd = cf.tustin(a, b, c, d, dt)
    z = np.exp(1j * w * dt)
    hd = (cd @ np.linalg.solve(z * np.eye(len(ad)) - ad, bd) + dd)[0, 0]
    sw = 2 / dt * (z - 1) / (z + 1)
    hc = (c @ np.linalg.solve(sw * np.eye(len(a)) - a, b) + d)[0, 0]
    assert hd == pytest.approx(hc, rel=1e-12)
    phi, gam = cf.zoh(np.array([[-3.0]]), np.array([[2.0]]), 0.1)
    assert phi[0, 0] == pytest.approx(np.exp(-0.3))
    assert gam[0, 0] == pytest.approx(2.0 / 3.0 * (1 - np.exp(-0.3)))


def test_numerically_rigid_steel_shaft_moves_the_roots_by_less_than_the_tolerance():
    for speed in [0.0, 30_000 * RPM]:
        ref = cf.closed_loop_roots(P, speed)
        ev = cf.beam_fe_closed_loop(P_disk_only(), speed, E_SHAFT, RHO_SHAFT, OD, 2)
        matched = cf.match_roots(ref, ev)
        assert len(ev) == N_EIG["full"]
        assert np.max(rel_err(matched, ref)) < 0.3 * RTOL["full"]  # measured 1.4e-6
        parasitic = np.setdiff1d(ev, matched)
        assert np.min(np.abs(parasitic)) > 100 * 33_400  # > 100 x the fastest loop pole


def P_disk_only() -> cf.RigidRotorAMB:  # noqa: N802
    """Disk inertia only: beam_fe_closed_loop adds the shaft's own mass matrix."""
    return dataclasses.replace(P, m=DISK["m"], jt=DISK["jt"], jp=DISK["jp"])


# =========================================================================== the project
# Each of these needs the project's public API (amb_model.machine, amb_analysis).


@pytest.mark.parametrize("variant", list(MODEL_VARIANTS))
@pytest.mark.parametrize("speed", SPEEDS)
def test_closed_loop_eigenvalues_are_the_cylindrical_and_conical_roots(variant, speed):
    aa, Machine = project()
    ev = np.asarray(aa.eigenvalues(Machine.from_dict(machine_dict(model=variant)), speed))
    assert len(ev) == N_EIG[variant]  # 2 x complex DOFs + 2 bearings x 4 loop states
    ref = cf.closed_loop_roots(P, speed)
    matched = cf.match_roots(ref, ev)
    assert np.max(rel_err(matched, ref)) < RTOL[variant]
    if variant != "rigid_modes":  # what is left are shaft modes, far above the loop
        assert np.min(np.abs(np.setdiff1d(ev, matched))) > 100 * 33_400


def test_forward_conical_whirl_is_the_one_with_positive_frequency_at_speed():
    aa, Machine = project()
    speed = 30_000 * RPM
    ev = np.asarray(aa.eigenvalues(Machine.from_dict(machine_dict(model="rigid_modes")), speed))
    fwd, bwd = forward_backward_conical(speed)  # -362.56 + 1317.86j, -51.81 - 234.02j
    assert np.min(np.abs(ev - fwd)) < 1e-6 * abs(fwd)
    assert np.min(np.abs(ev - bwd)) < 1e-6 * abs(bwd)
    # a wrong gyroscopic sign puts them at the conjugates
    assert np.min(np.abs(ev - np.conj(fwd))) > 100.0
    assert np.min(np.abs(ev - np.conj(bwd))) > 100.0


@pytest.mark.parametrize("variant", ["full", "rigid_modes"])
@pytest.mark.parametrize("channel,speed", [("cyl", 0.0), ("con", 0.0), ("con", 30_000 * RPM)])
def test_root_locus_goes_unstable_at_the_closed_form_gain_limits(variant, channel, speed):
    aa, Machine = project()
    m = Machine.from_dict(machine_dict(model=variant))
    if channel == "cyl":
        parts, roots = cf.cylindrical_polynomial_parts(P), lambda g: cf.cylindrical_roots(P, g)
    else:
        parts = cf.conical_polynomial_parts(P, speed)
        roots = lambda g: cf.conical_roots(P, speed, g)  # noqa: E731
    lo, hi = cf.stable_gain_interval(parts)  # table 2
    gains = np.array([0.99 * lo, 1.01 * lo, 1.0, 0.99 * hi, 1.01 * hi])
    rl = aa.root_locus(m, speed, gains)
    assert np.asarray(rl.eigenvalues).shape == (len(gains), N_EIG[variant])
    for k, g in enumerate(gains):
        ref_all = cf.closed_loop_roots(P, speed, g)
        matched = cf.match_roots(ref_all, np.asarray(rl.eigenvalues)[k])
        # shaft flexibility error grows with the bearing stiffness, i.e. with g
        assert np.max(rel_err(matched, ref_all)) < RTOL[variant] * max(1.0, g)
        # the channel's own critical root decides stability; its sign must be right
        mine = roots(g)
        crit = mine[np.argmax(mine.real)]
        got = matched[np.argmin(np.abs(ref_all - crit))]
        assert np.sign(got.real) == np.sign(crit.real), (g, crit, got)


@pytest.mark.parametrize("variant", ["full", "rigid_modes"])
@pytest.mark.parametrize("z_u,node", [(0.0, 1), (-A_HALF, 0)])
def test_unbalance_response_follows_the_rigid_rotor_closed_form(variant, z_u, node):
    aa, Machine = project()
    me, phase = 1.0e-5, 0.3
    m = Machine.from_dict(machine_dict(model=variant,
                                       unbalance={"node": node, "me": me, "phase": phase}))
    # grid through the cylindrical (~384 rad/s) and conical rigid-body criticals, to 30 krpm
    speeds = np.concatenate([np.linspace(20.0, 800.0, 60), np.linspace(800.0, 30_000 * RPM, 30)])
    got = np.asarray(aa.unbalance_response(m, speeds, [0, 1, 2]).displacement)
    ref = cf.unbalance_response(P, speeds, me, phase, z_u, np.array([-A_HALF, 0.0, A_HALF]))
    tol = max(RTOL[variant], 1e-6)
    np.testing.assert_allclose(got, ref, rtol=tol, atol=tol * 1e-3 * np.max(np.abs(ref)))


@pytest.mark.parametrize("variant", ["full", "rigid_modes"])
@pytest.mark.parametrize("speed", [0.0, 10_000 * RPM])
def test_integral_action_brings_the_sensors_back_to_zero_under_gravity(variant, speed):
    aa, Machine = project()
    z = np.asarray(aa.static_response(Machine.from_dict(
        machine_dict(model=variant, gravity=True)), speed=speed).displacement)
    sag_p = abs(cf.gravity_sag(closed_form_params(ti=None)))  # 64.1 um without integral
    assert np.max(np.abs(z[[0, 2]])) < 1e-9 * sag_p  # sensors (= actuators) at zero
    assert abs(z[1]) < 1e-6 * sag_p  # disk: only shaft bending (~1e-12 m)


@pytest.mark.parametrize("variant", ["full", "rigid_modes"])
def test_without_integral_gravity_sag_is_weight_over_net_bearing_stiffness(variant):
    aa, Machine = project()
    z = np.asarray(aa.static_response(Machine.from_dict(
        machine_dict(ti=None, model=variant, gravity=True)), speed=0.0).displacement)
    ref = cf.gravity_sag(closed_form_params(ti=None))  # -j m g / (2 (ki ka kc ks_sens - ks))
    assert ref == pytest.approx(-6.4094e-5j, rel=1e-4)
    np.testing.assert_allclose(z, ref, rtol=max(RTOL[variant], 1e-6))


@pytest.mark.parametrize("variant", ["full", "rigid_modes"])
def test_sensitivity_of_bearing_a_with_b_closed_matches_the_modal_closed_form(variant):
    aa, Machine = project()
    m = Machine.from_dict(machine_dict(model=variant))
    f_hz = np.geomspace(0.5, 5000.0, 20001)
    res = aa.sensitivity(m, "A", f_hz, speed=0.0)
    ref = cf.sensitivity(P, 2 * np.pi * f_hz)
    np.testing.assert_allclose(np.asarray(res.S), ref, rtol=max(RTOL[variant], 1e-6))
    peak, f_peak = cf.sensitivity_peak(P)  # 2.0658 at 66.04 Hz, table 3
    assert res.peak == pytest.approx(peak, rel=1e-5)
    assert res.peak_frequency_hz == pytest.approx(f_peak, rel=1e-3)
    assert res.zone == cf.iso_14839_zone(peak) == "A"
    # symmetric machine: bearing B sees the same S
    res_b = aa.sensitivity(m, "B", f_hz, speed=0.0)
    np.testing.assert_allclose(np.asarray(res_b.S), ref, rtol=max(RTOL[variant], 1e-6))


@pytest.mark.parametrize("delay", [0, 1])
def test_sampled_loop_eigenvalues_approach_the_continuous_roots_at_first_order(delay):
    aa, Machine = project()
    m = Machine.from_dict(machine_dict(model="rigid_modes"))
    ref = cf.closed_loop_roots(P, 0.0)
    slope = np.concatenate([
        cf.delay_sensitivity(cf.cylindrical_polynomial_parts(P), cf.cylindrical_roots(P)),
        cf.delay_sensitivity(cf.conical_polynomial_parts(P, 0.0), cf.conical_roots(P, 0.0))])
    errs = {}
    for dt in [1e-4, 1e-5, 1e-6]:
        d = np.asarray(aa.discrete_eigenvalues(m, 0.0, dt, delay_steps=delay))
        err = cf.match_roots(ref, d) - ref
        errs[dt] = np.max(np.abs(err) / np.abs(ref))
        if dt == 1e-6:
            # ZOH + sampling = delay dt/2 (+ delay_steps dt) to first order (D17)
            pred = slope * dt * (0.5 + delay)
            assert np.max(np.abs(err - pred) / np.abs(pred)) < 0.1
    # my brute force: delay 0: 1.26e-1, 7.14e-3, 7.33e-4; delay 1: 4.33e-1, 2.19e-2, 2.20e-3
    assert 8.0 < errs[1e-5] / errs[1e-6] < 12.0
    assert errs[1e-4] > errs[1e-5] > errs[1e-6]


def test_sampled_loop_is_zoh_plant_and_tustin_controller_with_amplifier():
    aa, Machine = project()
    m = Machine.from_dict(machine_dict(model="rigid_modes"))
    for dt in [1e-4, 1e-5]:
        d = np.asarray(aa.discrete_eigenvalues(m, 0.0, dt))
        mine = cf.brute_force_discrete_roots(P, 0.0, dt)
        assert len(d) == len(mine) == 12
        assert np.max(rel_err(cf.match_roots(mine, d), mine)) < 1e-6
