"""Laws that differ in x and y, or mix them: a bearing's law given per axis, and entries of
``controllers`` without an equal twin on the other axis.

Such a law is a real law on real axis signals. On the complex signals ``q = x + j y`` it
has a term in ``conj(q)`` (amb_analysis.closed_loop.axis_law_matrices): the model of
``[q, conj(q)]``, as for supports or actuators that differ in x and y.

References:
- the closed loop written in real x/y coordinates from the same pieces, each axis with its
  own SISO chain and law (``test_anisotropic_supports.real_xy_closed_loop``), for the
  spectrum at rest and at speed, the unbalance ellipses, the static response, the
  sensitivity of each axis and the root locus, with and without actuators biased per axis;
- a rigid rotor on two AMBs under translation/tilt control with cross feedback between
  the planes (a law that mixes x and y): the quartic and quintic written from its equations
  of motion (derived below), at rest and at speed;
- a per-axis law with the same numbers twice is the isotropic model bit for bit, and one
  law that reads and drives both planes without cross terms is the isotropic model to
  round-off, through every analysis;
- the sampled loop tends to the continuous one as dt -> 0, and the offline twin (the
  cores the nodes run) follows the sampled-loop matrix sample for sample.

Derivation of the cross-feedback reference (``test_mimo_control`` derives the rest): the
COG law of each plane reads translation ``g q`` and tilt ``g a t`` and adds, to the tilt
command of the x plane, ``-k F(s)`` times the y plane's tilt reading, and to that of the y
plane ``+k F(s)`` times the x plane's, ``F(s) = s / (tau s + 1)``. In complex coordinates
the tilt command is then ``u_r = (C_r(s) + j k F(s)) g a t``, so the conical equation of
``test_mimo_control`` becomes, with ``C_r = kc N_r / D_r``,

    (It s^2 - j Omega Ip s - 2 a^2 ks) D_r (tau s + 1) + 2 a^2 K (kc N_r (tau s + 1)
        + j k s D_r) = 0

(a quintic); the cylindrical quartic is unchanged. The real loop's spectrum is that of
``q`` and of ``conj(q)``: these roots and their conjugates.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as la
import test_anisotropic_supports
from test_anisotropic_sampled import sampled_matrix_positions
from test_anisotropic_supports import (
    matched,
    real_xy_closed_loop,
    sensitivities_match_the_real_loop,
)
from test_mimo_control import (
    A_HALF,
    KS,
    TILT,
    TRANSLATION,
    closed_form_roots,
    cog_law,
    matched_error,
    pid_polynomials,
    rigid_rotor,
    rigid_rotor_constants,
)

import amb_analysis as aa
from amb_analysis.closed_loop import closed_loop
from amb_analysis.sampled_loop import SampledLoop
from amb_analysis.simulate import simulate
from amb_model.control_laws import machine_laws
from amb_model.loads import static_force
from amb_model.machine import Machine, MachineError

RIG = Path(__file__).resolve().parents[2] / "config" / "machines" / "rig_two_bearing.yaml"
RPM = np.pi / 30
PID = Machine.from_yaml(RIG).magnetic_bearings[0].controller.pid.model_dump()
PID_Y = {**PID, "kc": 2.2, "td": 5.0e-4}  # a stiffer, less damped law on the y axes
# a cross-coupled, anisotropic seal at the disk (node 6): the plant's own conj(q) terms
SEAL = {"node": 6, "kxx": 2.0e5, "kyy": 5.0e4, "kxy": 3.0e4, "kyx": -8.0e4, "cxx": 40.0,
        "cyy": 10.0}


def per_axis_rig(y: dict = PID_Y, full: bool = True, i0_y: float | None = None) -> Machine:
    """The rig with its PID on x and ``y`` on y at both bearings; ``i0_y``: the actuators
    biased to that current in y too; ``full``: no reduction (the real x/y reference is
    unreduced)."""
    rig = Machine.from_yaml(RIG)
    d = (rig.with_model(guyan=False, n_modes=None) if full else rig).model_dump(
        exclude_unset=True)
    for b in d["magnetic_bearings"]:
        b["controller"] = {"x": {"pid": PID}, "y": {"pid": y}}
        if i0_y is not None:
            b["actuator"] = {"x": b["actuator"], "y": {**b["actuator"], "i0": i0_y}}
    return Machine.from_dict(d)


def isotropic_rig(pid: dict, full: bool = True) -> Machine:
    rig = Machine.from_yaml(RIG)
    d = (rig.with_model(guyan=False, n_modes=None) if full else rig).model_dump(
        exclude_unset=True)
    for b in d["magnetic_bearings"]:
        b["controller"] = {"pid": pid}
    return Machine.from_dict(d)


def relative_error(got: np.ndarray, ref: np.ndarray) -> float:
    assert got.size == ref.size, (got.size, ref.size)
    return float(np.max(np.abs(got - matched(got, ref)) / np.maximum(np.abs(ref), 1.0)))


def real_xy_unbalance(m: Machine, w: float):
    """The unbalance response of the real x/y loop at ``w`` [rad/s]: ``Z+``, ``Z-`` at every
    rotor node, the solved state and each axis's amplifier-input row (bearing, axis)."""
    loop = real_xy_closed_loop(m, w)
    reads = np.array([read for read, _ in test_anisotropic_supports.INJECTIONS])
    zp, zm, X = test_anisotropic_supports.real_xy_orbits(loop, m, w)
    return zp, zm, X, reads


def assert_the_real_xy_loop(m: Machine, w: float = 1200.0) -> None:
    """Spectrum at rest and at 9000 rpm, the sensitivity of each axis (x and y differ) at
    900 rad/s, and the unbalance ellipses at ``w`` [rad/s] against the real x/y loop."""
    for speed in (0.0, 9000 * RPM):
        assert relative_error(aa.eigenvalues(m, speed),
                              la.eigvals(real_xy_closed_loop(m, speed)[0])) < 1e-8
    A = real_xy_closed_loop(m, 900.0)[0]
    mags = sensitivities_match_the_real_loop(m, A, np.array([5.0, 200.0, 900.0, 1350.0]),
                                             900.0)
    assert np.max(np.abs(mags[0] - mags[1])) > 1e-2  # x and y differ
    r = aa.unbalance_response(m, [w])
    zp, zm, _, _ = real_xy_unbalance(m, w)
    scale = np.abs(zp).max()
    assert np.abs(r.forward[0] - zp).max() < 1e-8 * scale
    assert np.abs(r.backward[0] - zm).max() < 1e-8 * scale


# --- the same law on both axes -------------------------------------------------------------

def test_a_per_axis_law_with_the_same_numbers_twice_is_the_isotropic_model_bit_for_bit():
    same, iso = per_axis_rig(y=PID, full=False), Machine.from_yaml(RIG)
    assert not any(law.on_axes for law in machine_laws(same))
    for speed in (0.0, 1500.0):
        assert np.array_equal(aa.eigenvalues(same, speed), aa.eigenvalues(iso, speed))
    runs = [simulate(m, 2e-5, 200, initial_offset=5e-5 - 3e-5j) for m in (same, iso)]
    assert np.array_equal(runs[0].positions, runs[1].positions)


def one_law_on_both_planes(d: dict) -> Machine:
    """Each bearing's PID as one law that reads and drives both of its axes (unit
    matrices, no cross terms): a law that mixes x and y, so a law on axes."""
    for b in d["magnetic_bearings"]:
        pid = b.pop("controller")["pid"]
        d.setdefault("controllers", []).append({
            "name": f"both_{b['name']}", "inputs": [f"{b['name']}.x", f"{b['name']}.y"],
            "outputs": [f"{b['name']}.x", f"{b['name']}.y"],
            "input_matrix": [[1.0, 0.0], [0.0, 1.0]], "channels": [{"pid": pid}] * 2,
            "output_matrix": [[1.0, 0.0], [0.0, 1.0]]})
    return Machine.from_dict(d)


def test_one_law_on_both_planes_without_cross_terms_is_the_isotropic_model_in_every_analysis():
    """The model of [q, conj(q)] of an isotropic loop: each mode and its mirror image, the
    same circles, the same sensitivity, the same sampled loop."""
    iso = Machine.from_yaml(RIG)
    m = one_law_on_both_planes(iso.model_dump(exclude_unset=True))
    assert all(law.on_axes for law in machine_laws(m))
    assert closed_loop(m, anisotropic=True).A_conj is not None
    for speed in (0.0, 9000 * RPM):
        s = aa.eigenvalues(iso, speed)
        assert relative_error(aa.eigenvalues(m, speed), np.concatenate([s, s.conj()])) < 1e-10
    speeds = np.array([300.0, 900.0])
    r, ref = aa.unbalance_response(m, speeds), aa.unbalance_response(iso, speeds)
    scale = np.abs(ref.displacement).max()
    assert np.abs(r.forward - ref.displacement).max() < 1e-9 * scale
    assert np.abs(r.backward).max() < 1e-9 * scale  # circles
    assert np.abs(r.current - ref.current).max() < 1e-9 * np.abs(ref.current).max()
    st, st_ref = aa.static_response(m), aa.static_response(iso)
    assert np.abs(st.current - st_ref.current).max() < 1e-9 * np.abs(st_ref.current).max()
    f = np.array([10.0, 200.0, 1350.0])
    for axis in ("x", "y"):
        got = aa.sensitivity(m, "B", f, speed=600.0, axis=axis).S
        want = aa.sensitivity(iso, "B", f, speed=600.0, axis=axis).S
        assert np.abs(got - want).max() < 1e-9
    z = aa.discrete_eigenvalues(iso, 600.0, 2e-5)
    assert relative_error(aa.discrete_eigenvalues(m, 600.0, 2e-5),
                          np.concatenate([z, z.conj()])) < 1e-9


def assert_the_twin_follows_the_sampled_loop(m: Machine, delay: int = 0,
                                             converges: bool = True) -> np.ndarray:
    """The offline twin (the nodes' cores) against the sampled-loop matrix, released off
    centre with ``delay`` samples of input delay; it levitates; without delay (and with
    ``converges``) the sampled loop at 5 us is the continuous one to within 0.5 % on the
    slow modes. Returns the reference positions per axis."""
    dt, steps, offset = 2e-5, 400, 2e-5 - 1e-5j
    sim = simulate(m, dt, steps, initial_offset=offset, input_delay_steps=delay)
    ref = sampled_matrix_positions(m, dt, steps, offset, delay_steps=delay)
    assert sim.positions.shape == ref.shape
    assert np.max(np.abs(sim.positions - ref)) < 1e-9 * np.max(np.abs(ref))
    assert np.abs(ref[-1]).max() < 0.5 * np.abs(ref[0]).max()  # it levitates
    if delay == 0 and converges:  # the continuous loop has no delay: the sampled one tends
        s = aa.eigenvalues(m, 600.0)
        slow = s[(np.abs(s) < 3e3) & (s.imag > 1.0)]
        d5 = SampledLoop(m, 5e-6).eigenvalues(600.0)
        assert max(np.min(np.abs(d5 - w)) / abs(w) for w in slow) < 5e-3
    return ref


# --- laws that differ in x and y, against the real x/y loop -------------------------------

@pytest.mark.parametrize("i0_y", [None, 3.0], ids=["isotropic actuators", "biased in y"])
@pytest.mark.parametrize("speed_rpm", [0.0, 9000.0])
def test_per_axis_laws_give_the_real_xy_loop_spectrum(speed_rpm, i0_y):
    m = per_axis_rig(i0_y=i0_y)
    speed = speed_rpm * RPM
    got = aa.eigenvalues(m, speed)
    assert relative_error(got, la.eigvals(real_xy_closed_loop(m, speed)[0])) < 1e-8
    if speed == 0.0 and i0_y is None:  # at rest x and y separate: the two isotropic loops
        ref = np.concatenate([aa.eigenvalues(isotropic_rig(PID), 0.0),
                              aa.eigenvalues(isotropic_rig(PID_Y), 0.0)])
        assert relative_error(got, ref) < 1e-10  # measured 1.7e-13 (reduced rig)


def test_unbalance_orbits_with_per_axis_laws_are_the_real_xy_ellipses():
    m = per_axis_rig(i0_y=3.0)
    speeds = np.array([400.0, 1200.0])
    r = aa.unbalance_response(m, speeds, list(range(m.n_nodes)))
    assert r.elliptical
    for i, w in enumerate(speeds):
        zp, zm, _, _ = real_xy_unbalance(m, w)
        scale = np.max(np.abs(zp))
        assert np.max(np.abs(r.forward[i] - zp)) < 1e-8 * scale
        assert np.max(np.abs(r.backward[i] - zm)) < 1e-8 * scale
        assert np.max(np.abs(r.backward[i])) > 1e-3 * scale  # ellipses, not circles


def test_the_static_response_with_per_axis_laws_matches_the_real_xy_loop():
    """Gravity on a rig biased in y: the sag and the y currents that hold it, the current
    read through the laws' conj(q) terms."""
    m = per_axis_rig(i0_y=3.0)
    got = aa.static_response(m)
    A, Bf, Cq, model = real_xy_closed_loop(m, 0.0)
    F = static_force(m, model)
    x = la.solve(-A, Bf @ np.concatenate([F.real, F.imag]))
    q = Cq @ x
    n, t = model.n_dofs, model.translation_dofs
    z = q[:n][t] + 1j * q[n:][t]
    assert np.max(np.abs(got.displacement - z)) < 1e-8 * np.max(np.abs(z))
    # the same force balance as with one law: the integrators set the currents
    iso = aa.static_response(per_axis_rig(y=PID, i0_y=3.0))
    assert np.abs(got.current - iso.current).max() < 1e-8 * np.abs(iso.current).max()
    assert np.abs(iso.current.imag).min() > 0.1  # it does carry the weight [A]


@pytest.mark.parametrize("speed_rpm", [0.0, 9000.0])
def test_the_sensitivity_of_each_axis_with_per_axis_laws_matches_the_real_xy_loop(speed_rpm):
    m = per_axis_rig()
    speed = speed_rpm * RPM
    f = np.array([5.0, 60.0, 200.0, 900.0, 1350.0])
    A = real_xy_closed_loop(m, speed)[0]
    mags = sensitivities_match_the_real_loop(m, A, f, speed)
    assert np.max(np.abs(mags[0] - mags[1])) > 1e-2  # x and y differ


def lag_free_rig(mixed: bool = False) -> Machine:
    """Per-axis laws, actuators biased in y and the seal, with amplifiers and sensors
    without lag: the current then follows the law's output at once (``amp.D != 0``), so
    the currents carry the laws' conj(q) terms; ``mixed``: bearing B's PID given once."""
    d = per_axis_rig(i0_y=3.0).model_dump(exclude_unset=True)
    d["supports"] = [SEAL]
    for b in d["magnetic_bearings"]:
        b["amplifier"]["tau"] = b["sensor"]["tau"] = 0.0
    if mixed:
        d["magnetic_bearings"][1]["controller"] = {"pid": PID}
    return Machine.from_dict(d)


@pytest.mark.parametrize("mixed", [False, True], ids=["laws on axes", "beside a bearing law"])
def test_the_currents_of_per_axis_laws_without_lags_match_the_real_xy_loop(mixed):
    """Spectrum, unbalance currents (forward and backward), static currents and the
    sensitivity of each axis: the real x/y loop's current of an axis is ``ka`` times its
    amplifier input (no amplifier lag)."""
    m = lag_free_rig(mixed)
    loop = closed_loop(m, anisotropic=True)
    assert np.abs(loop.C_current_conj).max() > 0  # the terms under test are there
    assert relative_error(aa.eigenvalues(m, 900.0),
                          la.eigvals(real_xy_closed_loop(m, 900.0)[0])) < 1e-8
    ka = np.array([b.amplifier.gain for b in m.magnetic_bearings])
    speeds = np.array([500.0, 1500.0])
    r = aa.unbalance_response(m, speeds)
    for i, w in enumerate(speeds):
        _, _, X, reads = real_xy_unbalance(m, w)
        ix, iy = ka * (reads[0::2] @ X), ka * (reads[1::2] @ X)
        ip, im = (ix + 1j * iy) / 2, (ix.conj() + 1j * iy.conj()) / 2
        scale = np.abs(ip).max()
        assert np.abs(r.current[i] - ip).max() < 1e-8 * scale
        assert np.abs(r.current_backward[i] - im).max() < 1e-8 * scale
        assert np.abs(im).max() > 1e-3 * scale
    got = aa.static_response(m)
    A, Bf, Cq, model = real_xy_closed_loop(m, 0.0)
    reads = np.array([read for read, _ in test_anisotropic_supports.INJECTIONS])
    F = static_force(m, model)
    x = la.solve(-A, Bf @ np.concatenate([F.real, F.imag]))
    i_ref = ka * (reads[0::2] @ x) + 1j * ka * (reads[1::2] @ x)
    assert np.abs(got.current - i_ref).max() < 1e-8 * np.abs(i_ref).max()
    f = np.array([5.0, 200.0, 1350.0])
    sensitivities_match_the_real_loop(m, real_xy_closed_loop(m, 900.0)[0], f, 900.0)


def test_the_root_locus_with_per_axis_laws_is_the_real_xy_loop_at_each_gain():
    m = per_axis_rig()
    gains = np.array([0.6, 1.4])
    r = aa.root_locus(m, 3000 * RPM, gains)
    for i, g in enumerate(gains):
        scaled = per_axis_rig(y={**PID_Y, "kc": PID_Y["kc"] * g})
        d = scaled.model_dump(exclude_unset=True)
        for b in d["magnetic_bearings"]:
            b["controller"]["x"]["pid"]["kc"] *= g
        s = la.eigvals(real_xy_closed_loop(Machine.from_dict(d), 3000 * RPM)[0])
        want, got = s[s.imag > 1.0], r.eigenvalues[i][r.eigenvalues[i].imag > 1.0]
        assert relative_error(got, want) < 1e-8


PD_Y = {"kc": 2.0, "td": 6.0e-4, "tau_d": 8.0e-5}  # no integral action: 1 state


def test_the_campbell_diagram_with_per_axis_laws_tracks_modes_of_the_real_spectrum():
    m = per_axis_rig(full=False)
    speeds = np.linspace(0.0, 1500.0, 6)
    c = aa.campbell(m, speeds)
    for i, w in enumerate(speeds):
        s = aa.eigenvalues(m, w)
        assert max(np.min(np.abs(s - z)) / max(abs(z), 1.0) for z in c.eigenvalues[i]) < 1e-9
    mech = [k for k in c.kind if k.endswith("mechanical")]
    assert "forward mechanical" in mech and "backward mechanical" in mech


def test_laws_of_different_orders_pair_across_bearings_and_match_the_real_xy_loop():
    """A PID on x (2 states) and a PD on y (1 state) at both bearings: 6 real states, paired
    across the bearings' laws."""
    m = per_axis_rig(y=PD_Y)
    assert sum(w.law.n_states for w in closed_loop(m, anisotropic=True).laws) == 6
    for speed in (0.0, 6000 * RPM):
        got = aa.eigenvalues(m, speed)
        assert relative_error(got, la.eigvals(real_xy_closed_loop(m, speed)[0])) < 1e-8


def test_laws_of_an_odd_number_of_states_together_are_refused_by_the_continuous_analyses():
    """A PID on x and a PD on y at bearing A only (B keeps its PID on both axes): 3 states
    that do not pair into complex ones. The sampled loop (real law states beside
    [x, conj(x)]) takes them, so the twin's start-up check does."""
    d = per_axis_rig(y=PD_Y, full=False).model_dump(exclude_unset=True)
    d["magnetic_bearings"][1]["controller"] = {"pid": PID}
    m = Machine.from_dict(d)
    with pytest.raises(MachineError, match=r"the laws that differ in x and y have 3 states "
                                           r"together \(A.x 2, A.y 1\)"):
        aa.eigenvalues(m, 0.0)
    loop = SampledLoop(m, 2e-5)
    z = loop.eigenvalues(0.0)
    assert z.size == loop.matrix(0.0).shape[0] and np.all(np.isfinite(z))
    assert z.real.max() < 0  # the rig levitates with it


def test_the_sensitivity_verdicts_check_both_axes_of_laws_that_differ():
    """The report, the analysis node and the demo check the axes ``sensitivity_axes``
    names: y too when only the laws differ (a y law with little damping: zone D on y
    while x is in zone B)."""
    from amb_analysis.report import design_report
    from amb_analysis.sensitivity import sensitivity_axes
    from amb_model.plant import anisotropic_parts

    weak_y = per_axis_rig(y={**PID, "td": 0.6 * PID["td"]}, full=False)
    assert anisotropic_parts(weak_y) == [f"magnetic_bearings[{j}].controller" for j in (0, 1)]
    assert sensitivity_axes(weak_y) == ("x", "y")
    assert sensitivity_axes(per_axis_rig(y=PID, full=False)) == ("x",)
    f = np.geomspace(1.0, 5000.0, 400)
    zones = {a: aa.sensitivity(weak_y, "A", f, axis=a).zone for a in "xy"}
    assert zones == {"x": "B", "y": "D"}, zones
    rep = design_report(weak_y)
    name, verdict, detail = next(v for v in rep.verdicts if "sensitivity" in v[0])
    assert verdict != "PASS" and "A.y" in detail, (name, verdict, detail)


def test_the_analyses_that_do_not_take_laws_on_axes_say_so():
    m = per_axis_rig(full=False)
    with pytest.raises(MachineError, match=r"^magnetic_bearings\[0\].controller, "
                                           r"magnetic_bearings\[1\].controller: sensors, laws "
                                           "or amplifiers that differ in x and y"):
        closed_loop(m)  # a caller that does not take A_conj
    with pytest.raises(MachineError, match="other laws, sensors or amplifiers in x and y"):
        aa.critical_speed_map(m, [1e5, 1e6])


# --- the sampled loop and the twin --------------------------------------------------------

def test_the_sampled_loop_with_per_axis_laws_tends_to_the_continuous_loop():
    m = per_axis_rig(full=False)
    s = aa.eigenvalues(m, 600.0)
    slow = s[(np.abs(s) < 3e3) & (s.imag > 1.0)]

    def error(dt: float) -> float:
        d = SampledLoop(m, dt).eigenvalues(600.0)
        return max(np.min(np.abs(d - w)) / abs(w) for w in slow)

    e1, e2 = error(2e-5), error(5e-6)
    assert e2 < e1 / 3  # first order: measured 9.7e-3 at 2e-5 s, 2.4e-3 at 5e-6 s
    assert e2 < 5e-3


@pytest.mark.parametrize("delay", [0, 2])
@pytest.mark.parametrize("case", ["per-axis", "biased in y", "biased, seal", "mixed"])
def test_the_offline_twin_with_per_axis_laws_follows_the_sampled_loop_matrix(case, delay):
    """The twin core and the controller bank (what the nodes run) against the matrix of
    [state, conj(state), law states], in the same sample and with ``delay`` samples of
    input delay (the realtime twin runs one): laws on axes alone, with actuators biased in
    y, with a cross-coupled seal too (the plant's own conj terms), and beside a law on a
    bearing (bearing B's PID given once)."""
    d = per_axis_rig(full=False, i0_y=None if case == "per-axis" else 3.0).model_dump(
        exclude_unset=True)
    if case == "biased, seal":
        d["supports"] = [SEAL]
    if case == "mixed":
        d["magnetic_bearings"][1]["controller"] = {"pid": PID}
    d["gravity"], d["unbalance"] = False, []  # T is homogeneous
    ref = assert_the_twin_follows_the_sampled_loop(Machine.from_dict(d), delay,
                                                   converges=False)
    x, y = ref[:, 0::2], ref[:, 1::2]  # x and y answer the offset differently
    assert np.max(np.abs(x / np.abs(x).max() - y / np.abs(y).max())) > 1e-2


# --- the rigid rotor's closed forms -------------------------------------------------------

def test_cog_control_with_other_gains_in_y_gives_each_planes_quartics_at_rest():
    """At rest the x and y planes separate, and in each the cylindrical and the conical
    loops: the quartics of test_mimo_control with the x gains, and with the y gains."""
    t_y, r_y = {**TRANSLATION, "kc": 1.6}, {**TILT, "kc": 2.6, "td": 4.0e-4}
    d = rigid_rotor().model_dump(exclude_unset=True)
    d["controllers"] = [cog_law("x", TRANSLATION, TILT), cog_law("y", t_y, r_y)]
    m = Machine.from_dict(d)
    assert [law.on_axes for law in machine_laws(m)] == [True, True]
    ref = np.concatenate([closed_form_roots(0.0), closed_form_roots(0.0, t_y, r_y)])
    assert np.all(ref.real < 0)
    assert matched_error(aa.eigenvalues(m, 0.0), ref) < 1e-9


# --- cross feedback between the planes: a law that mixes x and y ---------------------------

TAU_CROSS, K_CROSS = 2.0e-4, 2.0e-4  # s; V/V s: the cross feedback F(s) = s / (tau s + 1)


def cross_fed_rigid_rotor() -> Machine:
    """The rigid rotor of ``test_mimo_control`` under one law over all four axes: the COG
    channels of each plane and the cross feedback of the tilt (module docstring)."""
    d = rigid_rotor().model_dump(exclude_unset=True)
    cross = {"tf": {"num": [1.0, 0.0], "den": [TAU_CROSS, 1.0]}}
    k = K_CROSS
    d["controllers"] = [{
        "name": "cog_cross", "inputs": ["A.x", "B.x", "A.y", "B.y"],
        "outputs": ["A.x", "B.x", "A.y", "B.y"],
        # channels: translation x, tilt x, translation y, tilt y, F on tilt x, F on tilt y
        "input_matrix": [[0.5, 0.5, 0, 0], [-0.5, 0.5, 0, 0], [0, 0, 0.5, 0.5],
                         [0, 0, -0.5, 0.5], [-0.5, 0.5, 0, 0], [0, 0, -0.5, 0.5]],
        "channels": [{"pid": TRANSLATION}, {"pid": TILT}, {"pid": TRANSLATION}, {"pid": TILT},
                     cross, cross],
        # v_A = u_t - u_r, v_B = u_t + u_r; u_r,x = r_x - k F t_y, u_r,y = r_y + k F t_x
        "output_matrix": [[1, -1, 0, 0, 0, k], [1, 1, 0, 0, 0, -k], [0, 0, 1, -1, -k, 0],
                          [0, 0, 1, 1, k, 0]]}]
    return Machine.from_dict(d)


def cross_fed_roots(speed: float) -> np.ndarray:
    """Roots of the cylindrical quartic and the cross-fed conical quintic, with their
    conjugates (the loop of conj(q))."""
    m, It, Ip, K = rigid_rotor_constants()
    Nt, Dt = pid_polynomials(TRANSLATION)
    Nr, Dr = pid_polynomials(TILT)
    lag = [TAU_CROSS, 1.0]
    cyl = np.polyadd(np.polymul([m, 0.0, -2 * KS], Dt), 2 * K * TRANSLATION["kc"] * Nt)
    con = np.polyadd(np.polymul(np.polymul([It, -1j * speed * Ip, -2 * A_HALF**2 * KS], Dr),
                                lag),
                     2 * A_HALF**2 * K * np.polyadd(TILT["kc"] * np.polymul(Nr, lag),
                                                    1j * K_CROSS * np.polymul([1.0, 0.0], Dr)))
    roots = np.concatenate([np.roots(cyl), np.roots(con)])
    return np.concatenate([roots, roots.conj()])


@pytest.mark.parametrize("speed", [0.0, 1500.0])
def test_cross_feedback_between_the_planes_gives_the_cross_fed_quintic(speed):
    m = cross_fed_rigid_rotor()
    assert [law.on_axes for law in machine_laws(m)] == [True]
    got = aa.eigenvalues(m, speed)
    ref = cross_fed_roots(speed)
    assert np.all(ref.real < 0)
    assert matched_error(got, ref) < 1e-9
    # the cross feedback moves the conical roots (not a term that drops out)
    plain = aa.eigenvalues(rigid_rotor(), speed)
    plain = np.concatenate([plain, plain.conj()])
    assert max(np.min(np.abs(plain - r)) / abs(r) for r in ref) > 1e-3


def test_the_sampled_cross_fed_loop_tends_to_the_continuous_one_and_the_twin_follows_it():
    m = cross_fed_rigid_rotor()
    slow = cross_fed_roots(1500.0)
    slow = slow[np.abs(slow) < 3e3]

    def error(dt: float) -> float:
        d = SampledLoop(m, dt).eigenvalues(1500.0)
        return max(np.min(np.abs(d - w)) / abs(w) for w in slow)

    e1, e2 = error(2e-5), error(5e-6)
    assert e2 < e1 / 3 and e2 < 5e-3  # first order: measured 1.3e-2 at 2.5e-5 s
    dt, steps, offset = 5e-5, 300, 2e-5 - 1e-5j
    sim = simulate(m, dt, steps, initial_offset=offset)
    ref = sampled_matrix_positions(m, dt, steps, offset)
    assert np.max(np.abs(sim.positions - ref)) < 1e-9 * np.max(np.abs(ref))


def test_the_machine_file_of_a_per_axis_law_reads_back():
    m = per_axis_rig(full=False)
    again = Machine.from_dict(copy.deepcopy(m.model_dump(exclude_unset=True)))
    assert again == m and machine_laws(again) == machine_laws(m)


# --- amplifiers given per axis ------------------------------------------------------------

AMP_Y = {"gain": 1.3, "tau": 9.0e-5}  # the y amplifier: more gain, a slower lag


def per_axis_amplifier_rig(full: bool = True, lag: bool = True, i0_y: float | None = None,
                           amp_y: dict = AMP_Y) -> Machine:
    """The rig (its PID on both axes of each bearing) with another amplifier on y; ``lag``
    False: no amplifier or sensor lag (the current follows the command at once, so the
    amplifiers' conj terms reach the currents); ``i0_y``: the actuators biased in y too."""
    rig = Machine.from_yaml(RIG)
    d = (rig.with_model(guyan=False, n_modes=None) if full else rig).model_dump(
        exclude_unset=True)
    for b in d["magnetic_bearings"]:
        x = dict(b["amplifier"])
        y = dict(amp_y)
        if not lag:
            x["tau"] = y["tau"] = b["sensor"]["tau"] = 0.0
        b["amplifier"] = {"x": x, "y": y}
        if i0_y is not None:
            b["actuator"] = {"x": b["actuator"], "y": {**b["actuator"], "i0": i0_y}}
    return Machine.from_dict(d)


def test_an_amplifier_given_per_axis_with_the_same_numbers_is_the_isotropic_model():
    same = per_axis_amplifier_rig(full=False, amp_y=Machine.from_yaml(RIG).magnetic_bearings[0]
                                  .amplifier.model_dump())
    iso = Machine.from_yaml(RIG)
    assert not any(law.on_axes for law in machine_laws(same))
    assert np.array_equal(aa.eigenvalues(same, 900.0), aa.eigenvalues(iso, 900.0))
    runs = [simulate(m, 2e-5, 200, initial_offset=5e-5 - 3e-5j) for m in (same, iso)]
    assert np.array_equal(runs[0].positions, runs[1].positions)
    assert np.array_equal(runs[0].currents, runs[1].currents)


@pytest.mark.parametrize(("lag", "i0_y"), [(True, None), (False, 3.0)],
                         ids=["lags", "no lag, biased in y"])
def test_amplifiers_that_differ_in_x_and_y_match_the_real_xy_loop(lag, i0_y):
    """Spectrum at rest and at speed, the sensitivity of each axis, the unbalance ellipses
    and (without lags) the currents, forward and backward."""
    m = per_axis_amplifier_rig(lag=lag, i0_y=i0_y)
    assert all(law.on_axes for law in machine_laws(m))  # the amplifier makes the law's output
    assert_the_real_xy_loop(m)
    if not lag:  # the current of an axis is its own amplifier gain times its command
        w = 1200.0
        r = aa.unbalance_response(m, [w])
        _, _, X, reads = real_xy_unbalance(m, w)
        kx, ky = (np.array([b.axis_amplifiers[a].gain for b in m.magnetic_bearings])
                  for a in (0, 1))
        ix, iy = kx * (reads[0::2] @ X), ky * (reads[1::2] @ X)
        ip, im = (ix + 1j * iy) / 2, (ix.conj() + 1j * iy.conj()) / 2
        assert np.abs(r.current[0] - ip).max() < 1e-8 * np.abs(ip).max()
        assert np.abs(r.current_backward[0] - im).max() < 1e-8 * np.abs(ip).max()
        assert np.abs(im).max() > 1e-3 * np.abs(ip).max()


def test_the_offline_twin_with_amplifiers_that_differ_follows_the_sampled_loop_matrix():
    d = per_axis_amplifier_rig(full=False).model_dump(exclude_unset=True)
    d["gravity"], d["unbalance"] = False, []
    assert_the_twin_follows_the_sampled_loop(Machine.from_dict(d))


def test_an_amplifier_lag_on_one_axis_only_is_refused_by_the_continuous_analyses():
    m = per_axis_amplifier_rig(full=False, amp_y={"gain": 1.3, "tau": 0.0})
    with pytest.raises(MachineError, match="bearing A: its amplifier has a lag on one axis "
                                           "only"):
        aa.eigenvalues(m, 0.0)
    loop = SampledLoop(m, 2e-5)  # the twin's loop takes it: its x and y lags stay real
    z = loop.eigenvalues(0.0)
    assert z.size == loop.matrix(0.0).shape[0] and np.all(np.isfinite(z))


def test_the_modal_convergence_of_per_axis_laws_compares_real_spectra():
    m = per_axis_rig(full=False)
    conv = aa.modal_convergence(m, [4, 6, None], speed=600.0)
    full = aa.eigenvalues(m.with_model(n_modes=None), 600.0)
    assert np.all(np.min(np.abs(full[:, None] - conv.reference[None, :]), axis=0) == 0)
    change = conv.max_relative_change
    assert change[-1] == 0 and change[0] > change[1] > 0, change


# --- sensors given per axis ---------------------------------------------------------------

SENSOR_Y = {"gain": 1.2e4, "tau": 3.0e-5}  # the y sensor: more gain, a slower lag


def per_axis_sensor_rig(full: bool = True, i0_y: float | None = None, seal: bool = False,
                        sensor_y: dict = SENSOR_Y) -> Machine:
    """The rig (its PID on both axes) with another sensor on y at both bearings."""
    rig = Machine.from_yaml(RIG)
    d = (rig.with_model(guyan=False, n_modes=None) if full else rig).model_dump(
        exclude_unset=True)
    for b in d["magnetic_bearings"]:
        b["sensor"] = {"x": b["sensor"], "y": dict(sensor_y)}
        if i0_y is not None:
            b["actuator"] = {"x": b["actuator"], "y": {**b["actuator"], "i0": i0_y}}
    if seal:
        d["supports"] = [SEAL]
    return Machine.from_dict(d)


def test_a_sensor_given_per_axis_with_the_same_numbers_is_the_isotropic_model_bit_for_bit():
    iso = Machine.from_yaml(RIG)
    same = per_axis_sensor_rig(full=False, sensor_y=iso.magnetic_bearings[0].sensor.model_dump())
    assert np.array_equal(aa.eigenvalues(same, 900.0), aa.eigenvalues(iso, 900.0))
    runs = [simulate(m, 2e-5, 200, initial_offset=5e-5 - 3e-5j) for m in (same, iso)]
    assert np.array_equal(runs[0].positions, runs[1].positions)


@pytest.mark.parametrize("seal", [False, True], ids=["isotropic plant", "biased, seal"])
def test_sensors_that_differ_in_x_and_y_match_the_real_xy_loop(seal):
    assert_the_real_xy_loop(per_axis_sensor_rig(i0_y=3.0 if seal else None, seal=seal))


def test_the_twin_reads_each_axis_through_its_own_sensor():
    """Released rigidly off centre at rest, the sensor lags settled: each axis reads the
    offset, whatever its sensor's gain; the model holds the y sensor's slower lag."""
    from amb_model.twin import Twin

    m = per_axis_sensor_rig(full=False)
    offset = 4e-5 - 3e-5j
    y = Twin(m, 2e-5, initial_offset=offset).measure()
    assert y == pytest.approx([offset.real, offset.imag] * 2, rel=1e-12)


@pytest.mark.parametrize("delay", [0, 1])
@pytest.mark.parametrize("case", ["sensors", "sensors, laws, biased, seal"])
def test_the_offline_twin_with_sensors_that_differ_follows_the_sampled_loop_matrix(case, delay):
    d = per_axis_sensor_rig(full=False, i0_y=3.0 if "seal" in case else None,
                            seal="seal" in case).model_dump(exclude_unset=True)
    if "laws" in case:
        d["magnetic_bearings"][0]["controller"] = {"x": {"pid": PID}, "y": {"pid": PID_Y}}
    d["gravity"], d["unbalance"] = False, []
    assert_the_twin_follows_the_sampled_loop(Machine.from_dict(d), delay)


def test_a_sensor_lag_on_one_axis_only_is_refused():
    m = per_axis_sensor_rig(full=False, sensor_y={"gain": 1.2e4, "tau": 0.0})
    with pytest.raises(MachineError, match="bearing A: its sensor has a lag on one axis only"):
        aa.eigenvalues(m, 0.0)
    with pytest.raises(MachineError, match="bearing A: its sensor has a lag on one axis only"):
        simulate(m, 2e-5, 10)


def test_sensors_without_lag_that_differ_reach_the_currents_as_in_the_real_xy_loop():
    """Sensors and amplifiers without lag, another sensor gain on y: the sensor's own
    difference term (its D) reaches the amplifier input and the current at once."""
    m = per_axis_sensor_rig(sensor_y={"gain": 1.3e4, "tau": 0.0}, i0_y=3.0)
    d = m.model_dump(exclude_unset=True)
    for b in d["magnetic_bearings"]:
        b["sensor"]["x"]["tau"] = b["amplifier"]["tau"] = 0.0
    m = Machine.from_dict(d)
    assert np.abs(closed_loop(m, anisotropic=True).C_current_conj).max() > 0
    assert_the_real_xy_loop(m)
    w = 1200.0
    r = aa.unbalance_response(m, [w])
    _, _, X, reads = real_xy_unbalance(m, w)
    ka = np.array([b.amplifier.gain for b in m.magnetic_bearings])
    ix, iy = ka * (reads[0::2] @ X), ka * (reads[1::2] @ X)
    ip, im = (ix + 1j * iy) / 2, (ix.conj() + 1j * iy.conj()) / 2
    assert np.abs(r.current[0] - ip).max() < 1e-8 * np.abs(ip).max()
    assert np.abs(r.current_backward[0] - im).max() < 1e-8 * np.abs(ip).max()
    assert_the_twin_follows_the_sampled_loop(
        Machine.from_dict({**d, "gravity": False, "unbalance": []}), delay=1)


def test_a_machine_with_per_axis_sensors_is_named_by_the_views_and_checked_on_both_axes():
    """The design views refuse it naming the sensors (they would drop the conj terms); the
    sensitivity verdicts check both axes; the file reads back."""
    from amb_analysis.sensitivity import sensitivity_axes
    from amb_model.plant import anisotropic_parts

    m = per_axis_sensor_rig(full=False)
    paths = [f"magnetic_bearings[{j}].sensor" for j in (0, 1)]
    assert anisotropic_parts(m) == paths and sensitivity_axes(m) == ("x", "y")
    with pytest.raises(MachineError, match=r"^magnetic_bearings\[0\].sensor, "
                                           r"magnetic_bearings\[1\].sensor: sensors, laws or "
                                           "amplifiers that differ"):
        aa.loop_transfer(m, "A", [10.0, 100.0])
    with pytest.raises(MachineError, match=r"magnetic_bearings\[0\].sensor"):
        aa.compliance(m, np.linspace(1.0, 100.0, 5))
    amp = per_axis_amplifier_rig(full=False)
    assert anisotropic_parts(amp) == [f"magnetic_bearings[{j}].amplifier" for j in (0, 1)]
    for machine in (m, amp):
        assert Machine.from_dict(machine.model_dump(exclude_unset=True)) == machine
