"""Campbell diagram: mode tracking, labels and critical speeds against closed forms.

Rigid gyroscopic rotor of docs/validation.md case 3 (Friswell et al., Example 3.5.1 data):
m = 122.7 kg, Jp = 0.6134, Jt = 2.8625 kg m^2 at mid-span, springs k = 1 MN/m at
a = +-0.25 m, shaft numerically rigid and light. Forward whirl lines meet 1x at
- cylindrical: Omega = sqrt(2 k / m) = 127.67 rad/s,
- conical: Jt w^2 - Jp Omega w - 2 k a^2 = 0 with w = Omega
  -> Omega = sqrt(2 k a^2 / (Jt - Jp)) = 235.75 rad/s.
Backward lines never meet 1x.
"""

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import amb_analysis as aa
from amb_model.machine import Machine

M, JP, JT, K, A = 122.7, 0.6134, 2.8625, 1.0e6, 0.25
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def rigid_rotor() -> Machine:
    return Machine.from_dict({
        "materials": {"rigid": {"E": 2.1e15, "nu": 0.3, "rho": 1.0}},
        "rotor": {"beam_theory": "euler_bernoulli",
                  "elements": [{"length": 0.5, "od": 0.05, "material": "rigid", "n": 2}],
                  "masses": [{"node": 1, "m": M, "jp": JP, "jt": JT}]},
        "supports": [{"node": 0, "k": K}, {"node": 2, "k": K}],
        "model": {"guyan": True, "n_modes": None},
    })


@pytest.fixture(scope="module")
def diagram(rigid_rotor):
    return aa.campbell(rigid_rotor, np.linspace(0.0, 400.0, 201))


def test_critical_speeds_are_where_forward_lines_meet_1x(diagram):
    cyl = np.sqrt(2 * K / M)  # 127.67 rad/s
    con = np.sqrt(2 * K * A**2 / (JT - JP))  # 235.75 rad/s
    assert diagram.critical_speeds == pytest.approx([cyl, con], rel=2e-4)
    assert cyl == pytest.approx(127.67, abs=0.01)


def test_tracked_conical_lines_follow_the_closed_form_at_every_speed(diagram):
    W = diagram.speeds
    fwd = (JP * W + np.sqrt((JP * W) ** 2 + 8 * JT * K * A**2)) / (2 * JT)
    bwd = (JP * W - np.sqrt((JP * W) ** 2 + 8 * JT * K * A**2)) / (2 * JT)
    whirl = diagram.whirl
    j_f = int(np.argmin(np.abs(whirl[0] - fwd[0]) + 1e9 * (whirl[-1] < 0)))
    j_b = int(np.argmin(np.abs(whirl[0] - bwd[0]) + 1e9 * (whirl[-1] > 0)))
    # one column each follows its branch over the whole sweep: no swap at any speed
    assert whirl[:, j_f] == pytest.approx(fwd, rel=1e-4)
    assert whirl[:, j_b] == pytest.approx(bwd, rel=1e-4)
    assert diagram.kind[j_f] == "forward mechanical"
    assert diagram.kind[j_b] == "backward mechanical"


def test_crossing_lines_keep_their_identity(diagram):
    """The forward conical line crosses the cylindrical pair's frequency? No: it rises from
    208.97 above 127.67; the backward conical falls through -127.67 at no speed in range, but
    the forward cylindrical (flat) and forward conical never swap columns: each column is
    smooth (no jump larger than the sweep step times the largest slope)."""
    jumps = np.abs(np.diff(diagram.whirl, axis=0))
    step = diagram.speeds[1] - diagram.speeds[0]
    low = np.abs(diagram.whirl[0]) < 1000.0
    assert np.all(jumps[:, low] < 0.5 * step)


def test_eigenvalue_at_each_critical_speed_has_whirl_equal_to_spin(rigid_rotor, diagram):
    for w in diagram.critical_speeds:
        s = aa.eigenvalues(rigid_rotor, w, closed_loop=False)
        assert np.min(np.abs(s.imag - w)) < 1e-3 * w


def test_controller_modes_are_labelled_by_their_participation():
    # one rigid mass on two identical AMB loops: the fast real poles of the sensor,
    # amplifier and derivative filter are controller modes, the whirl pairs mechanical
    m = Machine.from_dict({
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
        "rotor": {"elements": [{"length": 0.3, "od": 0.04, "material": "steel", "n": 4}],
                  "masses": [{"node": 2, "m": 5.0, "jp": 0.01, "jt": 0.02}]},
        "magnetic_bearings": [
            {"name": n, "actuator_node": a, "sensor_node": a,
             "actuator": {"ki": 80.0, "ks": 3.2e5}, "sensor": {"gain": 1e4, "tau": 3e-5},
             "amplifier": {"gain": 1.0, "tau": 1.5e-4},
             "controller": {"pid": {"kc": 1.0, "ti": 0.05, "td": 1e-3, "tau_d": 1e-4}}}
            for n, a in (("A", 0), ("B", 4))],
        "model": {"n_modes": 4},
    })
    c = aa.campbell(m, np.linspace(0, 2000, 21))
    s0 = c.eigenvalues[0]
    # sensors (-33 000), derivative filters (-12 400), amplifiers (-4 000..-4 800), integrals
    # (-35): real poles at rest, two of each (cylindrical and conical channel)
    loop_poles = np.abs(s0.imag) < 1e-3 * np.abs(s0)
    assert loop_poles.sum() == 8
    # (the conical channel's poles pick up a whirl direction from gyroscopics at speed)
    assert all(c.kind[j].endswith("controller") for j in np.flatnonzero(loop_poles))
    assert np.all(c.controller_share[:, loop_poles] > 0.6)
    whirl = (np.abs(c.eigenvalues[0].imag) > 100) & (np.abs(c.eigenvalues[0]) < 2000)
    assert whirl.sum() == 4  # cylindrical and conical, forward and backward
    assert all(c.kind[j].endswith("mechanical") for j in np.flatnonzero(whirl))
    assert c.controller_share.min() >= 0 and c.controller_share.max() <= 1


def test_a_line_meeting_1x_exactly_at_a_sweep_point_counts_once():
    speeds = np.array([0.0, 100.0, 200.0, 300.0])
    s = (np.array([150.0, 175.0, 200.0, 225.0]) * 1j - 1.0)[:, None]
    c = aa.Campbell(speeds, s, ("forward mechanical",), np.zeros((4, 1)))
    assert c.critical_speeds.tolist() == [200.0]
    shifted = aa.Campbell(speeds + 1e-3, s, ("forward mechanical",), np.zeros((4, 1)))
    assert shifted.critical_speeds == pytest.approx([200.0 + 1e-3])


def test_round_off_whirl_of_free_rigid_body_modes_is_no_critical_speed():
    free = Machine.from_dict({
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
        "rotor": {"elements": [{"length": 1.5, "od": 0.05, "material": "steel", "n": 8}]},
        "model": {"n_modes": 6}})
    c = aa.campbell(free, np.linspace(0.0, 500.0, 51))
    assert c.critical_speeds.size == 0  # the first bending mode (646 rad/s) is above 500


def test_mode_shape_correlation_tells_forward_from_backward_whirl_of_one_shape():
    from amb_analysis.tracking import _correlation_vectors

    m = Machine.from_yaml(ROOT / "config" / "machines" / "rig_two_bearing.yaml")
    loop = aa.closed_loop(m)
    s, V = scipy.linalg.eig(loop.A(1000.0))
    U = _correlation_vectors(V, s, loop.plant.n_modes, loop.scaling)
    mech = np.flatnonzero((np.abs(s.imag) > 100) & (np.abs(s.imag) < 2000))
    fwd = [j for j in mech if s[j].imag > 0]
    for j in fwd:  # its backward partner: nearest |Im s| with the other sign
        k = min((k for k in mech if s[k].imag < 0), key=lambda k: abs(abs(s[k].imag) - s[j].imag))
        assert np.abs(U[:, j].conj() @ U[:, k]) ** 2 < 0.5
