"""Discretisation (Tustin, ZOH) and the multi-axis sampled controller with current limit
and anti-windup, checked against closed forms and scipy.signal references."""

import numpy as np
import pytest
import scipy.signal

from amb_controller import (
    DiscreteController,
    DiscreteStateSpace,
    channel_tf,
    discretise,
    first_order_lag,
    pid_parallel,
    realise,
)

KC, TI, TD, TAU_D = 1.7, 0.05, 1.5e-3, 1.5e-4
KA, TAU_A = 1.0, 1.59e-4
DT = 1.0e-4                                          # 10 kHz controller
PID = {"kc": KC, "ti": TI, "td": TD, "tau_d": TAU_D, "form": "parallel"}
CHANNEL = channel_tf(pid_parallel(KC, TI, TD, TAU_D), KA, TAU_A)
PI_SETTINGS = {"kc": 1.0, "ti": 0.05}                # for the windup test


def run(ctrl, v):
    """Feed samples v (N, n_axes) and collect the outputs (N, n_axes)."""
    return np.array([ctrl.step(vk) for vk in v])


# --- discretisation ---------------------------------------------------------------------------


def test_zoh_of_a_first_order_lag_has_the_pole_exp_minus_dt_over_tau_and_exact_step():
    gain, tau = 2.5, 3.18e-5
    d = discretise(realise(first_order_lag(gain, tau)), DT, "zoh")
    assert d.method == "zoh" and d.dt == DT
    assert d.A[0, 0] == pytest.approx(np.exp(-DT / tau), rel=1e-14)
    # held unit step: y[k] = gain (1 - exp(-k dt / tau)) at every sample, y[0] = 0
    ctrl = DiscreteController(d, n_axes=1)
    y = run(ctrl, np.ones((12, 1)))[:, 0]
    k = np.arange(12)
    ref = gain * (1.0 - np.exp(-k * DT / tau))
    assert y[0] == 0.0
    assert y == pytest.approx(ref, rel=1e-13, abs=1e-15)


def test_zoh_keeps_the_dc_gain_and_matches_scipy_cont2discrete():
    law = channel_tf(pid_parallel(KC, None, TD, TAU_D), KA, TAU_A)    # PD: finite dc gain
    ss = realise(law)
    d = discretise(ss, DT, "zoh")
    dc = (d.C @ np.linalg.solve(np.eye(d.n_states) - d.A, d.B) + d.D)[0, 0]
    assert dc == pytest.approx(law.dc_gain, rel=1e-12)               # = kc ka
    ref = scipy.signal.cont2discrete((ss.A, ss.B, ss.C, ss.D), DT, method="zoh")
    for mine, theirs in zip((d.A, d.B, d.C, d.D), ref[:4], strict=True):
        assert np.allclose(mine, theirs, rtol=1e-12, atol=1e-15 * np.abs(theirs).max())


def test_tustin_maps_every_pole_by_the_bilinear_rule():
    ss = realise(CHANNEL)                                  # poles 0, -1/tau_d, -1/tau_a
    d = discretise(ss, DT)                                 # default method
    assert d.method == "tustin"
    s_poles = np.array([0.0, -1.0 / TAU_D, -1.0 / TAU_A])
    z_ref = (1.0 + s_poles * DT / 2) / (1.0 - s_poles * DT / 2)
    assert np.sort(d.poles.real) == pytest.approx(np.sort(z_ref), rel=1e-10, abs=1e-12)
    assert np.abs(d.poles.imag).max() < 1e-12
    assert np.sort(d.poles.real)[-1] == pytest.approx(1.0, abs=1e-13)   # integrator -> z = 1


def test_tustin_frequency_response_is_the_continuous_one_at_the_prewarped_frequency():
    ss = realise(CHANNEL)
    d = discretise(ss, DT, "tustin")
    w = np.array([1.0, 30.0, 300.0, 3000.0, 20000.0, 30000.0])      # rad/s, below pi/dt
    hd = d.frequency_response(w)[:, 0, 0]
    hc = CHANNEL(1j * 2.0 / DT * np.tan(w * DT / 2))                  # s = (2/dt) tan(w dt/2) j
    assert np.max(np.abs(hd - hc) / np.abs(hc)) < 1e-10
    ref = scipy.signal.cont2discrete((ss.A, ss.B, ss.C, ss.D), DT, method="bilinear")
    for mine, theirs in zip((d.A, d.B, d.C, d.D), ref[:4], strict=True):
        assert np.allclose(mine, theirs, rtol=1e-12, atol=1e-15 * np.abs(theirs).max())


def test_pure_gain_discretises_to_itself():
    for method in ("tustin", "zoh"):
        d = discretise(realise(first_order_lag(4.0, 0.0)), DT, method)
        assert d.n_states == 0 and d.D.tolist() == [[4.0]]
        y = run(DiscreteController(d, 2), np.array([[1.0, -2.0], [0.5, 0.0]]))
        assert y.tolist() == [[4.0, -8.0], [2.0, 0.0]]


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: discretise(realise(CHANNEL), 0.0), r"dt: sample time must be finite and > 0"),
        (lambda: discretise(realise(CHANNEL), -1e-4), r"dt: .*got -0\.0001"),
        (lambda: discretise(realise(CHANNEL), DT, "euler"), r"method: unknown .*'euler'"),
        (
            lambda: DiscreteController(discretise(realise(CHANNEL), DT), 0),
            r"n_axes: must be an integer >= 1",
        ),
        (
            lambda: DiscreteController(discretise(realise(CHANNEL), DT), 2, limit=0.0),
            r"limit: must be finite and > 0 \[A\]",
        ),
        (
            lambda: DiscreteController(discretise(realise(CHANNEL), DT), 2, gain_scale=-1.0),
            r"gain_scale: must be finite and >= 0",
        ),
        (
            lambda: DiscreteController(
                DiscreteStateSpace(np.eye(1), np.ones((1, 0)), np.ones((1, 1)), np.ones((1, 0)),
                                   DT, "zoh"),
                2,
            ),
            r"law: needs at least one input and one output, got 0 inputs",
        ),
        (
            lambda: DiscreteController(
                DiscreteStateSpace(np.eye(1), np.ones((1, 2)), np.ones((2, 1)), np.ones((2, 2)),
                                   DT, "zoh"),
                2, limit=[1.0, 2.0, 3.0],
            ),
            r"limit: need one value per output \(2\), got 3",
        ),
        (
            lambda: DiscreteController.from_settings(None, None, KA, TAU_A, DT, 2),
            r"neither",
        ),
    ],
)
def test_bad_discretisation_and_controller_settings_say_what_is_wrong(call, message):
    with pytest.raises(ValueError, match=message):
        call()


# --- the running controller -----------------------------------------------------------------


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_step_equals_scipy_dlsim_of_the_same_matrices(method):
    d = discretise(realise(CHANNEL), DT, method)
    rng = np.random.default_rng(7)
    v = rng.normal(size=400)
    ctrl = DiscreteController(d, n_axes=1)
    y = run(ctrl, v[:, None])[:, 0]
    _, ref, _ = scipy.signal.dlsim((d.A, d.B, d.C, d.D, DT), v)
    assert np.max(np.abs(y - ref[:, 0])) <= 1e-12 * np.abs(ref).max()


def test_axes_are_independent_and_each_matches_a_single_axis_run():
    d = discretise(realise(CHANNEL), DT)
    rng = np.random.default_rng(3)
    v = rng.normal(size=(300, 4))
    multi = run(DiscreteController(d, 4), v)
    for j in range(4):
        single = run(DiscreteController(d, 1), v[:, j : j + 1])[:, 0]
        assert np.max(np.abs(multi[:, j] - single)) <= 1e-13 * np.abs(single).max()
    # disturbing axis 2 alone changes nothing on the others
    v2 = v.copy()
    v2[50:, 2] += 10.0
    other = run(DiscreteController(d, 4), v2)
    assert np.array_equal(np.delete(other, 2, axis=1), np.delete(multi, 2, axis=1))
    assert not np.allclose(other[:, 2], multi[:, 2])


def test_gain_scale_multiplies_the_output_and_can_change_at_run_time():
    d = discretise(realise(CHANNEL), DT)
    v = np.random.default_rng(5).normal(size=(100, 2))
    base = run(DiscreteController(d, 2), v)
    scaled = run(DiscreteController(d, 2, gain_scale=2.5), v)
    assert np.max(np.abs(scaled - 2.5 * base)) <= 1e-14 * np.abs(scaled).max()
    ctrl = DiscreteController(d, 2)
    first = run(ctrl, v[:50])
    ctrl.gain_scale = 0.5
    second = run(ctrl, v[50:])
    assert np.array_equal(first, base[:50])
    assert np.max(np.abs(second - 0.5 * base[50:])) <= 1e-14 * np.abs(base).max()
    with pytest.raises(ValueError, match="gain_scale"):
        ctrl.gain_scale = float("inf")


def test_reset_zeroes_the_state_and_the_response_repeats():
    ctrl = DiscreteController.from_settings(PID, None, KA, TAU_A, DT, n_axes=2)
    v = np.random.default_rng(11).normal(size=(80, 2))
    a = run(ctrl, v)
    assert ctrl.state.shape == (3, 2) and np.abs(ctrl.state).max() > 0
    ctrl.reset()
    assert np.all(ctrl.state == 0.0)
    assert np.array_equal(run(ctrl, v), a)


def test_from_settings_is_the_discretised_controller_then_amplifier():
    ctrl = DiscreteController.from_settings(PID, None, KA, TAU_A, DT, n_axes=1, method="zoh")
    ref = discretise(realise(CHANNEL), DT, "zoh")
    for k in "ABCD":
        assert np.array_equal(getattr(ctrl.law, k), getattr(ref, k))
    with pytest.raises(ValueError, match=r"v: expected shape \(1,\)"):
        ctrl.step(np.zeros(2))


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_a_law_through_its_matrices_is_the_same_sampled_transfer_function(method):
    """A one-channel law with an input gain of 2 and the PID's kc halved goes through the
    general path (state space, then the amplifier in series): another realisation than
    that of the product transfer function, the same sampled transfer function (Tustin and
    the zero-order hold do not depend on the realisation) and the same poles."""
    from amb_controller.discrete import discrete_law

    half = {**PID, "kc": PID["kc"] / 2}
    law = discrete_law({"inputs": [0], "outputs": [0], "channels": [{"pid": half}],
                        "input_matrix": [[2.0]], "output_matrix": [[1.0]]},
                       [(KA, TAU_A)], DT, method)
    ref = discretise(realise(CHANNEL), DT, method)
    assert not np.allclose(law.A, ref.A)  # really another realisation
    w = 2 * np.pi * np.geomspace(1.0, 0.45 / DT, 60)
    got, want = law.frequency_response(w), ref.frequency_response(w)
    assert np.max(np.abs(got - want) / np.abs(want)) < 1e-10
    assert np.sort_complex(law.poles) == pytest.approx(np.sort_complex(ref.poles), abs=1e-12)


# --- saturation and anti-windup ----------------------------------------------------------------


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_anti_windup_leaves_saturation_promptly_when_the_error_reverses(method):
    """PI (kc 1, Ti 50 ms) + amplifier, limit 2 A: 0.5 s at +5 V, then -1 V.

    Without anti-windup the integral winds up to kc * 5 V * 0.5 s / Ti = 50 A; after the
    reversal the output u = kc (-1 + I) stays above 2 A until I has run down by 47 A at
    kc * 1 V / Ti = 20 A/s: 2.35 s = 23 500 samples. With clamping it leaves at once.
    """
    limit = 2.0
    v_hi = np.full((5000, 1), 5.0)
    v_lo = np.full((30000, 1), -1.0)

    def samples_to_leave(anti_windup):
        ctrl = DiscreteController.from_settings(
            PI_SETTINGS, None, KA, TAU_A, DT, 1, method=method, limit=limit,
            anti_windup=anti_windup,
        )
        hi = run(ctrl, v_hi)[:, 0]
        assert np.abs(hi).max() <= limit and hi[-1] == limit          # saturated throughout
        lo = run(ctrl, v_lo)[:, 0]
        return int(np.argmax(np.abs(lo) < limit)) + 1, lo

    k_aw, lo_aw = samples_to_leave(True)
    k_plain, _ = samples_to_leave(False)
    assert k_aw <= 3                                                    # 0.3 ms
    assert k_plain == pytest.approx(23500, rel=2e-3)                    # 2.35 s, closed form
    # The clamped integral was frozen where saturation began (the proportional part alone,
    # 5 V * kc, saturates within 2 samples), I ~ 0: from there u = kc (-1 + I) reaches -2 A
    # once I has fallen by 1 A at 20 A/s, 50 ms = 500 samples later, as an unlimited PI would.
    k_neg = int(np.argmax(lo_aw <= -limit))
    assert k_neg == pytest.approx(500, rel=0.03)


def test_anti_windup_controller_equals_the_plain_one_while_nothing_saturates():
    d = discretise(realise(CHANNEL), DT)
    v = 0.1 * np.random.default_rng(2).normal(size=(2000, 3))
    plain = run(DiscreteController(d, 3), v)
    assert np.abs(plain).max() < 5.0
    for anti_windup in (True, False):
        limited = run(DiscreteController(d, 3, limit=5.0, anti_windup=anti_windup), v)
        assert np.array_equal(limited, plain)                           # bit for bit


def test_saturation_clips_each_axis_at_the_limit_and_holds_only_that_axis():
    d = discretise(realise(CHANNEL), DT)
    v = np.zeros((400, 2))
    v[:, 0] = 3.0                                                       # axis 0 saturates
    v[:, 1] = 0.01 * np.sin(np.arange(400) * 0.05)                      # axis 1 does not
    limited = run(DiscreteController(d, 2, limit=1.0), v)
    free = run(DiscreteController(d, 2), v)
    assert np.abs(limited[:, 0]).max() == 1.0
    assert np.array_equal(limited[:, 1], free[:, 1])
