"""Laws over several bearings (``controllers``): translation/tilt ("COG") control.

References:
- a rigid rotor on two collocated AMBs, symmetric about its centre of mass, under COG
  control: at rest the cylindrical and conical loops separate, and each is a quartic
  written here from the equations of motion (derived below); at speed the conical one
  gains the gyroscopic term;
- with the same PID in both channels (``Q P = I``), the COG law is the per-bearing PID: the
  rig's spectrum to round-off;
- a state-space law written by hand for a PID gives the PID's roots; the root locus scales
  every channel like the gain;
- the sampled MIMO loop tends to the continuous one as dt -> 0, and the offline twin (the
  cores the nodes run) follows the sampled-loop matrix sample for sample, on the rig of
  ``config/machines/rig_cog_control.yaml`` (gravity-biased actuators: the model of
  ``[q, conj(q)]``).

Derivation (rigid rotor, mass m, transverse inertia It and polar inertia Ip about the
centre, bearings at z = -a and +a, sensor at the actuator; complex coordinates
``q = x + j y``). Bearing displacements ``q_A = q - a t``, ``q_B = q + a t`` (t the tilt,
``q_B - q_A = 2 a t``). The input matrix ``[[1/2, 1/2], [-1/2, 1/2]]`` reads the sensor
voltages ``g q_A``, ``g q_B`` as ``g q`` (translation) and ``g a t`` (tilt); the channels
give ``u_t = C_t(s) g q`` and ``u_r = C_r(s) g a t``; the output matrix
``[[1, -1], [1, 1]]`` commands ``v_A = u_t - u_r``, ``v_B = u_t + u_r``; the forces are
``f = ks q - ki ka v`` (eq. 7). Their sum and their moment about the centre:

    m s^2 q = 2 ks q - 2 ki ka g C_t(s) q
    (It s^2 - j Omega Ip s) t = 2 a^2 ks t - 2 a^2 ki ka g C_r(s) t

so with ``K = ki ka g`` and ``C(s) = kc N(s) / D(s)`` (eq. 11: ``N = s ti (s tau_d + 1) +
(s tau_d + 1) + s^2 ti td``, ``D = s ti (s tau_d + 1)``) the two quartics

    (m s^2 - 2 ks) D(s) + 2 K kc_t N_t(s) = 0
    (It s^2 - j Omega Ip s - 2 a^2 ks) D(s) + 2 a^2 K kc_r N_r(s) = 0.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_anisotropic_sampled import sampled_matrix_positions

import amb_analysis as aa
from amb_analysis.sampled_loop import SampledLoop
from amb_analysis.simulate import simulate
from amb_model.machine import Machine

COG_RIG = Path(__file__).parents[2] / "config" / "machines" / "rig_cog_control.yaml"
PER_BEARING_RIG = COG_RIG.with_name("rig_two_bearing.yaml")

A_HALF = 0.15  # m, bearing to centre
M_DISK, JT_DISK, JP_DISK, M_END = 4.0, 0.02, 0.03, 0.5  # kg, kg m^2, kg m^2, kg
OD, RHO = 0.05, 1.0e-4  # m, kg/m^3: a massless shaft (its 6e-8 kg are counted below)
KI, KS, GAIN, KA = 100.0, 2.0e5, 1.0e4, 1.0  # N/A, N/m, V/m, A/V
TRANSLATION = {"kc": 1.2, "ti": 0.2, "td": 8.0e-4, "tau_d": 1.0e-4}
TILT = {"kc": 2.0, "ti": 0.3, "td": 5.0e-4, "tau_d": 1.0e-4}


def cog_law(axis: str, translation: dict, tilt: dict) -> dict:
    return {"name": f"cog_{axis}", "inputs": [f"A.{axis}", f"B.{axis}"],
            "outputs": [f"A.{axis}", f"B.{axis}"],
            "input_matrix": [[0.5, 0.5], [-0.5, 0.5]],
            "channels": [{"pid": translation}, {"pid": tilt}],
            "output_matrix": [[1.0, -1.0], [1.0, 1.0]]}


def rigid_rotor(translation: dict = TRANSLATION, tilt: dict = TILT) -> Machine:
    bearing = {"actuator": {"ki": KI, "ks": KS}, "sensor": {"gain": GAIN, "tau": 0.0},
               "amplifier": {"gain": KA, "tau": 0.0}}
    return Machine.from_dict({
        "name": "rigid_cog",
        "materials": {"light_steel": {"E": 2.11e11, "nu": 0.3, "rho": RHO}},
        "rotor": {"elements": [{"length": A_HALF, "od": OD, "material": "light_steel"}] * 2,
                  "masses": [{"node": 0, "m": M_END}, {"node": 2, "m": M_END},
                             {"node": 1, "m": M_DISK, "jp": JP_DISK, "jt": JT_DISK}]},
        "magnetic_bearings": [{"name": "A", "actuator_node": 0, "sensor_node": 0, **bearing},
                              {"name": "B", "actuator_node": 2, "sensor_node": 2, **bearing}],
        "controllers": [cog_law(a, translation, tilt) for a in "xy"],
        "model": {"guyan": True, "n_modes": 2},  # the two rigid-body modes, exactly
    })


def pid_polynomials(p: dict) -> tuple[np.ndarray, np.ndarray]:
    """N(s), D(s) of eq. 11 (highest power first) with C(s) = kc N / D."""
    ti, td, tau = p["ti"], p["td"], p["tau_d"]
    N = np.polyadd(np.polyadd(np.polymul([ti, 0.0], [tau, 1.0]), [tau, 1.0]), [ti * td, 0, 0])
    return N, np.polymul([ti, 0.0], [tau, 1.0])


def rigid_rotor_constants() -> tuple[float, float, float, float]:
    """Mass m [kg], transverse and polar inertia It, Ip about the centre [kg m^2] (the
    shaft's own included) and the loop gain K = ki ka g [N/m] of :func:`rigid_rotor`."""
    length = 2 * A_HALF
    m_shaft = RHO * np.pi * OD**2 / 4 * length
    r2 = (OD / 2) ** 2
    m = M_DISK + 2 * M_END + m_shaft
    It = JT_DISK + 2 * M_END * A_HALF**2 + m_shaft * (length**2 / 12 + r2 / 4)
    Ip = JP_DISK + m_shaft * r2 / 2
    return m, It, Ip, KI * KA * GAIN


def closed_form_roots(speed: float, translation: dict = TRANSLATION,
                      tilt: dict = TILT) -> np.ndarray:
    """The roots of the cylindrical and the conical quartic (module docstring)."""
    m, It, Ip, K = rigid_rotor_constants()
    Nt, Dt = pid_polynomials(translation)
    Nr, Dr = pid_polynomials(tilt)
    cyl = np.polyadd(np.polymul([m, 0.0, -2 * KS], Dt), 2 * K * translation["kc"] * Nt)
    con = np.polyadd(np.polymul([It, -1j * speed * Ip, -2 * A_HALF**2 * KS], Dr),
                     2 * A_HALF**2 * K * tilt["kc"] * Nr)
    return np.concatenate([np.roots(cyl), np.roots(con)])


def matched_error(got: np.ndarray, ref: np.ndarray) -> float:
    """Largest distance from a reference root to the nearest computed one, relative to
    |root| (both sets the same size: each reference root must be there)."""
    assert got.size == ref.size, (got.size, ref.size)
    return max(np.min(np.abs(got - r)) / abs(r) for r in ref)


@pytest.mark.parametrize("speed", [0.0, 1500.0])
def test_cog_control_of_a_rigid_rotor_gives_the_cylindrical_and_conical_quartics(speed):
    s = aa.eigenvalues(rigid_rotor(), speed)
    ref = closed_form_roots(speed)
    assert np.all(ref.real < 0)  # a stable design: the comparison is of a real loop
    # measured 2.6e-14 at rest, 2.7e-14 at 1500 rad/s
    assert matched_error(s, ref) < 1e-9
    if speed:  # the gyroscopic term splits the conical pair: forward up, backward down
        rest = closed_form_roots(0.0)
        conical = lambda r: r[4:][np.argsort(np.abs(r[4:].imag))][-2:]  # noqa: E731
        assert conical(ref).imag.max() > conical(rest).imag.max()


def test_the_cylindrical_and_conical_loops_separate_at_rest():
    """Changing the tilt channel leaves the cylindrical roots where they were."""
    base = aa.eigenvalues(rigid_rotor(), 0.0)
    softer = aa.eigenvalues(rigid_rotor(tilt={**TILT, "kc": 1.5}), 0.0)
    roots = closed_form_roots(0.0)
    for r in roots[:4]:  # cylindrical: in both spectra
        assert np.min(np.abs(base - r)) < 1e-9 * abs(r)
        assert np.min(np.abs(softer - r)) < 1e-9 * abs(r)
    moved = [np.min(np.abs(softer - r)) / abs(r) for r in roots[4:]]  # conical: moved
    assert min(moved) > 1e-3


def rig_dict() -> dict:
    return Machine.from_yaml(COG_RIG).model_dump(exclude_unset=True)


def test_the_same_pid_in_both_channels_is_the_per_bearing_pid():
    """With the per-bearing rig's actuators (the same in x and y) and its PID in both
    channels."""
    d = rig_dict()
    per_bearing = Machine.from_yaml(PER_BEARING_RIG)
    pid = per_bearing.magnetic_bearings[0].controller.pid.model_dump()
    for law in d["controllers"]:
        law["channels"] = [{"pid": pid}, {"pid": pid}]
    for b, ref in zip(d["magnetic_bearings"], per_bearing.magnetic_bearings, strict=True):
        b["actuator"] = ref.actuator.model_dump()
    same = Machine.from_dict(d)
    for speed in (0.0, 1200.0):
        got, ref = aa.eigenvalues(same, speed), aa.eigenvalues(per_bearing, speed)
        assert matched_error(got, ref) < 1e-11  # measured 4e-14


def test_a_state_space_law_written_for_a_pid_gives_the_pid_roots():
    """``C(s) = kc (1 + 1/(s ti) + s td/(s tau_d + 1))`` by hand: an integrator state and a
    derivative-filter state, ``y = kc (1 + td/tau_d) u + kc/ti w1 - kc td/tau_d w2``."""
    per_bearing = Machine.from_yaml(PER_BEARING_RIG)
    d = per_bearing.model_dump(exclude_unset=True)
    laws = []
    for b in d["magnetic_bearings"]:
        p = b.pop("controller")["pid"]
        kc, ti, td, tau = p["kc"], p["ti"], p["td"], p["tau_d"]
        ss = {"A": [[0.0, 0.0], [0.0, -1.0 / tau]], "B": [[1.0], [1.0 / tau]],
              "C": [[kc / ti, -kc * td / tau]], "D": [[kc * (1 + td / tau)]]}
        laws += [{"name": f"ss_{b['name']}_{a}", "inputs": [f"{b['name']}.{a}"],
                  "outputs": [f"{b['name']}.{a}"], "state_space": ss} for a in "xy"]
    d["controllers"] = laws
    by_hand = Machine.from_dict(d)
    for speed in (0.0, 1200.0):
        got, ref = aa.eigenvalues(by_hand, speed), aa.eigenvalues(per_bearing, speed)
        assert matched_error(got, ref) < 1e-9  # measured 1e-13


def test_the_root_locus_scales_every_channel_of_a_mimo_law():
    cog = Machine.from_yaml(COG_RIG)
    d = rig_dict()
    for law in d["controllers"]:
        for ch in law["channels"]:
            ch["pid"]["kc"] *= 0.7
    scaled = Machine.from_dict(d)
    locus = aa.root_locus(cog, 0.0, [0.7, 1.0])
    # the actuators differ in x and y: the locus keeps each oscillating mode once (Im s > 0)
    for got, machine in zip(locus.eigenvalues, (scaled, cog), strict=True):
        want = aa.eigenvalues(machine, 0.0)
        assert matched_error(got[got.imag > 1.0], want[want.imag > 1.0]) < 1e-9


def test_the_sampled_mimo_loop_tends_to_the_continuous_loop_as_dt_goes_to_zero():
    m = Machine.from_yaml(COG_RIG)
    s = aa.eigenvalues(m, 600.0)
    slow = s[(np.abs(s) < 3e3) & (s.imag > 1.0)]  # the rigid-body modes and the loop's own

    def error(dt: float) -> float:
        d = SampledLoop(m, dt).eigenvalues(600.0)
        return max(np.min(np.abs(d - w)) / abs(w) for w in slow)

    e1, e2 = error(2e-5), error(5e-6)
    assert e2 < e1 / 3  # first order at least: measured 9.8e-3 at 2e-5 s, 2.4e-3 at 5e-6 s
    assert e2 < 5e-3


def test_the_offline_twin_with_a_mimo_law_follows_the_sampled_loop_matrix():
    """The twin core and the controller bank (what the nodes run, linear law, answers in
    the same sample) against the transition matrix of the sampled loop."""
    d = rig_dict()
    d["gravity"], d["unbalance"] = False, []  # T is homogeneous
    m = Machine.from_dict(d)
    dt, steps, offset = 2e-5, 400, 2e-5 - 1e-5j
    sim = simulate(m, dt, steps, initial_offset=offset)
    ref = sampled_matrix_positions(m, dt, steps, offset)  # of [state, conj(state)]
    assert sim.positions.shape == ref.shape
    assert np.max(np.abs(sim.positions - ref)) < 1e-9 * np.max(np.abs(ref))
    assert np.abs(ref[-1]).max() < 0.5 * np.abs(ref[0]).max()  # it levitates: the offset decays


def test_the_cog_rig_is_stable_where_its_file_says():
    m = Machine.from_yaml(COG_RIG)
    speeds = np.linspace(0.0, 20000 * np.pi / 30, 9)
    assert max(aa.eigenvalues(m, w).real.max() for w in speeds) < 0
    assert aa.discrete_eigenvalues(m, 0.0, m.twin.dt).real.max() < 0
    f = np.geomspace(1.0, 5000.0, 2000)
    for axis, peak in (("x", 3.30), ("y", 3.36)):
        s = aa.sensitivity(m, "A", f, axis=axis)
        assert s.zone == "B" and s.peak == pytest.approx(peak, abs=0.01)


def test_the_analyses_of_one_bearing_alone_refuse_a_bearing_of_a_mimo_law():
    from amb_model.machine import MachineError

    m = rigid_rotor()
    with pytest.raises(MachineError, match="loop_transfer: bearing A is driven by an entry of "
                                           "controllers"):
        aa.loop_transfer(m, "A", [10.0, 100.0])
    with pytest.raises(MachineError, match="critical speed map: bearing A is driven by an "
                                           "entry of controllers"):
        aa.critical_speed_map(m, [1e5, 1e6])
    assert aa.sensitivity(m, "A", [10.0, 100.0]).S.shape == (2,)  # this one works
