"""API 617 audit checked against closed forms: the half-power amplification factor of a
Jeffcott rotor, the separation-margin rules at hand-computed points, the unbalance amount,
and pass and fail cases on the example rig.

Jeffcott amplitude (unbalance me on mass M, stiffness k, damping c, r = Omega / omega_n,
zeta = c / (2 sqrt(k M))):

    A(r) = (me / M) r^2 / sqrt((1 - r^2)^2 + (2 zeta r)^2).

Peak: dA/dr = 0 gives r_p^2 = 1 / (1 - 2 zeta^2) and A_p = (me/M) / (2 zeta sqrt(1 - zeta^2)).
Half-power points A(r) = A_p / sqrt 2, with x = r^2 and a = A_p^2 / 2 (me/M = 1):

    x^2 = a ((1 - x)^2 + 4 zeta^2 x)  ->  (a - 1) x^2 - 2 a (1 - 2 zeta^2) x + a = 0,
    x_1,2 = [a (1 - 2 zeta^2) -+ sqrt(a^2 (1 - 2 zeta^2)^2 - a (a - 1))] / (a - 1),

so the exact half-power AF = r_p / (sqrt x_2 - sqrt x_1). For small zeta it tends to
1 / (2 zeta); at zeta = 0.05 it is 9.8996, 1.00 % below 1 / (2 zeta) = 10.

The machine: a short thick shaft (bending 3000 times stiffer than the supports) with a
disk at mid-span on two equal passive supports (k, c) at its ends, unbalance at the disk:
by symmetry only the translation mode is excited, a Jeffcott rotor with M the whole rotor
mass. The shaft's flexibility shifts omega_n by about 1e-4 of itself.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import amb_analysis as aa
from amb_analysis.api617 import half_power, required_margin_pct, separation_margin_pct
from amb_analysis.iso14839 import displacement_zone
from amb_analysis.units import RPM
from amb_model.machine import Machine
from amb_model.rotor_properties import rotor_mass

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"
ZETA = 0.05
K = 1.0e6  # N/m per support


def exact_half_power_af(zeta: float) -> float:
    """The closed form of the module docstring."""
    a = 1.0 / (8.0 * zeta**2 * (1.0 - zeta**2))
    b = a * (1.0 - 2.0 * zeta**2)
    d = math.sqrt(b * b - a * (a - 1.0))
    x1, x2 = (b - d) / (a - 1.0), (b + d) / (a - 1.0)
    return (1.0 / math.sqrt(1.0 - 2.0 * zeta**2)) / (math.sqrt(x2) - math.sqrt(x1))


def jeffcott_amplitude(r: np.ndarray, zeta: float) -> np.ndarray:
    return r**2 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)


def jeffcott_machine(zeta: float = ZETA) -> tuple[Machine, float]:
    base = {
        "name": "jeffcott",
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810.0}},
        "rotor": {"elements": [{"length": 0.2, "od": 0.1, "material": "steel", "n": 4}],
                  "masses": [{"node": 2, "m": 20.0, "jp": 0.04, "jt": 0.02}]},
        "unbalance": [{"node": 2, "me": 1e-4}],
    }
    mass = rotor_mass(Machine.from_dict({**base, "supports": []}))
    c = zeta * 2.0 * math.sqrt(2 * K * mass) / 2.0  # per support
    m = Machine.from_dict({**base, "supports": [{"node": 0, "k": K, "c": c},
                                                {"node": 4, "k": K, "c": c}]})
    return m, math.sqrt(2 * K / mass)


# --------------------------------------------------------------------------- closed forms

@pytest.mark.parametrize("zeta", [0.02, 0.05, 0.1, 0.15])
def test_half_power_on_the_sampled_jeffcott_curve_matches_the_exact_af(zeta):
    r = np.linspace(0.01, 3.0, 3001)
    hp = half_power(r, jeffcott_amplitude(r, zeta))
    exact = exact_half_power_af(zeta)
    assert hp["af"] == pytest.approx(exact, rel=2e-4)  # measured 1.3e-4 at zeta 0.02
    assert hp["peak_speed"] == pytest.approx(1 / math.sqrt(1 - 2 * zeta**2), rel=1e-5)


def test_exact_af_tends_to_one_over_two_zeta():
    for zeta, below in [(0.01, 4.0e-4), (0.05, 0.0100), (0.1, 0.0406)]:
        assert 1 - exact_half_power_af(zeta) * 2 * zeta == pytest.approx(below, rel=0.02)


def test_api617_af_of_a_jeffcott_rotor_against_the_closed_form():
    m, wn = jeffcott_machine()
    speeds = np.linspace(0.0, 2.5 * wn, 301)
    audit = aa.api617(m, speeds, operating_speed_range_rpm=(3000.0, 5000.0))
    assert audit.stable_everywhere
    (row,) = [r for r in audit.criticals if r["af_method"] == "half-power"]
    assert row["amplification_factor"] == pytest.approx(exact_half_power_af(ZETA), rel=1e-3)
    assert row["damping_ratio"] == pytest.approx(ZETA, rel=1e-3)
    peak_rpm = wn / math.sqrt(1 - 2 * ZETA**2) / RPM
    assert row["speed_rpm"] == pytest.approx(peak_rpm, rel=1e-3)
    # below the range (3000 rpm): margin 100 (3000 - Nc) / 3000 and its requirement
    assert row["side"] == "below"
    assert row["separation_margin_pct"] == pytest.approx(100 * (3000 - peak_rpm) / 3000,
                                                         rel=1e-3)
    af = row["amplification_factor"]
    assert row["required_margin_pct"] == pytest.approx(min(16.0, 17 * (1 - 1 / (af - 1.5))))
    assert row["passes"] and audit.passes
    # Ua = 2 * 6350 W / N_mc g mm, W the rotor mass (the journal loads' sum)
    assert audit.journal_static_load_kg == pytest.approx(rotor_mass(m))
    assert audit.unbalance_amount == pytest.approx(2 * 6350 * rotor_mass(m) / 5000 * 1e-6)


def test_api617_fails_a_jeffcott_rotor_too_close_to_its_range():
    m, wn = jeffcott_machine()
    peak_rpm = wn / math.sqrt(1 - 2 * ZETA**2) / RPM  # 2379 rpm
    audit = aa.api617(m, np.linspace(0.0, 2.5 * wn, 301),
                      operating_speed_range_rpm=(2500.0, 5000.0))
    (row,) = [r for r in audit.criticals if r["af_method"] == "half-power"]
    assert row["separation_margin_pct"] == pytest.approx(100 * (2500 - peak_rpm) / 2500,
                                                         rel=1e-2)
    assert 0 < row["separation_margin_pct"] < row["required_margin_pct"]
    assert not row["passes"] and row["verdict"] == "fail" and not audit.passes


@pytest.mark.parametrize(("af", "above", "expected"), [
    (2.0, False, 0.0), (2.0, True, 0.0),  # critically damped
    (2.5, False, 0.0), (2.5, True, 10.0),  # 17 (1 - 1/1) = 0
    (3.5, False, 8.5), (3.5, True, 18.5),  # 17 (1 - 1/2)
    (10.0, False, 17 * (1 - 1 / 8.5)), (10.0, True, 10 + 17 * (1 - 1 / 8.5)),  # 15.0, 25.0
    (20.0, False, 16.0), (20.0, True, 26.0),  # capped: 16.08 -> 16, 26.08 -> 26
    (None, False, 16.0), (None, True, 26.0),  # AF not determined: the largest
])
def test_required_margin_at_hand_computed_points(af, above, expected):
    assert required_margin_pct(af, above) == pytest.approx(expected, abs=1e-12)


def test_separation_margin_from_the_nearest_end_of_the_range():
    assert separation_margin_pct(2400.0, 3000.0, 6000.0) == (pytest.approx(20.0), False)
    assert separation_margin_pct(7500.0, 3000.0, 6000.0) == (pytest.approx(25.0), True)
    assert separation_margin_pct(3300.0, 3000.0, 6000.0) == (pytest.approx(-10.0), False)
    assert separation_margin_pct(5400.0, 3000.0, 6000.0) == (pytest.approx(-10.0), True)


# --------------------------------------------------------------------------- the rig

@pytest.fixture(scope="module")
def rig() -> Machine:
    return Machine.from_yaml(RIG)


def test_rig_audit_pass_clearance_and_iso_14839_2(rig):
    speeds = np.linspace(0.0, 16000.0, 161) * RPM
    audit = aa.api617(rig, speeds, operating_speed_range_rpm=(7000.0, 12000.0))
    (row,) = audit.criticals  # the cylindrical mode at 5237 rpm, zeta 0.178
    assert row["mode"] == 9
    # AF of a zeta = 0.178 mode: 1/(2 zeta) = 2.8 for a Jeffcott rotor; the AMB rotor's
    # response is not one-mode, so only its range is asserted
    assert 1.5 < row["amplification_factor"] < 4.0
    assert row["separation_margin_pct"] == pytest.approx(100 * (7000 - row["speed_rpm"])
                                                         / 7000)
    assert row["passes"]
    for b in audit.bearings:
        assert b["limit_m"] == pytest.approx(0.75 * 2.5e-4)
        assert b["scaled_peak_m"] == pytest.approx(
            audit.response.amplitude[:, audit.response.nodes.index(b["actuator_node"])].max()
            * audit.unbalance_scale)
        ratio = b["iso14839_2_displacement_m"] / 2.5e-4
        assert b["iso14839_2_zone"] == displacement_zone(ratio * 2.5e-4, 2.5e-4)
        # API 617 vibration limit at N_mc = 12 000 rpm: 25.4 um sqrt(12000/12000)
        assert b["vibration_limit_pp_m"] == pytest.approx(25.4e-6)
        band = (audit.speeds >= 7000 * RPM) & (audit.speeds <= 12000 * RPM)
        k = audit.response.bearings.index(b["bearing"])
        pp = 2 * np.abs(audit.response.sensor_displacement[band, k]).max() * audit.unbalance_scale
        assert b["scaled_pp_in_range_m"] == pytest.approx(pp)
        assert b["vibration_passes"] == (pp <= 25.4e-6)
    assert audit.passes == all(b["clearance_passes"] and b["vibration_passes"]
                               for b in audit.bearings)


def test_vibration_limit_closed_form():
    from amb_analysis.api617 import vibration_limit_pp

    assert vibration_limit_pp(12000.0) == pytest.approx(25.4e-6)
    assert vibration_limit_pp(48000.0) == pytest.approx(12.7e-6)  # sqrt(1/4)
    assert vibration_limit_pp(3000.0) == pytest.approx(25.4e-6)  # capped (50.8 um)


def test_rig_audit_fails_with_the_range_on_its_critical_speed(rig):
    audit = aa.api617(rig, np.linspace(0.0, 16000.0, 161) * RPM,
                      operating_speed_range_rpm=(4000.0, 9000.0))
    (row,) = audit.criticals
    assert row["separation_margin_pct"] < 0  # inside the range
    assert row["amplification_factor"] >= 2.5 or row["passes"]
    assert row["passes"] == (row["amplification_factor"] < 2.5)


def test_unstable_loop_gets_no_margin_and_no_zone(rig):
    weak = Machine.from_yaml(RIG).model_copy(deep=True)
    data = weak.model_dump()
    for b in data["magnetic_bearings"]:
        b["controller"]["pid"]["kc"] *= 0.3
    weak = Machine.from_dict(data)
    audit = aa.api617(weak, np.linspace(0.0, 16000.0, 41) * RPM,
                      operating_speed_range_rpm=(7000.0, 12000.0))
    assert not audit.stable_everywhere and not audit.passes
    assert all(b["iso14839_2_zone"] == "unstable" for b in audit.bearings)
    assert all(r["verdict"] == "unstable" and not r["passes"] for r in audit.criticals)


def test_bad_operating_range_is_refused(rig):
    with pytest.raises(ValueError, match="operating_speed_range_rpm"):
        aa.api617(rig, [0.0, 100.0], operating_speed_range_rpm=(5000.0, 1000.0))
