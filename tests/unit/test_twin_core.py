"""The twin's cores without ROS: the model's Twin, the controller's bank, the offline loop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from amb_analysis.simulate import make_pair, simulate
from amb_controller.channel import ControllerBank, watchdog_expired
from amb_model.actuator import pair_force
from amb_model.machine import Machine
from amb_model.twin import (
    Twin,
    clearance_zone,
    controller_laws,
    controller_settings,
    rigid_offset_state,
    speed_profile,
)

MACHINE = Path(__file__).parents[1] / "integration" / "twin_machine.yaml"


@pytest.fixture(scope="module")
def machine():
    return Machine.from_yaml(MACHINE)


def test_zones_follow_the_documented_fractions_of_the_clearance():
    assert [clearance_zone(u) for u in (0.0, 0.29, 0.3, 0.45, 0.5, 1.2)] == \
        ["A", "A", "B", "C", "D", "D"]


def test_run_up_moves_at_the_acceleration_and_stops_on_the_target():
    assert speed_profile(0.0, 100.0, 1000.0, 1e-3) == pytest.approx(1.0)
    assert speed_profile(99.5, 100.0, 1000.0, 1e-3) == 100.0
    assert speed_profile(50.0, 0.0, 1000.0, 1e-3) == pytest.approx(49.0)
    assert speed_profile(0.0, 100.0, 0.0, 1e-3) == 100.0


def test_initial_offset_is_a_rigid_translation_of_the_whole_rotor(machine):
    twin = Twin(machine, 1e-4, initial_offset=1e-4 - 2e-5j)
    z = twin.plant.node_displacements()
    assert np.allclose(z, 1e-4 - 2e-5j, rtol=1e-9, atol=1e-15)
    y = twin.measure()  # the sensor lags start settled
    assert np.allclose(y, [1e-4, -2e-5, 1e-4, -2e-5], rtol=1e-9)
    x0 = rigid_offset_state(twin.plant, 1e-4 - 2e-5j)
    assert np.array_equal(x0, twin.plant.x)


def test_input_delay_holds_each_current_for_exactly_the_given_samples(machine):
    a, b = Twin(machine, 1e-4), Twin(machine, 1e-4, input_delay_steps=2)
    u = np.array([0.1, -0.2, 0.05, 0.3])
    zero = np.zeros(4)
    b.step(u)
    b.step(zero)
    a.step(zero)
    a.step(zero)
    np.testing.assert_array_equal(a.plant.x, b.plant.x)  # nothing reached the plant yet
    a.step(u)
    b.step(zero)
    np.testing.assert_allclose(a.plant.x, b.plant.x, rtol=1e-12, atol=1e-20)


def test_nonlinear_law_applies_eq6_at_the_actuator_and_is_refused_without_K_i0_c(machine):
    lin = Twin(machine, 1e-4, initial_offset=1e-4 + 0j)
    nl = Twin(machine, 1e-4, initial_offset=1e-4 + 0j, actuator_law="nonlinear")
    i = np.array([0.5, 0.0, 0.5, 0.0])
    corr = nl._nonlinear_input(i[0::2] + 1j * i[1::2]) - (i[0::2] + 1j * i[1::2])
    act = machine.magnetic_bearings[0].actuator
    ki, ks = act.coefficients
    f_nl = pair_force(act.K, act.i0, act.c, 0.5, 1e-4)
    f_lin = -ki * 0.5 + ks * 1e-4
    assert corr[0].real == pytest.approx(-(f_nl - f_lin) / ki, rel=1e-9)
    lin.step(i)
    nl.step(i)
    assert not np.allclose(lin.plant.x, nl.plant.x)
    d = yaml.safe_load(MACHINE.read_text())
    d["magnetic_bearings"][0]["actuator"] = {"ki": ki, "ks": ks}
    with pytest.raises(ValueError, match=r"nonlinear needs the actuator as \{K, i0, c\}.*'A'"):
        Twin(Machine.from_dict(d), 1e-4, actuator_law="nonlinear")


def test_the_twins_eq6_input_is_the_pair_force_law_axis_by_axis(machine):
    """The twin's fused eq. 6 (Twin._nonlinear_input) against actuator.pair_force, the law
    as written, at currents beyond the bias (a coil that would reverse is off), gaps
    beyond 0.95 c (clamped) and per-axis coefficients: i_eff = (ks x - F_nl) / ki."""
    d = yaml.safe_load(MACHINE.read_text())
    act = d["magnetic_bearings"][1]["actuator"]
    d["magnetic_bearings"][1]["actuator"] = {"x": dict(act), "y": {**act, "i0": 1.5 * act["i0"],
                                                                  "c": 0.8 * act["c"]}}
    m = Machine.from_dict(d)
    twin = Twin(m, 1e-4, actuator_law="nonlinear")
    axes = [a for b in m.magnetic_bearings for a in b.axis_actuators]
    K, i0, c = (np.array([getattr(a, k) for a in axes]) for k in ("K", "i0", "c"))
    rng = np.random.default_rng(4)
    for _ in range(200):
        i = rng.uniform(-2.5, 2.5, 4) * i0  # within no limit: the law alone
        x = rng.uniform(-1.2, 1.2, 4) * c
        twin._gap[:] = x.view(np.complex128)
        got = twin._nonlinear_input(i.view(np.complex128)).view(np.float64)
        xc = np.clip(x, -0.95 * c, 0.95 * c)
        want = (twin._ks_axis * xc - pair_force(K, i0, c, i, xc)) / twin._ki_axis
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(i0).max())
    assert twin._ks_axis[3] != twin._ks_axis[2]  # B's y axis differs from its x axis


def test_noise_is_seeded_and_has_the_requested_rms(machine):
    a = Twin(machine, 1e-4, sensor_noise=1e-6, seed=3)
    b = Twin(machine, 1e-4, sensor_noise=1e-6, seed=3)
    ya = np.array([a.measure().copy() for _ in range(4000)])
    yb = np.array([b.measure().copy() for _ in range(4000)])
    np.testing.assert_array_equal(ya, yb)
    assert ya.std() == pytest.approx(1e-6, rel=0.05)


def test_dropped_rotor_touches_down_and_rests_on_the_auxiliary_bearing(machine):
    twin = Twin(machine, 1e-4)
    for _ in range(3000):
        twin.step(np.zeros(4))
    rep = twin.report()["bearings"]
    assert all(b["touchdown"] and b["zone"] == "D" for b in rep)
    r = np.abs(twin.gap_displacements())
    assert np.all((r > 2.5e-4) & (r < 2.5e-4 * 1.2))  # held at the clearance, small penetration
    twin.reset()
    assert not twin.watch.touchdown.any() and twin.k == 0


def test_controller_bank_is_the_per_bearing_law_on_sensor_voltages(machine):
    """Against each bearing's law built here from its numbers (controller and amplifier
    as one transfer function, realised and discretised), stepped on its own: bit for bit,
    the bank's one product over every law included."""
    from amb_controller import channel_tf, controller_tf, discretise, realise
    from amb_controller.discrete import DiscreteController

    bank = ControllerBank(controller_settings(machine), 1e-4, laws=controller_laws(machine))
    ref = []
    for b in machine.magnetic_bearings:
        c = b.controller
        law = channel_tf(controller_tf(c.pid.model_dump() if c.pid else None,
                                       c.tf.model_dump() if c.tf else None),
                         b.amplifier.gain, b.amplifier.tau)
        ref.append(DiscreteController(discretise(realise(law), 1e-4), 2,
                                      limit=b.actuator.max_current))
    rng = np.random.default_rng(0)
    for _ in range(50):
        y = rng.normal(0, 1e-5, 4)
        u = bank.step(y).copy()
        gains = [b.sensor.gain for b in machine.magnetic_bearings]
        expect = np.concatenate([c.step(y[2 * j:2 * j + 2] * gains[j])
                                 for j, c in enumerate(ref)])
        np.testing.assert_array_equal(u, expect)
    bank.enable(False)
    assert not bank.step(np.ones(4)).any()
    with pytest.raises(ValueError, match="gain_scale"):
        bank.gain_scale = -1.0


def test_watchdog_is_a_pure_function_of_time():
    assert watchdog_expired(None, 5.0, 1.0)
    assert not watchdog_expired(4.5, 5.0, 1.0)
    assert watchdog_expired(3.9, 5.0, 1.0)


def test_offline_loop_levitates_from_an_off_centre_start(machine):
    sim = simulate(machine, 1e-4, 3000, initial_offset=-1e-4j)
    assert np.abs(sim.positions[0]).max() == pytest.approx(1e-4)
    assert np.abs(sim.positions[-1]).max() < 1e-7
    twin, bank = make_pair(machine, 1e-4)
    assert bank.names == twin.names == machine.axis_names


def test_a_bearing_without_negative_stiffness_needs_an_explicit_auxiliary_stiffness():
    d = yaml.safe_load(MACHINE.read_text())
    for b in d["magnetic_bearings"]:
        b["actuator"] = {"ki": 80.0, "ks": 0.0}
        b["clearance"] = 2.5e-4
    m = Machine.from_dict(d)
    with pytest.raises(ValueError, match=r"aux_stiffness: the default \(20 ks\) is zero"):
        Twin(m, 1e-4)
    assert Twin(m, 1e-4, aux_stiffness=1e7)._k_aux.tolist() == [1e7, 1e7]

