"""Schema bounds that reflect physics (docs/machine_file.md, "Bounds"): what a campaign of
mutated machine files got through before, each refused with its field path."""

from __future__ import annotations

import pytest
from test_machine import bearing, edited

from amb_model.machine import Machine, MachineError


def element(**changes):
    return lambda d: d["rotor"]["elements"][0].update(changes)


# (id, edit, path the message must start with, what it must say)
REFUSED = [
    ("element length of 1 nm", element(length=1e-9), "rotor.elements[0].length",
     "must be >= 0.0001"),
    ("element length of 1e30 m", element(length=1e30), "rotor.elements[0].length",
     "must be <= 100"),
    ("split elements shorter than 0.1 mm", element(length=0.01, n=1000), "rotor.elements[0]",
     "split elements must be >= 0.0001 m"),
    ("od of 1e-30 m", element(od=1e-30), "rotor.elements[0].od", "must be >= 0.0001"),
    ("od of 1e30 m", element(od=1e30), "rotor.elements[0].od", "must be <= 10"),
    ("a wall of 1 nm", element(od=0.05, id=0.05 - 2e-9), "rotor.elements[0]",
     "thinner than 1e-05 m"),
    ("E = 1.5 Pa", lambda d: d["materials"]["steel"].update(E=1.5), "materials.steel.E",
     "must be >= 1e+06"),
    ("E = 1e20 Pa", lambda d: d["materials"]["steel"].update(E=1e20), "materials.steel.E",
     "must be <= 1e+18"),
    ("density of 1e-6", lambda d: d["materials"]["steel"].update(rho=1e-6),
     "materials.steel.rho", "must be >= 0.0001"),
    ("nu = -0.99999", lambda d: d["materials"]["steel"].update(nu=-0.99999), "materials.steel",
     "outside the physical range"),
    ("a disk of 1e9 kg", lambda d: d["rotor"]["masses"][0].update(m=1e9), "rotor.masses[0].m",
     "must be <= 1e+06"),
    ("a polar inertia of 1e12", lambda d: d["rotor"]["masses"][0].update(jp=1e12),
     "rotor.masses[0].jp", "must be <= 1e+06"),
    ("a spring of 1e20 N/m", lambda d: d["supports"][0].update(k=1e20), "supports[0].k",
     "must be <= 1e+16"),
    ("clearance at the air gap", bearing(0, clearance=5.0e-4),
     "magnetic_bearings[0]", "must be smaller than the magnetic air gap c = 0.0005 m"),
    ("clearance above the air gap", bearing(0, clearance=1e-3),
     "magnetic_bearings[0]", "must be smaller than the magnetic air gap"),
    ("clearance below 1 um", bearing(1, clearance=1e-10), "magnetic_bearings[1].clearance",
     "must be >= 1e-06"),
    ("two bearings on one actuator node", bearing(1, actuator_node=1),
     "magnetic_bearings[1].actuator_node", "node 1 already carries bearing 'A'"),
    ("a time constant of 1e-69 s", lambda d: d["magnetic_bearings"][0]["sensor"].update(
        tau=6e-69), "magnetic_bearings[0].sensor", "must be 0 or >= 1e-09 s"),
    ("a sensor gain of 1e30", lambda d: d["magnetic_bearings"][0]["sensor"].update(gain=1e30),
     "magnetic_bearings[0].sensor.gain", "must be <= 1e+12"),
    ("a tf coefficient of 1e-300",
     lambda d: d["magnetic_bearings"][1]["controller"]["tf"].update(den=[1e-300, 1.0]),
     "magnetic_bearings[1].controller.tf", "den[0] = 1e-300"),
    ("a 14th order tf",
     lambda d: d["magnetic_bearings"][1]["controller"]["tf"].update(den=[1.0] * 14),
     "magnetic_bearings[1].controller.tf.den", "at most 13 items"),
    ("K, i0, c giving ks of 1e20", lambda d: d["magnetic_bearings"][0]["actuator"].update(
        K=1e3, i0=1e4, c=1e-6), "magnetic_bearings[0].actuator", "ks ="),
    ("10 001 rotor elements", element(n=1001), "rotor.elements[0].n", "must be <= 1000"),
]

NAMES = ["", ".", "..", "x/../../../name", "a b", ".x", "A/B", "A\\B", "A.x", "1A", "_A",
         "A" * 33, "caf\u00e9", "A\x00", "A\n"]


@pytest.mark.parametrize(("edit", "path", "expected"), [r[1:] for r in REFUSED],
                         ids=[r[0] for r in REFUSED])
def test_physically_absurd_machines_are_refused_naming_the_field(edit, path, expected):
    with pytest.raises(MachineError) as info:
        Machine.from_dict(edited(edit))
    message = str(info.value)
    assert message.startswith(f"{path}"), message
    assert expected in message, message


@pytest.mark.parametrize("name", NAMES)
def test_bearing_names_are_plain_identifiers(name):
    with pytest.raises(MachineError, match=r"^magnetic_bearings\[0\]\.name: "):
        Machine.from_dict(edited(bearing(0, name=name)))


@pytest.mark.parametrize("name", ["A", "front", "NDE_2", "b" + "x" * 31])
def test_plain_bearing_names_load(name):
    assert Machine.from_dict(edited(bearing(0, name=name))).magnetic_bearings[0].name == name


@pytest.mark.parametrize("name", ["../x", "a/b", "", " x", "x" * 65])
def test_machine_names_cannot_carry_paths(name):
    with pytest.raises(MachineError, match=r"^name: "):
        Machine.from_dict(edited(lambda d: d.update(name=name)))


def test_sharing_an_actuator_node_needs_a_reason():
    d = edited(bearing(1, actuator_node=1, shares_actuator_node="redundant pair, one stack"))
    m = Machine.from_dict(d)
    assert [b.actuator_node for b in m.magnetic_bearings] == [1, 1]


def test_values_at_the_bounds_load():
    m = Machine.from_dict(edited(lambda d: (
        d["rotor"]["elements"][0].update(length=0.4, od=1e-4 * 1.0001, n=4),
        d["materials"]["steel"].update(E=1e18 * 0.999, rho=1e-4),
        d["magnetic_bearings"][0].update(clearance=4.99e-4),
        d["magnetic_bearings"][1].update(clearance=1e-6))))
    assert m.bearing("A").clearance == 4.99e-4 and m.bearing("B").clearance == 1e-6


def test_an_error_never_echoes_a_large_input():
    with pytest.raises(MachineError) as info:
        Machine.from_dict(edited(bearing(0, name="N" * 10_000)))
    assert len(str(info.value)) < 200, str(info.value)
