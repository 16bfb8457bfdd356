"""The ``controllers`` section (docs/machine_file.md, "Controllers"): laws over several
bearings, each axis driven by exactly one law, every mistake a MachineError naming its
path; and the law description every consumer takes (amb_model.control_laws)."""

from __future__ import annotations

import numpy as np
import pytest
from test_machine import assert_refused, base

from amb_model.control_laws import Law, law_of, machine_laws
from amb_model.machine import Machine

PID = {"pid": {"kc": 1.0, "ti": 0.05, "td": 1.5e-3, "tau_d": 1.5e-4}}


def cog(axis: str, **changes) -> dict:
    law = {"name": f"cog_{axis}", "inputs": [f"A.{axis}", f"B.{axis}"],
           "outputs": [f"A.{axis}", f"B.{axis}"],
           "input_matrix": [[0.5, 0.5], [-0.5, 0.5]],
           "channels": [PID, {"pid": {"kc": 0.8, "ti": 0.05}}],
           "output_matrix": [[1.0, -1.0], [1.0, 1.0]]}
    law.update(changes)
    return law


def cog_machine() -> dict:
    d = base()
    for b in d["magnetic_bearings"]:
        del b["controller"]
    d["controllers"] = [cog("x"), cog("y")]
    return d


def edited(edit) -> dict:
    d = cog_machine()
    edit(d)
    return d


def both(**changes):
    """The same change to the x law and its y twin."""
    def edit(d):
        for law in d["controllers"]:
            law.update(changes)
    return edit


STATE_SPACE = {"A": [[-100.0]], "B": [[1.0, 1.0]], "C": [[5.0], [5.0]],
               "D": [[1.0, 0.0], [0.0, 1.0]]}

# (id, edit, path the message must name, what it must say)
BAD = [
    ("an axis driven twice", lambda d: d["magnetic_bearings"][0].update(controller=PID),
     "controllers[0].outputs[0]", "axis A.x is already driven by "
                                  "magnetic_bearings[0].controller"),
    ("an axis driven by nothing", lambda d: d.update(controllers=[]),
     "magnetic_bearings", "axes ['A.x', 'A.y', 'B.x', 'B.y'] are driven by no law"),
    ("an unknown bearing",
     lambda d: [law.update(inputs=[f"A.{a}", f"C.{a}"])
                for law, a in zip(d["controllers"], "xy", strict=True)],
     "controllers[0].inputs[1]", "no bearing named 'C'"),
    ("an axis that is not x or y", lambda d: d["controllers"][0].update(inputs=["A.z", "B.x"]),
     "controllers[0].inputs[0]", "should match pattern"),
    ("an axis named twice", lambda d: d["controllers"][0].update(inputs=["A.x", "A.x"]),
     "controllers[0].inputs", "['A.x'] named more than once"),
    ("an input matrix of the wrong shape", both(input_matrix=[[0.5, 0.5]]),
     "controllers[0].input_matrix", "must be 2 x 2 (channels x inputs), got 1 x 2"),
    ("a ragged output matrix", both(output_matrix=[[1.0, -1.0], [1.0]]),
     "controllers[0].output_matrix", "rows of different lengths [1, 2]"),
    ("a non-finite matrix entry", both(input_matrix=[[0.5, float("nan")], [-0.5, 0.5]]),
     "controllers[0].input_matrix[0][1]", "finite number"),
    ("a huge matrix entry", both(output_matrix=[[1e31, -1.0], [1.0, 1.0]]),
     "controllers[0].output_matrix[0][0]", "must be <= 1e+30"),
    ("channels without their matrices", both(input_matrix=None),
     "controllers[0]", "missing ['input_matrix']"),
    ("a channel that is no law", both(channels=[PID, {}]),
     "controllers[0].channels[1]", "give pid, tf or both"),
    ("state space and channels both", both(state_space=STATE_SPACE),
     "controllers[0]", "give either state_space or"),
    ("a state space of the wrong shape",
     lambda d: [law.update(input_matrix=None, channels=None, output_matrix=None,
                           state_space={**STATE_SPACE, "B": [[1.0]]})
                for law in d["controllers"]],
     "controllers[0].state_space.B", "must be 1 x 2 (states x inputs), got 1 x 1"),
    ("a static state space with B",
     lambda d: [law.update(input_matrix=None, channels=None, output_matrix=None,
                           state_space={"A": [], "B": [[1.0, 1.0]],
                                        "D": [[1.0, 0.0], [0.0, 1.0]]})
                for law in d["controllers"]],
     "controllers[0].state_space", "A is empty (a static gain D)"),
    ("a law without its y twin", lambda d: d["controllers"].pop(),
     "magnetic_bearings", "axes ['A.y', 'B.y'] are driven by no law"),
    ("a per-axis law without y",
     lambda d: d["magnetic_bearings"][0].update(controller={"x": PID}),
     "magnetic_bearings[0].controller.y", "required field missing"),
    ("a per-axis law on an axis z",
     lambda d: d["magnetic_bearings"][0].update(controller={"x": PID, "y": PID, "z": PID}),
     "magnetic_bearings[0].controller.z", "unknown key"),
    ("a per-axis law that is no law",
     lambda d: d["magnetic_bearings"][0].update(controller={"x": PID, "y": {}}),
     "magnetic_bearings[0].controller.y", "give pid, tf or both"),
    ("a per-axis law with a bad gain",
     lambda d: d["magnetic_bearings"][0].update(
         controller={"x": PID, "y": {"pid": {**PID["pid"], "kc": -1.0}}}),
     "magnetic_bearings[0].controller.y.pid.kc", "must be >= 1e-12, got -1.0"),
    ("a per-axis law beside a law on its axes",
     lambda d: d["magnetic_bearings"][1].update(controller={"x": PID, "y": PID}),
     "controllers[0].outputs[1]", "axis B.x is already driven by "
                                  "magnetic_bearings[1].controller"),
    ("a mixed law driving an axis twice",
     lambda d: d["controllers"][0].update(outputs=["A.x", "B.y"]),
     "controllers[1].outputs[1]", "axis B.y is already driven by controllers[0]"),
    ("a duplicate law name", lambda d: d["controllers"][1].update(name="cog_x"),
     "controllers[1].name", "duplicate law name 'cog_x'"),
    ("a law name with a dot", lambda d: d["controllers"][1].update(name="cog.y"),
     "controllers[1].name", "should match pattern"),
    ("no inputs", both(inputs=[]), "controllers[0].inputs", "at least 1 item"),
]


@pytest.mark.parametrize(("edit", "path", "expected"), [b[1:] for b in BAD],
                         ids=[b[0] for b in BAD])
def test_bad_controllers_raise_machine_error_naming_the_path_and_what_was_expected(edit, path,
                                                                                   expected):
    assert_refused(edited(edit), path, expected)


def test_a_bearing_without_a_controller_is_driven_by_the_controllers_entry():
    m = Machine.from_dict(cog_machine())
    assert m.magnetic_bearings[0].controller is None
    laws = machine_laws(m)
    assert [(w.name, w.inputs, w.outputs) for w in laws] == [("cog_x", (0, 1), (0, 1))]
    assert law_of(m, "B") == laws[0]
    assert np.array_equal(laws[0].settings()["input_matrix"], [[0.5, 0.5], [-0.5, 0.5]])


def test_a_bearing_law_and_a_mimo_law_together_keep_bearing_order_first():
    """Bearing A by its own PID, bearing B by a one-bearing state-space law."""
    d = base()
    del d["magnetic_bearings"][1]["controller"]
    ss = {"A": [[-100.0]], "B": [[1.0]], "C": [[5.0]], "D": [[1.0]]}
    d["controllers"] = [{"name": f"lead_{a}", "inputs": [f"B.{a}"], "outputs": [f"B.{a}"],
                         "state_space": ss} for a in "xy"]
    laws = machine_laws(Machine.from_dict(d))
    assert [(w.name, w.inputs, w.outputs, w.siso) for w in laws] == [
        ("A", (0,), (0,), True), ("lead_x", (1,), (1,), False)]
    assert laws[1].settings()["state_space"]["C"] == [[5.0]]
    # a one-channel law with a gain in its matrix is not a bearing's own law, here and for
    # the controller bank, which keeps the old realisation only for the latter
    from amb_controller.discrete import _one_channel

    own = laws[0]
    scaled = Law(own.name, own.inputs, own.outputs, own.channels, ((2.0,),), ((1.0,),))
    assert (own.siso, _one_channel(own.settings())) == (True, True)
    assert (scaled.siso, _one_channel(scaled.settings())) == (False, False)


def test_a_machine_with_controllers_loads_back_from_its_dump(tmp_path):
    m = Machine.from_dict(cog_machine())
    again = Machine.from_dict(m.model_dump(exclude_unset=True))
    assert again == m


def test_a_per_axis_law_with_the_same_numbers_on_both_axes_is_a_law_on_the_bearing():
    d = base()
    d["magnetic_bearings"][0]["controller"] = {"x": PID, "y": PID}
    laws = machine_laws(Machine.from_dict(d))
    assert [(w.name, w.inputs, w.on_axes, w.siso) for w in laws] == [
        ("A", (0,), False, True), ("B", (1,), False, True)]
    assert laws == machine_laws(Machine.from_dict(base()))


def test_per_axis_laws_that_differ_are_laws_on_the_axis_signals():
    """Bearing A runs other gains in y: two SISO laws on axes 0 (A.x) and 1 (A.y), after
    the laws on bearings; B keeps its law on the complex signal."""
    d = base()
    other = {"pid": {**PID["pid"], "kc": 1.4}}
    d["magnetic_bearings"][0]["controller"] = {"x": PID, "y": other}
    m = Machine.from_dict(d)
    assert m.magnetic_bearings[0].axis_controllers[1].pid.kc == 1.4
    laws = machine_laws(m)
    assert [(w.name, w.inputs, w.outputs, w.on_axes) for w in laws] == [
        ("B", (1,), (1,), False), ("A.x", (0,), (0,), True), ("A.y", (1,), (1,), True)]
    assert laws[2].settings()["channels"][0]["pid"]["kc"] == 1.4
    assert laws[2].settings()["on"] == "axes" and "on" not in laws[0].settings()
    assert law_of(m, "A").name == "A.x" and laws[2].output_bearings() == (0,)


def test_a_y_law_with_other_numbers_and_a_law_mixing_x_and_y_are_laws_on_axes():
    other_y = edited(lambda d: d["controllers"][1].update(
        output_matrix=[[1.0, -1.0], [1.0, 2.0]]))
    laws = machine_laws(Machine.from_dict(other_y))
    assert [(w.name, w.inputs, w.outputs, w.on_axes) for w in laws] == [
        ("cog_x", (0, 2), (0, 2), True), ("cog_y", (1, 3), (1, 3), True)]
    # inputs from both planes, outputs on x: axis signals A.x = 0, B.y = 3
    mixed = edited(lambda d: d["controllers"][0].update(inputs=["A.x", "B.y"]))
    laws = machine_laws(Machine.from_dict(mixed))
    assert [(w.name, w.inputs, w.outputs, w.on_axes) for w in laws] == [
        ("cog_x", (0, 3), (0, 2), True), ("cog_y", (1, 3), (1, 3), True)]


def test_a_machine_with_per_axis_laws_loads_back_from_its_dump():
    d = base()
    d["magnetic_bearings"][0]["controller"] = {"x": PID, "y": {"tf": {"num": [1.0],
                                                                       "den": [1e-4, 1.0]}}}
    m = Machine.from_dict(d)
    assert Machine.from_dict(m.model_dump(exclude_unset=True)) == m


@pytest.mark.parametrize("part", ["amplifier", "sensor"])
@pytest.mark.parametrize(("value", "where", "expected"), [
    ({"x": {"gain": 1.0}}, "y", "required field missing"),
    ({"x": {"gain": 1.0}, "y": {"gain": -1.0}}, "y.gain", "must be >= 1e-12"),
    ({"x": {"gain": 1.0}, "y": {"gain": 1.0, "tau": -1e-5}}, "y.tau", "must be >= 0"),
    ({"x": {"gain": 1.0}, "y": {"gain": 1.0}, "z": {"gain": 1.0}}, "z", "unknown key"),
])
def test_a_bad_per_axis_sensor_or_amplifier_names_its_path(part, value, where, expected):
    d = base()
    d["magnetic_bearings"][0][part] = value
    assert_refused(d, f"magnetic_bearings[0].{part}.{where}", expected)


def test_a_bearing_whose_amplifier_differs_in_x_and_y_has_its_laws_on_axes():
    """Its own law, and a twin pair of controllers driving it, act on its axis signals
    (the controller node realises a law with the amplifiers of its outputs)."""
    d = base()
    d["magnetic_bearings"][0]["amplifier"] = {"x": {"gain": 1.0}, "y": {"gain": 1.2}}
    laws = machine_laws(Machine.from_dict(d))
    assert [(w.name, w.on_axes) for w in laws] == [("B", False), ("A.x", True), ("A.y", True)]
    c = cog_machine()
    c["magnetic_bearings"][1]["amplifier"] = {"x": {"gain": 1.0}, "y": {"gain": 1.2}}
    laws = machine_laws(Machine.from_dict(c))
    assert [(w.name, w.on_axes, w.inputs) for w in laws] == [("cog_x", True, (0, 2)),
                                                             ("cog_y", True, (1, 3))]
