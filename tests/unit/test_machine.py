"""The machine schema (docs/machine_file.md): bad input raises MachineError naming the field
path and what was expected; good input loads the same from YAML and from a dict, with derived
values."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from amb_model.machine import Machine, MachineError


def base() -> dict:
    """A valid machine touching every section: 4 elements, nodes 0..4."""
    return copy.deepcopy({
        "name": "schema_test",
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810.0}},
        "rotor": {
            "beam_theory": "timoshenko",
            "elements": [{"length": 0.1, "od": 0.05, "material": "steel", "n": 4}],
            "masses": [{"node": 2, "m": 1.0, "jp": 0.01, "jt": 0.006}],
        },
        "supports": [{"node": 0, "k": 1.0e6}],
        "magnetic_bearings": [
            {"name": "A", "actuator_node": 1, "sensor_node": 0,
             "actuator": {"K": 1.0e-5, "i0": 2.0, "c": 5.0e-4},
             "sensor": {"gain": 1.0e4, "tau": 3.0e-5},
             "amplifier": {"gain": 1.0, "tau": 1.6e-4},
             "controller": {"pid": {"kc": 1.0, "ti": 0.05, "td": 1.5e-3, "tau_d": 1.5e-4}}},
            {"name": "B", "actuator_node": 3, "sensor_node": 4,
             "actuator": {"ki": 320.0, "ks": 1.28e6},
             "sensor": {"gain": 1.0e4, "tau": 3.0e-5},
             "amplifier": {"gain": 1.0, "tau": 1.6e-4},
             "controller": {"tf": {"num": [1.0], "den": [1.0e-4, 1.0]}}},
        ],
        "unbalance": [{"node": 2, "me": 1.0e-6, "phase": 0.0}],
        "static_loads": [{"node": 2, "fx": 0.0, "fy": -10.0}],
        "gravity": False,
        "model": {"guyan": True, "n_modes": 6},
    })


def edited(edit) -> dict:
    d = base()
    edit(d)
    return d


def bearing(i: int, **changes):
    return lambda d: d["magnetic_bearings"][i].update(changes)


# (id, edit, path the message must name, what it must say was expected)
BAD = [
    ("unknown top-level key", lambda d: d.update(colour="red"), "colour", "unknown key"),
    ("unknown nested key", lambda d: d["magnetic_bearings"][0]["sensor"].update(tau_s=1e-5),
     "magnetic_bearings[0].sensor.tau_s", "unknown key"),
    ("missing required field", lambda d: d["rotor"]["elements"][0].pop("od"),
     "rotor.elements[0].od", "required field missing"),
    ("negative time constant", lambda d: d["magnetic_bearings"][0]["sensor"].update(tau=-1e-5),
     "magnetic_bearings[0].sensor.tau", "must be >= 0, got -1e-05"),
    ("zero element length", lambda d: d["rotor"]["elements"][0].update(length=0.0),
     "rotor.elements[0].length", "must be >= 0.0001, got 0.0"),
    ("negative disk mass", lambda d: d["rotor"]["masses"][0].update(m=-1.0),
     "rotor.masses[0].m", "must be >= 0"),
    ("zero element split", lambda d: d["rotor"]["elements"][0].update(n=0),
     "rotor.elements[0].n", "must be >= 1"),
    ("NaN stiffness", lambda d: d["supports"][0].update(k=float("nan")),
     "supports[0].k", "finite number"),
    ("infinite density", lambda d: d["materials"]["steel"].update(rho=math.inf),
     "materials.steel.rho", "finite number"),
    ("disk on a missing node", lambda d: d["rotor"]["masses"][0].update(node=5),
     "rotor.masses[0].node", "0..4"),
    ("support on a missing node", lambda d: d["supports"][0].update(node=9),
     "supports[0].node", "0..4"),
    ("actuator on a missing node", bearing(1, actuator_node=7),
     "magnetic_bearings[1].actuator_node", "0..4"),
    ("sensor on a missing node", bearing(0, sensor_node=5),
     "magnetic_bearings[0].sensor_node", "0..4"),
    ("unbalance on a missing node", lambda d: d["unbalance"][0].update(node=5),
     "unbalance[0].node", "0..4"),
    ("static load on a missing node", lambda d: d["static_loads"][0].update(node=6),
     "static_loads[0].node", "0..4"),
    ("unknown material", lambda d: d["rotor"]["elements"][0].update(material="titanium"),
     "rotor.elements[0].material", "expected one of ['steel']"),
    ("material with only E", lambda d: d["materials"]["steel"].pop("nu"),
     "materials.steel", "give two of E, G, nu"),
    ("inconsistent E, G, nu", lambda d: d["materials"]["steel"].update(G=70e9),
     "materials.steel", "E, G and nu disagree"),
    ("Poisson ratio above 0.5", lambda d: d["materials"]["steel"].update(nu=0.6),
     "materials.steel.nu", "must be < 0.5"),
    ("bore as large as the shaft", lambda d: d["rotor"]["elements"][0].update(id=0.05),
     "rotor.elements[0]", "id must be < od"),
    ("improper transfer function",
     lambda d: d["magnetic_bearings"][1]["controller"].update(tf={"num": [1, 0, 0], "den": [1, 1]}),
     "magnetic_bearings[1].controller.tf", "must be proper"),
    ("zero denominator",
     lambda d: d["magnetic_bearings"][1]["controller"].update(tf={"num": [1], "den": [0, 0]}),
     "magnetic_bearings[1].controller.tf", "den must not be zero"),
    ("derivative without its filter pole",
     lambda d: d["magnetic_bearings"][0]["controller"]["pid"].update(tau_d=0.0),
     "magnetic_bearings[0].controller.pid", "tau_d must be > 0 when td > 0"),
    ("controller with no law", bearing(0, controller={}),
     "magnetic_bearings[0].controller", "give pid, tf or both"),
    ("duplicate bearing names", bearing(1, name="A"),
     "magnetic_bearings[1].name", "duplicate bearing name 'A'"),
    ("actuator in both forms",
     lambda d: d["magnetic_bearings"][0]["actuator"].update(ki=300.0, ks=1e6),
     "magnetic_bearings[0].actuator", "give either {K, i0, c} or {ki, ks}"),
    ("actuator in neither form", bearing(0, actuator={}),
     "magnetic_bearings[0].actuator", "give either {K, i0, c} or {ki, ks}"),
    ("actuator with half the physical form", bearing(0, actuator={"K": 1e-5, "i0": 2.0}),
     "magnetic_bearings[0].actuator", "give either {K, i0, c} or {ki, ks}"),
    ("stator node without a stator", bearing(0, stator_actuator_node=0),
     "magnetic_bearings[0].stator_actuator_node", "needs a stator section"),
    ("stator node out of range",
     lambda d: (d.update(stator={"nodes": [{"m": 1.0, "k": 1e6}]}),
                d["magnetic_bearings"][0].update(stator_sensor_node=1)),
     "magnetic_bearings[0].stator_sensor_node", "stator has 1 nodes"),
    ("unknown beam theory", lambda d: d["rotor"].update(beam_theory="bernoulli"),
     "rotor.beam_theory", "'timoshenko', 'rayleigh' or 'euler_bernoulli'"),
    ("rotor without elements", lambda d: d["rotor"].update(elements=[]),
     "rotor.elements", "at least 1 item"),
    ("zero retained modes", lambda d: d.update(model={"n_modes": 0}), "model.n_modes",
     "must be >= 1"),
    ("negative modal damping", lambda d: d.update(model={"modal_damping": -0.01}),
     "model.modal_damping", "must be >= 0, got -0.01"),
    ("critical modal damping", lambda d: d.update(model={"modal_damping": 1.0}),
     "model.modal_damping", "must be < 1, got 1.0"),
    ("modal damping as a boolean", lambda d: d.update(model={"modal_damping": True}),
     "model.modal_damping", "must be a number, not a boolean, got True"),
    ("modal damping as a string", lambda d: d.update(model={"modal_damping": "2 %"}),
     "model.modal_damping", "unable to parse string as a number, got '2 %'"),
    ("a YAML yes as a stiffness", lambda d: d["supports"][0].update(k=True),
     "supports[0].k", "must be a number, not a boolean, got True"),
    ("a boolean as rotating damping", lambda d: d["rotor"].update(rotating_damping=False),
     "rotor.rotating_damping", "must be a number, not a boolean, got False"),
    ("a boolean as a retained mode count", lambda d: d.update(model={"n_modes": True}),
     "model.n_modes", "must be a number, not a boolean"),
    ("isotropic and axis stiffness at once",
     lambda d: d["supports"][0].update(kxx=1e6, kyy=1e6),
     "supports[0]", "give either k or the axis terms ['kxx', 'kyy'], not both"),
    ("isotropic damping with axis damping",
     lambda d: d["supports"].append({"node": 1, "c": 10.0, "cxx": 10.0, "cyy": 20.0}),
     "supports[1]", "give either c or the axis terms ['cxx', 'cyy'], not both"),
    ("kxx without kyy", lambda d: d["supports"].append({"node": 1, "kxx": 1e6}),
     "supports[1]", "need the direct terms ['kxx', 'kyy'] both (missing ['kyy'])"),
    ("cross-coupling without the direct terms",
     lambda d: d["supports"].append({"node": 1, "kxy": 1e5}),
     "supports[1]", "missing ['kxx', 'kyy']"),
    ("damping cross term without the direct ones",
     lambda d: d["supports"].append({"node": 1, "kxx": 1e6, "kyy": 1e6, "cyx": 5.0}),
     "supports[1]", "missing ['cxx', 'cyy']"),
    ("negative direct axis stiffness",
     lambda d: d["supports"].append({"node": 1, "kxx": -1e6, "kyy": 1e6}),
     "supports[1].kxx", "must be >= 0, got -1000000.0"),
    ("cross-coupling beyond the stiffness bound",
     lambda d: d["supports"].append({"node": 1, "kxx": 1e6, "kyy": 1e6, "kxy": -1e17}),
     "supports[1].kxy", "must be >= -1e+16"),
    ("non-finite cross damping",
     lambda d: d["supports"].append({"node": 1, "cxx": 1.0, "cyy": 1.0,
                                     "cxy": float("inf")}),
     "supports[1].cxy", "finite number"),
    ("unknown axis term", lambda d: d["supports"].append({"node": 1, "kzz": 1e6}),
     "supports[1].kzz", "unknown key"),
    ("spring from a node to itself", lambda d: d["supports"][0].update(to_node=0),
     "supports[0].to_node", "must differ from node 0"),
]


@pytest.mark.parametrize(("edit", "path", "expected"), [b[1:] for b in BAD],
                         ids=[b[0] for b in BAD])
def test_bad_input_raises_machine_error_naming_the_path_and_what_was_expected(edit, path,
                                                                               expected):
    assert_refused(edited(edit), path, expected)


def assert_refused(data: dict, path: str, expected: str) -> None:
    """``data`` is refused with a MachineError that starts with ``path`` and says
    ``expected``."""
    with pytest.raises(MachineError) as info:
        Machine.from_dict(data)
    message = str(info.value)
    assert message.startswith(f"{path}:"), message
    assert expected in message, message


def test_machine_error_is_a_value_error():
    assert issubclass(MachineError, ValueError)


def test_a_machine_that_is_not_a_mapping_is_rejected():
    with pytest.raises(MachineError, match="machine: expected a mapping, got list"):
        Machine.from_dict([base()])


def test_e_and_g_implying_a_poisson_ratio_above_one_half_are_rejected():
    with pytest.raises(MachineError, match=r"materials\.steel"):
        Machine.from_dict(edited(lambda d: d["materials"].update(
            steel={"E": 2.11e11, "G": 5.0e10, "rho": 7810.0})))


def test_a_file_that_is_not_yaml_is_rejected_naming_the_file(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("rotor: [unclosed\n  elements: {\n")
    with pytest.raises(MachineError) as info:
        Machine.from_yaml(path)
    assert str(info.value).startswith(f"{path}: not valid YAML")


def test_a_missing_file_is_rejected_naming_the_file(tmp_path):
    path = tmp_path / "nowhere.yaml"
    with pytest.raises(MachineError) as info:
        Machine.from_yaml(path)
    assert str(info.value).startswith(f"{path}: cannot read machine file")


def test_an_error_inside_a_yaml_file_names_the_file_and_the_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(edited(bearing(0, sensor_node=5))))
    with pytest.raises(MachineError) as info:
        Machine.from_yaml(path)
    assert str(info.value).startswith(f"{path}: magnetic_bearings[0].sensor_node:")


# --------------------------------------------------------------------------- good input


def test_a_written_yaml_file_loads_to_the_same_machine_as_the_dict(tmp_path):
    path = tmp_path / "machine.yaml"
    path.write_text(yaml.safe_dump(base()))
    assert Machine.from_yaml(path) == Machine.from_dict(base())
    assert Machine.from_yaml(str(path)) == Machine.from_dict(base())


def test_yaml_exponent_literals_without_a_dot_load_as_numbers(tmp_path):
    # PyYAML (YAML 1.1) reads 1e-5 as the string '1e-5'; the schema must still see numbers
    assert yaml.safe_load("a: 1e-5") == {"a": "1e-5"}
    text = yaml.safe_dump(base()).replace("K: 1.0e-05", "K: 1e-5").replace(
        "tau: 3.0e-05", "tau: 3e-5")
    assert "K: 1e-5" in text and "tau: 3e-5" in text
    path = tmp_path / "exponents.yaml"
    path.write_text(text)
    machine = Machine.from_yaml(path)
    a = machine.bearing("A")
    assert isinstance(a.actuator.K, float) and a.actuator.K == 1e-5
    assert isinstance(a.sensor.tau, float) and a.sensor.tau == 3e-5


def test_actuator_coefficients_follow_eq_7_from_k_i0_c():
    a = Machine.from_dict(base()).bearing("A").actuator
    K, i0, c = 1.0e-5, 2.0, 5.0e-4
    ki, ks = a.coefficients
    assert ki == pytest.approx(4 * K * i0 / c**2, rel=1e-14)  # eq. 7: 320 N/A
    assert ks == pytest.approx(4 * K * i0**2 / c**3, rel=1e-14)  # eq. 7: 1.28e6 N/m
    assert (ki, ks) == pytest.approx((320.0, 1.28e6), rel=1e-12)


def test_actuator_coefficients_given_directly_are_kept():
    assert Machine.from_dict(base()).bearing("B").actuator.coefficients == (320.0, 1.28e6)


def test_poisson_ratio_follows_from_e_and_g():
    d = edited(lambda d: d["materials"].update(steel={"E": 2.11e11, "G": 81.2e9, "rho": 7810}))
    steel = Machine.from_dict(d).materials["steel"]
    assert steel.poisson_ratio == pytest.approx(2.11e11 / (2 * 81.2e9) - 1, rel=1e-14)  # 0.2993
    assert steel.youngs_modulus == 2.11e11 and steel.shear_modulus == 81.2e9


def test_shear_modulus_follows_from_e_and_nu_and_young_from_g_and_nu():
    steel = Machine.from_dict(base()).materials["steel"]
    assert steel.shear_modulus == pytest.approx(2.11e11 / 2.6, rel=1e-14)
    d = edited(lambda d: d["materials"].update(steel={"G": 81.2e9, "nu": 0.3, "rho": 7810}))
    assert Machine.from_dict(d).materials["steel"].youngs_modulus == pytest.approx(
        2 * 81.2e9 * 1.3, rel=1e-14)


def test_node_positions_accumulate_the_split_sections():
    d = edited(lambda d: d["rotor"].update(elements=[
        {"length": 0.025, "od": 0.05, "material": "steel"},
        {"length": 0.100, "od": 0.06, "material": "steel", "n": 4},
        {"length": 0.030, "od": 0.05, "material": "steel", "n": 2},
    ]))
    machine = Machine.from_dict(d)
    assert machine.n_nodes == 8
    assert machine.node_positions == pytest.approx(
        [0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.14, 0.155], abs=1e-15)


def test_with_model_changes_only_the_reduction_settings():
    machine = Machine.from_dict(base())
    other = machine.with_model(n_modes=8, guyan=False)
    assert (other.model.n_modes, other.model.guyan) == (8, False)
    assert other.rotor == machine.rotor and machine.model.n_modes == 6


def test_asking_for_an_unknown_bearing_names_the_known_ones():
    with pytest.raises(MachineError, match=r"magnetic_bearings: no bearing named 'C'.*'A', 'B'"):
        Machine.from_dict(base()).bearing("C")


def test_axis_names_list_x_then_y_for_each_bearing():
    assert Machine.from_dict(base()).axis_names == ["A.x", "A.y", "B.x", "B.y"]


def test_defaults_fill_the_optional_sections():
    machine = Machine.from_dict({
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810.0}},
        "rotor": {"elements": [{"length": 1.0, "od": 0.05, "material": "steel"}]},
    })
    assert machine.rotor.beam_theory == "timoshenko"
    assert machine.model.guyan is True and machine.model.n_modes is None
    assert machine.magnetic_bearings == [] and machine.gravity is False
    assert np.isclose(machine.rotor.elements[0].id, 0.0)


def test_with_model_validates_the_new_settings_like_the_file():
    m = Machine.from_dict(base())
    assert m.with_model(n_modes=3).model.n_modes == 3
    with pytest.raises(MachineError, match=r"^model\.n_modes: must be >= 1, got 0"):
        m.with_model(n_modes=0)
    with pytest.raises(MachineError, match=r"^model\.nmodes: unknown key"):
        m.with_model(nmodes=4)
    with pytest.raises(MachineError, match=r"^model\.guyan"):
        m.with_model(guyan="no")


def test_a_stator_link_from_a_node_to_itself_is_rejected():
    d = base()
    d["stator"] = {"nodes": [{"m": 5.0, "k": 1e7}], "links": [{"nodes": [0, 0], "k": 1e8}]}
    with pytest.raises(MachineError, match=r"^stator\.links\[0\]\.nodes: a link needs two"):
        Machine.from_dict(d)


@pytest.mark.parametrize(("edit", "path"), [
    (lambda d: d["rotor"]["masses"][0].update(node=True), r"rotor\.masses\[0\]\.node"),
    (lambda d: d.update(gravity="yes"), r"gravity"),
    (lambda d: d["rotor"]["elements"][0].update(n=2.5), r"rotor\.elements\[0\]\.n"),
])
def test_booleans_and_fractions_are_not_taken_for_node_indices_or_flags(edit, path):
    with pytest.raises(MachineError, match="^" + path):
        Machine.from_dict(edited(edit))


def test_a_support_takes_isotropic_terms_or_axis_terms_with_cross_terms_defaulting_to_0():
    d = base()
    d["supports"] = [
        {"node": 0, "k": 1.0e6, "c": 300.0},
        {"node": 4, "kxx": 1.0e6, "kyy": 0.8e6, "kxy": 5.0e5, "cxx": 300.0, "cyy": 200.0},
        {"node": 2, "cxx": 10.0, "cyy": 20.0, "cyx": -1.0},
        {"node": 1},
    ]
    iso, axis, damper, empty = Machine.from_dict(d).supports
    assert np.array_equal(iso.stiffness, np.diag([1.0e6, 1.0e6]))
    assert np.array_equal(iso.damping, np.diag([300.0, 300.0]))
    assert np.array_equal(axis.stiffness, [[1.0e6, 5.0e5], [0.0, 0.8e6]])
    assert np.array_equal(axis.damping, [[300.0, 0.0], [0.0, 200.0]])
    assert np.array_equal(damper.stiffness, np.zeros((2, 2)))
    assert np.array_equal(damper.damping, [[10.0, 0.0], [-1.0, 20.0]])
    assert np.array_equal(empty.stiffness, np.zeros((2, 2))) and empty.isotropic
    assert iso.isotropic and not axis.isotropic and not damper.isotropic


def test_a_dumped_support_loads_back_and_k_with_axis_damping_is_one_support():
    d = base()
    d["supports"] = [{"node": 0, "k": 1.0e6, "c": 30.0},
                     {"node": 4, "kxx": 1.0e6, "kyy": 0.8e6, "kyx": 2.0e4},
                     {"node": 2, "k": 5.0e5, "cxx": 10.0, "cyy": 20.0}]
    m = Machine.from_dict(d)
    again = Machine.from_dict(m.model_dump())  # every field written, unused ones 0 / None
    assert again == m
    assert np.array_equal(m.supports[2].stiffness, np.diag([5.0e5, 5.0e5]))
    assert np.array_equal(m.supports[2].damping, np.diag([10.0, 20.0]))
