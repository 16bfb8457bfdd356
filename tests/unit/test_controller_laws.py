"""Control laws (eq. 9, 11-13), transfer-function algebra and the controllable
canonical realisation, checked against the paper's closed forms."""

import numpy as np
import pytest
import scipy.signal

from amb_controller import (
    StateSpace,
    TransferFunction,
    channel_tf,
    controller_tf,
    feedback,
    first_order_lag,
    pid_parallel,
    pid_series,
    polynomial_tf,
    realise,
    series,
)

# Times of the docs/machine_file.md example (Ti 50 ms, Td 1.5 ms, tau_d 0.15 ms, amplifier 0.159 ms)
# with a non-unit kc so that a dropped gain would show.
KC, TI, TD, TAU_D = 1.7, 0.05, 1.5e-3, 1.5e-4
KA, TAU_A = 1.0, 1.59e-4
# jw from 0.1 rad/s to 1e6 rad/s plus two points off the imaginary axis
S = np.concatenate([1j * np.logspace(-1, 6, 15), [-300.0 + 2000.0j, 5.0 - 40.0j]])


def rel_err(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b)))


def eq11(s, kc, ti, td, tau_d):
    integral = 0.0 if ti is None else 1.0 / (s * ti)
    derivative = 0.0 if td == 0 else s * td / (s * tau_d + 1.0)
    return kc * (1.0 + integral + derivative)


def eq12(s, kc, ti, td, tau_d):
    pi = kc if ti is None else kc / ti * (s * ti + 1.0) / s
    lead = 1.0 if td == 0 else (s * td + 1.0) / (s * tau_d + 1.0)
    return pi * lead


# --- eq. 11 / 12 / 13 frequency responses ---------------------------------------------------


@pytest.mark.parametrize(
    "ti, td, tau_d",
    [(TI, TD, TAU_D), (None, TD, TAU_D), (TI, 0.0, None), (None, 0.0, None), (0.2, 3e-3, 1e-3)],
)
def test_parallel_pid_equals_eq11_at_every_frequency(ti, td, tau_d):
    law = pid_parallel(KC, ti, td, tau_d)
    assert rel_err(law(S), eq11(S, KC, ti, td, tau_d)) < 1e-12
    assert law.order == (ti is not None) + (td > 0)        # one pole per integral / lag term


@pytest.mark.parametrize(
    "ti, td, tau_d",
    [(TI, TD, TAU_D), (None, TD, TAU_D), (TI, 0.0, None), (None, 0.0, None), (0.2, 3e-3, 1e-3)],
)
def test_series_pid_equals_eq12_at_every_frequency(ti, td, tau_d):
    law = pid_series(KC, ti, td, tau_d)
    assert rel_err(law(S), eq12(S, KC, ti, td, tau_d)) < 1e-12


def test_series_form_approximates_parallel_when_ti_much_larger_than_td_larger_than_tau_d():
    par, ser = pid_parallel(KC, TI, TD, TAU_D), pid_series(KC, TI, TD, TAU_D)
    # Expanding eq. 12 minus eq. 11 over the common denominator s Ti (s tau_d + 1):
    #   series - parallel = kc ((Td - tau_d)/Ti - s tau_d) / (s tau_d + 1)
    diff = KC * ((TD - TAU_D) / TI - S * TAU_D) / (S * TAU_D + 1.0)
    assert np.max(np.abs(ser(S) - par(S) - diff) / np.abs(par(S))) < 1e-12
    # Same poles (0 and -1/tau_d); the zeros agree to O(Td/Ti).
    assert np.sort(ser.poles) == pytest.approx(np.sort(par.poles), rel=1e-12, abs=1e-12)
    # Size of the difference relative to eq. 11. Well below 1/Ti, where eq. 11 ~ kc/(s Ti),
    # it is w (Td - tau_d); it stays near (Td - tau_d)/Ti = 2.7 % through mid band (3.2 % at
    # the PID's centre 1/sqrt(Ti Td)), and rises to tau_d/(Td + tau_d) = 1/11 as s -> inf
    # (kc against kc (1 + Td/tau_d)).
    for w in (0.01, 0.1, 1.0):
        rel = abs(ser(1j * w) - par(1j * w)) / abs(par(1j * w))
        assert rel == pytest.approx(w * (TD - TAU_D), rel=2e-3)
    centre = 1j / np.sqrt(TI * TD)
    rel_centre = abs(ser(centre) - par(centre)) / abs(par(centre))
    assert rel_centre == pytest.approx(0.031977, rel=1e-4)       # the closed form above
    w = 1j * np.logspace(-1, 8, 2000)
    rel = np.abs(ser(w) - par(w)) / np.abs(par(w))
    assert rel.max() == pytest.approx(TAU_D / (TD + TAU_D), rel=1e-6)
    assert rel[np.abs(w) < 0.1 / TD].max() < 1.1 * (TD - TAU_D) / TI


def test_user_polynomial_tf_equals_eq13_and_is_normalised_to_a_monic_denominator():
    num, den = [2.0, 3.0e3, 5.0e6], [4.0, 8.0e3, 6.0e6, 1.0e9]
    law = polynomial_tf(num, den)
    ref = np.polyval(num, S) / np.polyval(den, S)
    assert rel_err(law(S), ref) < 1e-12
    assert law.den[0] == 1.0
    assert law.den.tolist() == pytest.approx([1.0, 2.0e3, 1.5e6, 2.5e8], rel=1e-15)
    assert law.dc_gain == pytest.approx(5.0e6 / 1.0e9, rel=1e-15)


def test_leading_zero_coefficients_are_stripped_before_the_degree_check():
    law = polynomial_tf([0.0, 0.0, 1.0], [0.0, 1.0e-4, 1.0])
    assert law.num.tolist() == [1.0e4] and law.den.tolist() == [1.0, 1.0e4]
    assert law.order == 1


def test_amplifier_lag_and_channel_are_eq9_after_the_controller():
    lag = first_order_lag(KA, TAU_A)
    assert rel_err(lag(S), KA / (S * TAU_A + 1.0)) < 1e-12
    chan = channel_tf(pid_parallel(KC, TI, TD, TAU_D), KA, TAU_A)
    ref = eq11(S, KC, TI, TD, TAU_D) * KA / (S * TAU_A + 1.0)
    assert rel_err(chan(S), ref) < 1e-12
    assert chan.order == 3
    assert chan.num.size - 1 == 2                     # strictly proper: the amplifier rolls off


def test_zero_time_constant_lag_is_a_pure_gain_of_order_zero():
    lag = first_order_lag(3.5, 0.0)
    assert lag.order == 0 and lag.dc_gain == 3.5
    ss = lag.to_state_space()
    assert ss.A.shape == (0, 0) and ss.B.shape == (0, 1) and ss.C.shape == (1, 0)
    assert ss.D.tolist() == [[3.5]]
    assert ss.frequency_response(10j)[0, 0] == 3.5


# --- dc gains -------------------------------------------------------------------------------


def test_dc_gains_follow_the_integral_action():
    assert pid_parallel(KC, TI, TD, TAU_D).dc_gain == np.inf        # pole at s = 0
    assert pid_series(KC, TI, TD, TAU_D).dc_gain == np.inf
    assert pid_parallel(KC, None, TD, TAU_D).dc_gain == pytest.approx(KC, rel=1e-15)
    assert pid_series(KC, None, TD, TAU_D).dc_gain == pytest.approx(KC, rel=1e-15)
    pd_chan = channel_tf(pid_parallel(KC, None, TD, TAU_D), 2.5, TAU_A)
    assert pd_chan.dc_gain == pytest.approx(KC * 2.5, rel=1e-15)     # kc ka
    assert pid_parallel(-KC, TI, 0.0, None).dc_gain == -np.inf
    # a zero at the origin cancelling the pole: s/(s(s+2)) -> 1/2
    assert TransferFunction([1.0, 0.0], [1.0, 2.0, 0.0]).dc_gain == pytest.approx(0.5)
    assert TransferFunction([1.0, 0.0], [1.0, 2.0]).dc_gain == 0.0


# --- controller settings (the YAML controller section) ----------------------------------------


def test_controller_settings_build_pid_tf_or_both_in_series():
    pid = {"kc": KC, "ti": TI, "td": TD, "tau_d": TAU_D, "form": "parallel"}
    tf = {"num": [1.0], "den": [1.0e-4, 1.0]}
    both = controller_tf(pid, tf)
    ref = eq11(S, KC, TI, TD, TAU_D) / (1.0e-4 * S + 1.0)
    assert rel_err(both(S), ref) < 1e-12
    alone = controller_tf(None, tf)
    assert rel_err(alone(S), 1.0 / (1.0e-4 * S + 1.0)) < 1e-12
    ser = controller_tf({**pid, "form": "series"}, None)
    assert rel_err(ser(S), eq12(S, KC, TI, TD, TAU_D)) < 1e-12
    pd = controller_tf({"kc": KC, "td": TD, "tau_d": TAU_D}, None)      # ti absent: no integral
    assert rel_err(pd(S), eq11(S, KC, None, TD, TAU_D)) < 1e-12


def test_controller_settings_errors_name_the_field():
    with pytest.raises(ValueError, match="neither"):
        controller_tf(None, None)
    with pytest.raises(ValueError, match=r"pid\.ti: must be > 0.*got -0\.1"):
        controller_tf({"kc": 1.0, "ti": -0.1}, None)
    with pytest.raises(ValueError, match=r"pid\.form: .*'serial'"):
        controller_tf({"kc": 1.0, "form": "serial"}, None)
    with pytest.raises(ValueError, match=r"pid: unknown key.*'kd'"):
        controller_tf({"kc": 1.0, "kd": 2.0}, None)
    with pytest.raises(ValueError, match=r"pid\.kc: missing"):
        controller_tf({"ti": 1.0}, None)
    with pytest.raises(ValueError, match=r"tf: .*degree m=2 exceeds denominator degree n=1"):
        controller_tf(None, {"num": [1.0, 0.0, 0.0], "den": [1.0, 1.0]})
    with pytest.raises(ValueError, match=r"tf\.den: missing"):
        controller_tf(None, {"num": [1.0]})
    with pytest.raises(ValueError, match=r"amplifier\.tau: must be >= 0.*got -1e-05"):
        channel_tf(pid_parallel(1.0, None, 0.0, None), 1.0, -1e-5)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: pid_parallel(1.0, 0.0, 0.0, None), r"ti: must be > 0 \[s\].*got 0\.0"),
        (lambda: pid_series(1.0, -1.0, 0.0, None), r"ti: must be > 0 \[s\].*got -1\.0"),
        (lambda: pid_parallel(1.0, 0.05, 1e-3, 0.0), r"tau_d: must be > 0 \[s\] when td > 0"),
        (lambda: pid_series(1.0, 0.05, 1e-3, -1e-4), r"tau_d: must be > 0 \[s\] when td > 0"),
        (lambda: pid_parallel(1.0, 0.05, 1e-3, None), r"tau_d: must be > 0 .*got None"),
        (lambda: pid_parallel(1.0, 0.05, -1e-3, 1e-4), r"td: must be >= 0"),
        (lambda: pid_parallel(float("nan"), 0.05, 0.0, None), r"kc: must be finite"),
        (lambda: first_order_lag(1.0, -2.0), r"tau: must be >= 0 \[s\].*got -2\.0"),
        (lambda: polynomial_tf([1.0, 2.0, 3.0], [1.0, 1.0]), r"m=2 exceeds denominator degree n=1"),
        (lambda: TransferFunction([1.0, 0.0], [2.0]), r"not proper.*m=1.*n=0"),
        (lambda: TransferFunction([1.0], [0.0, 0.0]), r"den: .*identically zero"),
        (lambda: TransferFunction([1.0j], [1.0]), r"num: coefficients must be real"),
    ],
)
def test_bad_law_parameters_raise_errors_that_say_what_is_wrong(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_derivative_time_zero_ignores_tau_d_in_both_forms():
    for build in (pid_parallel, pid_series):
        a, b = build(KC, TI, 0.0, None), build(KC, TI, 0.0, 1e-3)
        assert a.num.tolist() == b.num.tolist() and a.den.tolist() == b.den.tolist()


# --- transfer-function algebra ----------------------------------------------------------------


def test_series_product_scaling_and_sum_of_transfer_functions():
    g = first_order_lag(2.0, 1e-3)
    h = polynomial_tf([1.0, 10.0], [1.0, 100.0])
    assert rel_err((g * h)(S), g(S) * h(S)) < 1e-12
    assert rel_err((g + h)(S), g(S) + h(S)) < 1e-12
    assert rel_err(g.scaled(-3.0)(S), -3.0 * g(S)) < 1e-15
    assert rel_err((3.0 * g)(S), 3.0 * g(S)) < 1e-15
    assert isinstance(g(1j), complex)
    assert g(np.array([1j, 2j])).shape == (2,)
    with pytest.raises(ValueError):
        g.num[0] = 5.0                                   # frozen: arrays are read-only


# --- realisation in controllable canonical form ------------------------------------------------


LAWS = {
    "pid parallel": pid_parallel(KC, TI, TD, TAU_D),
    "pid series": pid_series(KC, TI, TD, TAU_D),
    "channel": channel_tf(pid_parallel(KC, TI, TD, TAU_D), KA, TAU_A),
    "eq13 biproper": polynomial_tf([2.0, 3.0e3, 5.0e6, 7.0e8], [4.0, 8.0e3, 6.0e6, 1.0e9]),
    "lag": first_order_lag(KA, TAU_A),
}


@pytest.mark.parametrize("name", sorted(LAWS))
def test_realisation_reproduces_the_transfer_function(name):
    law = LAWS[name]
    ss = realise(law)
    n = ss.n_states
    assert n == law.order
    for s in S:
        g = (ss.C @ np.linalg.solve(s * np.eye(n) - ss.A, ss.B) + ss.D)[0, 0]
        assert abs(g - law(s)) <= 1e-12 * abs(law(s))
    assert rel_err(ss.frequency_response(S)[:, 0, 0], law(S)) < 1e-12


@pytest.mark.parametrize("name", sorted(LAWS))
def test_realisation_is_in_controllable_canonical_companion_form(name):
    law = LAWS[name]
    ss = realise(law)
    n = ss.n_states
    # first row -a1..-an, ones on the subdiagonal, zeros elsewhere; B = e1; D = b0
    assert ss.A[0].tolist() == (-law.den[1:]).tolist()
    assert np.array_equal(ss.A[1:], np.eye(n - 1, n))
    assert ss.B[:, 0].tolist() == [1.0] + [0.0] * (n - 1)
    b = np.concatenate([np.zeros(n + 1 - law.num.size), law.num])
    assert ss.D[0, 0] == b[0]
    assert ss.C[0] == pytest.approx(b[1:] - b[0] * law.den[1:], rel=1e-15)
    # the controllability matrix [B AB ... A^(n-1)B] is unit upper triangular: det 1
    ctrb = np.hstack([np.linalg.matrix_power(ss.A, k) @ ss.B for k in range(n)])
    assert np.allclose(np.tril(ctrb, -1), 0.0) and np.all(np.diag(ctrb) == 1.0)
    # and it is the form scipy.signal.tf2ss produces
    ref = scipy.signal.tf2ss(law.num, law.den)
    for mine, theirs in zip((ss.A, ss.B, ss.C, ss.D), ref, strict=True):
        assert np.allclose(mine, theirs, rtol=1e-14, atol=0.0)
    assert np.sort_complex(ss.poles) == pytest.approx(np.sort_complex(law.poles), rel=1e-9)


def test_state_space_series_and_feedback_match_the_transfer_function_algebra():
    g = LAWS["channel"]
    plant = polynomial_tf([5.0e3], [1.0, 0.0, -4.0e5])                  # unstable 1/(s^2 - w^2)
    sensor = first_order_lag(1.0e4 * 1e-4, 3.18e-5)
    loop = series(realise(g), realise(plant))
    assert loop.n_states == 5
    assert rel_err(loop.frequency_response(S)[:, 0, 0], g(S) * plant(S)) < 1e-11
    # states: the first system's first (python-control order)
    assert np.array_equal(loop.A[:3, :3], realise(g).A)
    closed = feedback(loop, realise(sensor))
    L = g(S) * plant(S)
    ref = L / (1.0 + L * sensor(S))
    assert rel_err(closed.frequency_response(S)[:, 0, 0], ref) < 1e-10
    # a biproper return path exercises the D D term
    back = polynomial_tf([2.0, 1.0], [1.0, 3.0])
    fb = realise(g).feedback(realise(back), sign=+1)
    ref = g(S) / (1.0 - g(S) * back(S))
    assert rel_err(fb.frequency_response(S)[:, 0, 0], ref) < 1e-10


def test_state_space_shapes_are_checked():
    with pytest.raises(ValueError, match="A: must be square"):
        StateSpace(np.zeros((2, 3)), np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)))
    with pytest.raises(ValueError, match="D: must have shape"):
        StateSpace(np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((2, 1)))
    with pytest.raises(ValueError, match="series: the second system has 2 inputs"):
        realise(LAWS["lag"]).series(
            StateSpace(np.zeros((1, 1)), np.zeros((1, 2)), np.zeros((1, 1)), np.zeros((1, 2)))
        )
