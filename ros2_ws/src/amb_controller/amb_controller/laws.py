"""Control laws of the AMB loop as transfer functions (eq. 9, 11-13).

The controller maps the sensor voltage ``v_x`` [V] to the amplifier command
``v_u`` [V]; the amplifier (eq. 9) maps ``v_u`` to the control current ``i_c``
[A]. With all gains positive the laws here are positive: the restoring sign
sits in the actuator force ``F = -k_i i_c + k_s x`` (eq. 7), so the loop's net
DC stiffness is ``k_i k_a k_c k_sens - k_s``. Times in s.

Error messages start with the offending parameter's name (``ti: must be > 0
...``); ``controller_tf`` prefixes ``pid.`` / ``tf.`` so a caller can prefix the
YAML path of the bearing.
"""

from __future__ import annotations

import math

from .transfer_function import TransferFunction

__all__ = [
    "channel_tf",
    "controller_tf",
    "first_order_lag",
    "pid_parallel",
    "pid_series",
    "polynomial_tf",
]


def _finite(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: must be a number, got {value!r}") from exc
    if not math.isfinite(x):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return x


def _pid_times(ti, td, tau_d) -> tuple[float | None, float, float | None]:
    """Validated (ti, td, tau_d); tau_d is None when td == 0 (no derivative term)."""
    if ti is not None:
        ti = _finite("ti", ti)
        if ti <= 0:
            raise ValueError(f"ti: must be > 0 [s] (None = no integral action), got {ti}")
    td = _finite("td", td)
    if td < 0:
        raise ValueError(f"td: must be >= 0 [s] (0 = no derivative action), got {td}")
    if td == 0:
        return ti, 0.0, None
    if tau_d is None:
        raise ValueError(f"tau_d: must be > 0 [s] when td > 0 (td = {td}), got None")
    tau_d = _finite("tau_d", tau_d)
    if tau_d <= 0:
        raise ValueError(
            f"tau_d: must be > 0 [s] when td > 0 (td = {td}): an ideal derivative is "
            f"not proper, got {tau_d}"
        )
    return ti, td, tau_d


def pid_parallel(kc: float, ti: float | None, td: float, tau_d: float | None) -> TransferFunction:
    """Realistic PID in parallel form (eq. 11), ``v_u / v_x`` [V/V]:

    ``kc (1 + 1/(s ti) + s td / (s tau_d + 1))``

    kc [-]: stationary gain; ti [s]: reset time, None = no integral term;
    td [s]: prediction time, 0 = no derivative term (tau_d then ignored);
    tau_d [s]: time constant of the derivative's causal pole, > 0 when td > 0.
    """
    kc = _finite("kc", kc)
    ti, td, tau_d = _pid_times(ti, td, tau_d)
    law = TransferFunction([1.0], [1.0])
    if ti is not None:
        law = law + TransferFunction([1.0], [ti, 0.0])
    if td > 0:
        law = law + TransferFunction([td, 0.0], [tau_d, 1.0])
    return law.scaled(kc)


def pid_series(kc: float, ti: float | None, td: float, tau_d: float | None) -> TransferFunction:
    """PID in series form (eq. 12): PI in series with a lead network, ``v_u / v_x`` [V/V]:

    ``(kc/ti) (s ti + 1)/s  (s td + 1)/(s tau_d + 1)``

    ti None drops the PI factor, giving ``kc (s td + 1)/(s tau_d + 1)``; td = 0
    drops the lead factor (tau_d ignored, as in ``pid_parallel``). For
    ``ti >> td > tau_d`` it approximates ``pid_parallel`` with the same numbers.
    Units as in ``pid_parallel``.
    """
    kc = _finite("kc", kc)
    ti, td, tau_d = _pid_times(ti, td, tau_d)
    law = TransferFunction([kc], [1.0])
    if ti is not None:
        law = law * TransferFunction([ti, 1.0], [ti, 0.0])       # (1/ti)(s ti + 1)/s
    if td > 0:
        law = law * TransferFunction([td, 1.0], [tau_d, 1.0])
    return law


def polynomial_tf(num, den) -> TransferFunction:
    """User transfer function (eq. 13), ``b_m s^m + ... + b_0`` over ``a_n s^n + ... + a_0``.

    Coefficients highest power first; ``den`` need not be monic. Proper
    (m <= n) required: ``ValueError`` naming both degrees otherwise.
    """
    try:
        return TransferFunction(num, den)
    except ValueError as exc:
        raise ValueError(f"eq. 13 controller: {exc}") from exc


def first_order_lag(gain: float, tau: float) -> TransferFunction:
    """``gain / (tau s + 1)`` (eq. 9 amplifier, eq. 10 sensor); tau [s] >= 0, 0 = pure gain."""
    gain = _finite("gain", gain)
    tau = _finite("tau", tau)
    if tau < 0:
        raise ValueError(f"tau: must be >= 0 [s] (0 = no lag), got {tau}")
    if tau == 0:
        return TransferFunction([gain], [1.0])
    return TransferFunction([gain], [tau, 1.0])


_PID_KEYS = {"kc", "ti", "td", "tau_d", "form"}


def controller_tf(pid: dict | None, tf: dict | None) -> TransferFunction:
    """The bearing's controller (eq. 11/12, eq. 13, or both in series), ``v_u / v_x`` [V/V].

    ``pid``: ``{kc, ti, td, tau_d, form}``, kc required; ti default None,
    td default 0, tau_d default None, form ``'parallel'`` (eq. 11, default) or
    ``'series'`` (eq. 12). ``tf``: ``{num, den}``. Unknown keys are errors.
    """
    if pid is None and tf is None:
        raise ValueError("controller: give pid, tf or both, got neither")
    law = None
    if pid is not None:
        unknown = set(pid) - _PID_KEYS
        if unknown:
            raise ValueError(
                f"pid: unknown key(s) {sorted(unknown)}, expected some of {sorted(_PID_KEYS)}"
            )
        if "kc" not in pid:
            raise ValueError("pid.kc: missing (the stationary gain is required)")
        form = pid.get("form", "parallel")
        if form not in ("parallel", "series"):
            raise ValueError(f"pid.form: must be 'parallel' or 'series', got {form!r}")
        build = pid_parallel if form == "parallel" else pid_series
        try:
            law = build(pid["kc"], pid.get("ti"), pid.get("td", 0.0), pid.get("tau_d"))
        except ValueError as exc:
            raise ValueError(f"pid.{exc}") from exc
    if tf is not None:
        unknown = set(tf) - {"num", "den"}
        if unknown:
            raise ValueError(f"tf: unknown key(s) {sorted(unknown)}, expected num, den")
        for key in ("num", "den"):
            if key not in tf:
                raise ValueError(f"tf.{key}: missing")
        try:
            user = TransferFunction(tf["num"], tf["den"])
        except ValueError as exc:
            raise ValueError(f"tf: {exc}") from exc
        law = user if law is None else law * user
    return law


def channel_tf(controller: TransferFunction, amp_gain: float, amp_tau: float) -> TransferFunction:
    """Controller then amplifier ``k_a / (tau_a s + 1)`` (eq. 9): what the controller node
    runs, from sensor voltage [V] to control current [A]. amp_gain [A/V], amp_tau [s]."""
    try:
        amplifier = first_order_lag(amp_gain, amp_tau)
    except ValueError as exc:
        raise ValueError(f"amplifier.{exc}") from exc
    return controller * amplifier
