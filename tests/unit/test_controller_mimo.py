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
