"""What the twin core guarantees whatever it is fed: the amplifier limit in both actuator
laws, a contact law that stays finite and holds the rotor near the clearance against a
divergent loop, the fault on a runaway or non-finite state, honest reports without a
clearance, the machine file's twin.dt and the start-up verdict of the sampled loop."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from amb_analysis.simulate import make_pair, simulate
from amb_analysis.startup_check import largest_stable_dt, loop_verdict
from amb_model.machine import Machine, MachineError
from amb_model.twin import (
    AUX_MAX_PENETRATION,
    RUNAWAY_ABSOLUTE,
    RUNAWAY_FACTOR,
    RUNAWAY_GAP_SHARE,
    Twin,
    runaway_bounds,
)

ROOT = Path(__file__).parents[2]
TEST_MACHINE = ROOT / "tests" / "integration" / "twin_machine.yaml"
RIG = ROOT / "config" / "machines" / "rig_two_bearing.yaml"


@pytest.fixture(scope="module")
def machine():
    return Machine.from_yaml(TEST_MACHINE)


@pytest.fixture(scope="module")
def rig():
    return Machine.from_yaml(RIG)


def _without_clearance(coefficients: bool = False) -> Machine:
    d = yaml.safe_load(TEST_MACHINE.read_text())
    for b in d["magnetic_bearings"]:
        del b["clearance"]
        if coefficients:
            b["actuator"] = {"ki": 80.0, "ks": 3.2e5}
    return Machine.from_dict(d)


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_both_actuator_laws_apply_the_amplifier_limit_to_the_held_current(machine, law):
    lim = machine.magnetic_bearings[0].actuator.max_current
    a = Twin(machine, 1e-4, actuator_law=law, initial_offset=5e-5)
    b = Twin(machine, 1e-4, actuator_law=law, initial_offset=5e-5)
    c = Twin(machine, 1e-4, actuator_law=law, initial_offset=5e-5)
    a.step(np.array([1e300, -1e300, 50.0, -lim]))
    b.step(np.array([lim, -lim, lim, -lim]))
    c.step(np.array([0.9 * lim, -lim, lim, -lim]))
    np.testing.assert_array_equal(a.plant.x, b.plant.x)
    assert not np.array_equal(b.plant.x, c.plant.x)  # below the limit the current acts
    with pytest.raises(ValueError, match="currents: must be finite"):
        a.step(np.array([math.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="currents: must be finite"):
        a.step(np.array([math.inf, 0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(a.plant.x, b.plant.x)  # a refused step changes nothing


def test_the_controller_bank_clamps_its_output_to_max_current(machine):
    _, bank = make_pair(machine, 1e-4)
    lim = machine.magnetic_bearings[0].actuator.max_current
    u = bank.step(np.array([1.0, -1.0, 1e3, 0.0]))  # metres: far beyond anything physical
    assert np.abs(u).max() == lim and np.isfinite(u).all()


def test_a_divergent_loop_is_held_finite_near_the_clearance_by_the_auxiliary_bearings(rig):
    """The controller's currents with the wrong sign (x10) push the rotor out as hard as
    the amplifier allows; the contact force, limited at AUX_MAX_PENETRATION of the
    clearance, holds it there: finite, no runaway, touchdown reported."""
    twin, bank = make_pair(rig, 2e-5)
    clearance = np.array([b.clearance for b in rig.magnetic_bearings])
    worst = 0.0
    for _ in range(20000):
        twin.step(-10.0 * bank.step(twin.measure()))
        assert not twin.fault, twin.fault
        worst = max(worst, float((np.abs(twin.gap_displacements()) / clearance).max()))
    assert np.isfinite(twin.plant.x).all()
    rep = twin.report()["bearings"]
    assert all(b["touchdown"] and b["zone"] == "D" for b in rep)
    # pressed against the clearance, the penetration below where the spring saturates
    assert 1.0 < worst < 1.0 + AUX_MAX_PENETRATION, worst
    print(f"divergent loop: max |z| / clearance = {worst:.4f}")


def test_the_contact_force_stays_finite_at_any_penetration(rig):
    twin = Twin(rig, 2e-5)
    twin.plant.x = twin.plant.x * 0 + 1e200  # absurd state: an enormous penetration
    z = twin.gap_displacements()
    f = twin._contact_force(z, np.abs(z))
    assert np.isfinite(f).all()
    assert np.all(np.abs(f) <= twin._f_aux_max * (1 + 1e-12))


def test_an_unlimited_drive_is_a_runaway_fault_and_reset_recovers():
    m = _without_clearance()
    d = yaml.safe_load(TEST_MACHINE.read_text())
    for b in d["magnetic_bearings"]:
        del b["actuator"]["max_current"]
    unlimited = Machine.from_dict(d)
    twin = Twin(unlimited, 1e-4)
    twin.step(np.array([1e300, 0.0, 0.0, 0.0]))
    assert twin.fault.startswith("runaway: bearing A displaced") or "non-finite" in twin.fault
    assert "at sample 1" in twin.fault
    with pytest.raises(RuntimeError, match="reset it first"):
        twin.step(np.zeros(4))
    twin.reset()
    assert twin.fault == "" and twin.k == 0
    twin.step(np.zeros(4))
    # without a clearance the bound is a share of the actuator air gap c
    assert runaway_bounds(m).tolist() == [RUNAWAY_GAP_SHARE * 5e-4] * 2
    assert runaway_bounds(_without_clearance(coefficients=True)).tolist() == \
        [RUNAWAY_ABSOLUTE] * 2
    assert runaway_bounds(Machine.from_yaml(TEST_MACHINE)).tolist() == \
        [RUNAWAY_FACTOR * 2.5e-4] * 2
    # per axis, one actuator with its air gap and one by coefficients: the known gap
    d = yaml.safe_load(TEST_MACHINE.read_text())
    for b in d["magnetic_bearings"]:
        del b["clearance"]
        b["actuator"] = {"x": {"K": 2.5e-6, "i0": 2.0, "c": 4.0e-4},
                         "y": {"ki": 80.0, "ks": 3.2e5}}
    assert runaway_bounds(Machine.from_dict(d)).tolist() == [RUNAWAY_GAP_SHARE * 4e-4] * 2


def test_without_a_clearance_the_report_says_so_and_a_dropped_rotor_faults_at_the_bound():
    m = _without_clearance()
    twin = Twin(m, 1e-4)
    rep = twin.report()["bearings"][0]
    assert rep["clearance"] == "none" and "zone" not in rep and "clearance_use" not in rep
    assert rep["runaway_bound_m"] == RUNAWAY_GAP_SHARE * 5e-4
    for _ in range(20000):  # no control: gravity and the negative stiffness drop it
        twin.step(np.zeros(4))
        if twin.fault:
            break
    assert "beyond the runaway bound 0.00025 m (no clearance given)" in twin.fault, twin.fault
    assert np.isfinite(twin.plant.x).all()
    rep = twin.report()["bearings"]
    assert all(math.isfinite(b["displacement_m"]) for b in rep)


def test_machine_file_twin_dt(rig):
    assert rig.twin.dt == 2e-5
    d = yaml.safe_load(TEST_MACHINE.read_text())
    assert Machine.from_dict(d).twin.dt == 1e-4
    del d["twin"]
    assert Machine.from_dict(d).twin.dt is None
    for bad, why in ((0.0, "twin.dt: must be >= 1e-07, got 0.0"),
                     (-1e-4, "twin.dt: must be >= 1e-07"),
                     (math.inf, "twin.dt"), ("fast", "twin.dt")):
        with pytest.raises(MachineError, match=why):
            Machine.from_dict({**d, "twin": {"dt": bad}})
    with pytest.raises(MachineError, match="twin.period: unknown key"):
        Machine.from_dict({**d, "twin": {"period": 1e-4}})


def test_startup_verdict_of_the_rig_names_the_unstable_mode_and_the_largest_stable_dt(rig):
    bad = loop_verdict(rig, 1e-4)
    assert not bad.stable and bad.growth > 0
    assert 1300 < bad.mode_hz < 1400  # the second bending mode (spill-over, see the file)
    best = bad.largest_stable_dt
    assert 2e-5 < best < 1e-4
    # the bracket really is the stability edge, to the bisection's 1 %
    assert loop_verdict(rig, best, search=False).stable
    assert not loop_verdict(rig, best * 1.011, search=False).stable
    text = bad.sentence()
    assert "UNSTABLE at dt 0.0001 s" in text and f"{bad.mode_hz:.1f} Hz mode" in text
    assert f"largest stable dt found {best:.3g} s" in text
    good = loop_verdict(rig, rig.twin.dt, search=False)
    assert good.stable and good.growth < 0 and "stable at dt 2e-05 s" in good.sentence()
    # one sample of input delay costs stability at the rig's own period
    assert not loop_verdict(rig, 2e-5, delay_steps=1, search=False).stable
    assert largest_stable_dt(rig, 2e-5, delay_steps=1) < 2e-5


def test_the_verdicts_growth_rate_is_what_the_offline_loop_does_until_it_runs_away(rig):
    """Independent of the eigenvalues: the offline simulation of the very cores at
    dt = 1e-4 grows at the verdict's rate (peak sample-to-sample difference, where the
    1.35 kHz mode dominates once the start-up transient has decayed, over 0.1 s before
    the current saturates; 3 %), then runs away: the twin faults, nothing non-finite."""
    v = loop_verdict(rig, 1e-4, search=False)
    sim = simulate(rig, 1e-4, 11500, initial_offset=-2e-5j)
    assert np.abs(sim.currents).max() < 3.0  # still linear: below the amplifier limit
    d = np.diff(sim.positions[:, 1])
    early, late = np.abs(d[10000:10500]).max(), np.abs(d[11000:11500]).max()
    rate = math.log(late / early) / 0.1
    print(f"growth: verdict {v.growth:.3f} 1/s, offline loop {rate:.3f} 1/s")
    assert rate == pytest.approx(v.growth, rel=0.03)
    with pytest.raises(RuntimeError, match=r"runaway: bearing [AB] displaced .* beyond 2 x its "
                                           r"clearance 0.00025 m at sample \d+"):
        simulate(rig, 1e-4, 30000, initial_offset=-2e-5j)
