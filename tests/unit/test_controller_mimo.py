"""Laws over several bearings in the controller core: the realisation of input matrix,
channels and output matrix (or a state space), and the bank that steps them, against
the same law written out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from amb_controller.channel import ControllerBank
from amb_controller.discrete import DiscreteController
from amb_controller.laws import controller_tf
from amb_controller.mimo import law_state_space

DT = 2e-5
PID = {"kc": 1.5, "ti": 0.1, "td": 7e-4, "tau_d": 8e-5}
TILT = {"kc": 2.0, "ti": 0.1, "td": 6e-4, "tau_d": 8e-5}
P = [[0.5, 0.5], [-0.5, 0.5]]
Q = [[1.0, -1.0], [1.0, 1.0]]


def cog(inputs=(0, 1), outputs=(0, 1), channels=({"pid": PID}, {"pid": TILT})) -> dict:
    return {"name": "cog", "inputs": list(inputs), "outputs": list(outputs),
            "channels": list(channels), "input_matrix": P, "output_matrix": Q}


def bearings(n: int = 2, **extra) -> list[dict]:
    return [{"name": f"B{j}", "amp_gain": 1.0 + 0.5 * j, "amp_tau": 6e-5, "sensor_gain": 1e4,
             **extra} for j in range(n)]


def test_the_law_is_the_output_matrix_times_the_channels_times_the_input_matrix():
    law = law_state_space(cog())
    s = 2j * np.pi * np.geomspace(1.0, 2e4, 25)
    got = law.frequency_response(s)
    Ct, Cr = controller_tf(PID, None)(s), controller_tf(TILT, None)(s)
    ref = np.einsum("ij,fj,jk->fik", np.array(Q), np.column_stack([Ct, Cr]), np.array(P))
    assert np.max(np.abs(got - ref) / np.abs(ref).max(axis=(1, 2))[:, None, None]) < 1e-12


def test_a_state_space_law_is_taken_as_written():
    ss = {"A": [[-100.0, 0.0], [1.0, -50.0]], "B": [[1.0, 0.0], [0.0, 2.0]],
          "C": [[0.0, 3.0], [1.0, 0.0]], "D": [[0.5, 0.0], [0.0, 0.25]]}
    law = law_state_space({"inputs": [0, 1], "outputs": [0, 1], "state_space": ss})
    for k in "ABCD":
        assert np.array_equal(getattr(law, k), np.array(ss[k]))


def test_static_channels_give_the_matrices_exactly_on_every_axis():
    """Pure gains (no integral, no derivative, amplifiers without lag): the currents are
    ``ka Q diag(kc) P g y`` for x and y alike, whatever the bearing order of the law."""
    b = [{**s, "amp_tau": 0.0} for s in bearings(3)]
    law = cog(inputs=(2, 0), outputs=(1, 2), channels=({"pid": {"kc": 1.5}},
                                                       {"pid": {"kc": 0.7}}))
    own = {"name": "own", "inputs": [0], "outputs": [0], "channels": [{"pid": {"kc": 1.0}}],
           "input_matrix": [[1.0]], "output_matrix": [[1.0]]}
    bank = ControllerBank(b, DT, laws=[law, own])
    y = np.random.default_rng(3).normal(0, 1e-5, (20, 6))
    for yk in y:
        u = bank.step(yk).reshape(3, 2)
        v = 1e4 * yk.reshape(3, 2)  # (bearing, axis)
        ref = np.zeros((3, 2))
        ref[[1, 2]] = np.array(Q) @ np.diag([1.5, 0.7]) @ np.array(P) @ v[[2, 0]]
        ref[0] = v[0]
        ref *= np.array([s["amp_gain"] for s in b])[:, None]
        assert np.allclose(u, ref, rtol=1e-13, atol=1e-15)


def test_a_diagonal_mimo_law_is_two_bearing_laws():
    """Unit matrices and two channels: each bearing's own PID, to round-off."""
    eye = {"name": "diag", "inputs": [0, 1], "outputs": [0, 1],
           "channels": [{"pid": PID}, {"pid": TILT}], "input_matrix": [[1.0, 0.0], [0.0, 1.0]],
           "output_matrix": [[1.0, 0.0], [0.0, 1.0]]}
    b = bearings(2)
    mimo = ControllerBank(b, DT, laws=[eye])
    own = ControllerBank([{**b[0], "pid": PID}, {**b[1], "pid": TILT}], DT)
    y = np.random.default_rng(4).normal(0, 1e-5, (300, 4))
    got = np.array([mimo.step(yk).copy() for yk in y])
    ref = np.array([own.step(yk).copy() for yk in y])
    assert np.max(np.abs(got - ref)) <= 1e-11 * np.abs(ref).max()


def test_each_output_is_clipped_at_its_own_limit_and_the_law_holds_while_driven_out():
    b = bearings(2)
    b[0]["max_current"], b[1]["max_current"] = 0.5, 2.0
    bank = ControllerBank(b, DT, laws=[cog()])
    free = ControllerBank([{**s, "max_current": None} for s in b], DT, laws=[cog()])
    y = np.tile([3e-4, 1e-4, 1e-4, 0.0], (400, 1))  # a large offset: the integrators run
    u = np.array([bank.step(yk).copy() for yk in y]).reshape(-1, 2, 2)
    unlimited = np.array([free.step(yk).copy() for yk in y]).reshape(-1, 2, 2)
    # (sample, bearing, axis): bearing A at its 0.5 A on both axes, bearing B at its own
    # 2.0 A on x (not A's limit), and on y below it (the unlimited law asks 0.87 A there)
    assert np.abs(u[:, 0]).max(axis=0) == pytest.approx([0.5, 0.5], abs=1e-15)
    assert np.abs(u[:, 1, 0]).max() == pytest.approx(2.0, abs=1e-15)
    assert 0.5 < np.abs(unlimited[:, 1, 0]).max() and np.abs(unlimited[:, 0]).max() > 2.0
    # clamping per axis: on each axis an output is past its limit from the first sample,
    # so that axis's law state is held at its start, while the unlimited law's moved
    law, ref = bank.controller, free.controller
    assert not law.state.any() and np.abs(ref.state).min(axis=0).min() > 0


@pytest.mark.parametrize(("laws", "message"), [
    ([cog(outputs=(0, 0))], r"cog.outputs: a bearing named more than once, got \[0, 0\]"),
    ([cog(inputs=(0, 1), outputs=(0, 1))] * 2, "already driven"),
    ([cog(inputs=(0, 5))], r"cog.inputs: must be bearing indices 0..1, got \[0, 5\]"),
    ([{**cog(), "outputs": [0], "output_matrix": [[1.0, -1.0]]}],
     r"laws: bearings \[1\] are driven by no law"),
])
def test_a_bank_with_bad_wiring_says_what_is_wrong(laws, message):
    with pytest.raises(ValueError, match=message):
        ControllerBank(bearings(2), DT, laws=laws)


def test_a_mimo_controller_checks_its_input_shape():
    ctrl = DiscreteController.from_law(cog(), [(1.0, 6e-5)] * 2, DT, 2)
    assert ctrl.step(np.zeros((2, 2))).shape == (2, 2)
    with pytest.raises(ValueError, match=r"v: expected shape \(2, 2\), got \(4,\)"):
        ctrl.step(np.zeros(4))


def test_one_law_saturating_leaves_the_others_as_they_would_run_alone():
    """Two bearings' own laws in one bank, per-axis limits, bearing 0 driven hard: the
    bank equals each law stepped on its own (clamping holds only the saturated law's
    axes), bit for bit."""
    from amb_controller import channel_tf, discretise, realise

    b = bearings(2)
    b[0]["max_current"], b[1]["max_current"] = [0.4, 0.6], [2.0, 1.5]
    laws = [{"name": f"own{j}", "inputs": [j], "outputs": [j], "channels": [{"pid": p}],
             "input_matrix": [[1.0]], "output_matrix": [[1.0]]}
            for j, p in enumerate((PID, TILT))]
    bank = ControllerBank(b, DT, laws=laws)
    alone = [DiscreteController(discretise(realise(channel_tf(controller_tf(p, None),
                                                              s["amp_gain"], s["amp_tau"])), DT),
                                2, limit=[s["max_current"]])
             for p, s in zip((PID, TILT), b, strict=True)]
    rng = np.random.default_rng(5)
    y = rng.normal(0, 2e-6, (600, 4))
    y[:, 0] += 4e-4  # bearing 0, x: far off, saturates at once and stays there
    got = np.array([bank.step(v).copy() for v in y])
    ref = np.array([np.concatenate([c.step(v[2 * j:2 * j + 2] * 1e4)
                                    for j, c in enumerate(alone)]) for v in y])
    assert np.array_equal(got, ref)
    assert np.abs(got[:, 0]).max() == pytest.approx(0.4)  # its own axis limit
    assert np.abs(got[:, 2:]).max() < 1.5  # bearing 1 never saturates


def test_a_law_handed_to_the_core_with_wrong_shapes_or_a_bearing_twice_is_refused():
    with pytest.raises(ValueError, match=r"cog.input_matrix: must be 2 x 2, got shape \(1, 4\)"):
        ControllerBank(bearings(2), DT, laws=[{**cog(), "input_matrix": [[0.5, 0.5, -0.5, 0.5]]}])
    with pytest.raises(ValueError, match=r"cog.inputs: a bearing named more than once"):
        ControllerBank(bearings(2), DT, laws=[cog(inputs=(0, 0))])


def on_axes(law: dict, inputs, outputs, name: str | None = None) -> dict:
    """``law`` as a law on axis signals (indices 2 j + a)."""
    return {**law, "name": name or law["name"], "on": "axes", "inputs": list(inputs),
            "outputs": list(outputs)}


def test_laws_on_axes_equal_to_the_law_on_bearings_give_its_currents_to_round_off():
    """The COG law written once per plane on the axis signals (x: 0, 2; y: 1, 3) is the law
    on the bearings' complex signals; a bank of laws on axes only has no bearing system."""
    b = bearings(2, max_current=[2.0, 2.0])
    pair = ControllerBank(b, DT, laws=[cog()])
    axes = ControllerBank(b, DT, laws=[on_axes(cog(), (0, 2), (0, 2), "cog_x"),
                                       on_axes(cog(), (1, 3), (1, 3), "cog_y")])
    assert axes.controller is None  # 2 x (2 PIDs of 2 states + 2 amplifiers)
    assert axes.axis_controller.law.n_states == 12
    assert axes.law_names == ["cog_x", "cog_y"]
    y = np.random.default_rng(5).normal(0, 1e-5, (300, 4))
    got = np.array([axes.step(yk).copy() for yk in y])
    ref = np.array([pair.step(yk).copy() for yk in y])
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.abs(ref).max()


def test_a_law_on_one_axis_steps_that_axis_only_with_its_own_gains_limit_and_scale():
    """Bearing B0 x by a pure gain 2, B0 y by a gain 3 (laws on axes), B1 by its own law
    on the bearing: each output is its own law's, clipped at its axis's limit."""
    b = [{**s, "amp_tau": 0.0, "max_current": [1.0, 0.4]} for s in bearings(2)]

    def gain(k: float, axis: int) -> dict:
        return {"name": f"g{axis}", "on": "axes", "inputs": [axis], "outputs": [axis],
                "channels": [{"pid": {"kc": k}}], "input_matrix": [[1.0]],
                "output_matrix": [[1.0]]}

    own = {"name": "own", "inputs": [1], "outputs": [1], "channels": [{"pid": {"kc": 1.0}}],
           "input_matrix": [[1.0]], "output_matrix": [[1.0]]}
    bank = ControllerBank(b, DT, gain_scale=0.5, laws=[gain(2.0, 0), gain(3.0, 1), own])
    y = np.array([1e-5, 1e-5, 2e-5, -6e-5])
    u = bank.step(y)
    # 0.5 kc ka 1e4 y: B0 (ka 1) x 0.1 A, y 0.15 A; B1 (ka 1.5) x 0.15 A, y -0.45 A, past
    # its 0.4 A
    assert u == pytest.approx([0.1, 0.15, 0.15, -0.4], rel=1e-13)
    bank.gain_scale = 1.0
    assert bank.step(y * 0.1) == pytest.approx([0.02, 0.03, 0.03, -0.09], rel=1e-13)
    with pytest.raises(ValueError, match="gain_scale"):
        bank.gain_scale = -1.0


@pytest.mark.parametrize(("laws", "match"), [
    ([on_axes(cog(), (0, 2), (0, 2))], r"laws: axes \[1, 3\] \(bearing 0 y, bearing 1 y\) are "
                                       "driven by no law"),
    ([on_axes(cog(), (0, 4), (0, 2))], r"cog.inputs: must be axis indices 0..3, got \[0, 4\]"),
    ([on_axes(cog(), (0, 2), (0, 0))], r"cog.outputs: an axis named more than once"),
    ([cog(), on_axes(cog(), (1, 3), (1, 3), "cog_y")],
     r"cog_y.outputs: axis 1 \(bearing 0\) is already driven by cog"),
])
def test_a_bank_with_laws_on_axes_wired_wrong_says_what_is_wrong(laws, match):
    with pytest.raises(ValueError, match=match):
        ControllerBank(bearings(2), DT, laws=laws)
