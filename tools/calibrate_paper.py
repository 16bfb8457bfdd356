"""Calibrate a reconstructed rotor to the numerical example of the paper.

The paper (Genta et al., see docs/paper/README.md, "NUMERICAL EXAMPLE") gives results
but neither the geometry nor the controller gains of its electric motor on a five-axis
magnetic suspension. This tool starts from a documented, physically plausible layout
(INITIAL below), fits 13 parameters to the paper's 18 published numbers with
``scipy.optimize.least_squares`` on log-parameters (relative residuals), writes
``config/machines/five_axis_motor.yaml`` and ``docs/paper/calibration.md``.

How the paper's numbers are read (see docs/paper/README.md):

* Fig. 3b/3c list, per mode, the *critical speed*: the spin speed at which the
  forward whirl frequency equals the spin speed (whirl = Omega), in rpm. The decay rate
  given with each mode is the decay at that critical speed.
* Fig. 3b is the open-loop (free-free, no bearings) rotor; Fig. 3c the closed loop.
* The two "controller modes" (7290, 7350 rpm, decay ~20 930 1/s) are the two nearly
  critically damped complex pairs, one per bearing, formed by the amplifier pole and
  the derivative-filter pole of each loop (s ~ -20 930 +- 765 j 1/s).
* Table I ("numerical") is the whirl frequency Im(s)/2pi of the closed loop at
  standstill, in Hz. The step from 47.9/60.8/419/855 Hz at rest to 2990/3880/25860/54810
  rpm (49.8/64.7/431/913.5 Hz) at the critical speeds is the gyroscopic stiffening of the
  forward whirl.

Deterministic: fixed initial point, fixed bounds, no random numbers.
Run: ``PYTHONPATH=... .venv/bin/python tools/calibrate_paper.py`` (< 1 min; ``--from-scratch``
~2-3 min).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg as la
import yaml
from scipy.optimize import least_squares
from scipy.signal import tf2ss

ROOT = Path(__file__).resolve().parents[1]
for _p in ("amb_model", "amb_controller", "amb_analysis"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / _p))

from amb_analysis.closed_loop import closed_loop  # noqa: E402
from amb_model.machine import Machine  # noqa: E402
from amb_model.plant import modal_plant  # noqa: E402

YAML_PATH = ROOT / "config" / "machines" / "five_axis_motor.yaml"
MD_PATH = ROOT / "docs" / "paper" / "calibration.md"
RPM = np.pi / 30.0
HZ = 2 * np.pi

# ---------------------------------------------------------------------------------------
# Fixed data (not fitted): materials, AMB actuator, sensor, amplifier gain, integral time.
STEEL = {"E": 2.11e11, "nu": 0.3, "rho": 7810.0}
ACTUATOR = {"K": 5.2e-6, "i0": 3.0, "c": 5.0e-4, "max_current": 6.0}  # ki 250 N/A, ks 1.5e6 N/m
ACTUATOR_KI = 4 * ACTUATOR["K"] * ACTUATOR["i0"] / ACTUATOR["c"] ** 2       # 249.6 N/A
ACTUATOR_KS = 4 * ACTUATOR["K"] * ACTUATOR["i0"] ** 2 / ACTUATOR["c"] ** 3  # 1.50e6 N/m
SENSOR_GAIN = 1.0e4                        # V/m: 10 V/mm inductive probe
AMP_GAIN = 1.0                             # A/V transconductance amplifier
TI = 0.1                                   # s, integral (reset) time of both PIDs
CLEARANCE = 2.5e-4                         # m, auxiliary (touch-down) bearing clearance
# Material (rotating, stiffness-proportional) damping C_r = beta K_shaft. The paper neglects
# it; with beta = 0 the loop's phase lag leaves the 3rd and 4th bending modes (1.7, 2.2 kHz,
# above the loop bandwidth) with negative decay and the ~20 Guyan modes above 4 kHz within
# +-0.05 1/s of the axis. beta = 4e-7 s (loss factor 3e-3 at 1.7 kHz, 1e-3 at 420 Hz, the
# order of a shrink-fitted laminated rotor) stabilises them. It does not change any fitted
# quantity at a forward critical speed (there whirl = spin and internal damping does no
# work), so the paper's "other critical speeds ... negative decay rates" stays true.
ROTATING_DAMPING = 4.0e-7  # s
E_UNBALANCE = 1.0e-6                       # m, eccentricity of the motor core (paper)

# ---------------------------------------------------------------------------------------
# Fitted parameters: name, initial value (the documented starting layout), bounds, unit.
# The motor rotor (laminations, cage, end rings) is a lumped mass at node 6 with its own
# m, Jp and Jt (Jt = Jp / 2 + jt_len, jt_len >= 0: a body of revolution has Jt >= Jp / 2);
# this unties the rigid-body inertia from the core-seat length, so that the bearing
# positions relative to the centre of mass, the total Jt and Jp can be set independently.
PARAMS = [
    # geometry
    ("d_shaft", 0.046, (0.028, 0.090), "m", "shaft OD (plain shaft sections)"),
    ("L_drive", 0.085, (0.015, 0.200), "m", "drive-end stub: hub (node 0) to sensor A (element 0)"),
    ("gap_A", 0.020, (0.002, 0.100), "m", "sensor A to lamination stack A (element 1)"),
    ("L_core", 0.245, (0.060, 0.400), "m", "motor core seat length (4 elements)"),
    ("L_mid", 0.040, (0.010, 0.250), "m", "shaft between motor seat and stack B (4 elements)"),
    ("gap_B", 0.045, (0.002, 0.150), "m", "lamination stack B to sensor B (element 14)"),
    ("L_nde", 0.060, (0.015, 0.200), "m", "sensor B to thrust disk (3 elements)"),
    ("L_end", 0.080, (0.015, 0.200), "m", "thrust disk to non-drive shaft end (4 elements)"),
    ("m_hub", 1.20, (0.10, 6.00), "kg", "coupling hub at the drive end (node 0)"),
    ("D_disk", 0.120, (0.070, 0.250), "m", "thrust disk OD (15 mm thick, steel)"),
    ("m_core", 18.0, (3.0, 45.0), "kg", "motor rotor (laminations + cage) mass, node 6"),
    ("jp_core", 0.06, (0.005, 0.8), "kg m^2", "motor rotor polar moment"),
    ("jt_len", 0.25, (0.002, 4.0), "kg m^2", "motor rotor Jt - Jp/2 (length part of Jt)"),
    # control
    ("kc_A", 1.058, (0.5, 4.0), "-", "PID gain, bearing A"),
    ("kc_B", 1.369, (0.5, 4.0), "-", "PID gain, bearing B"),
    ("td_A", 3.7e-4, (5e-5, 2e-3), "s", "derivative time, bearing A"),
    ("td_B", 4.17e-4, (5e-5, 2e-3), "s", "derivative time, bearing B"),
    ("lead_A", 1.52, (1.5, 20.0), "-", "lead ratio Td / tau_d, bearing A (>= 1.5: a real lead)"),
    ("lead_B", 1.51, (1.5, 20.0), "-", "lead ratio Td / tau_d, bearing B (>= 1.5: a real lead)"),
    ("tau", 4.8e-5, (2e-5, 1e-4), "s", "sensor = amplifier time constant (tied, both bearings)"),
]
NAMES = [p[0] for p in PARAMS]
X0 = np.array([p[1] for p in PARAMS])
LO = np.array([p[2][0] for p in PARAMS])
HI = np.array([p[2][1] for p in PARAMS])
GEOMETRY = NAMES[:13]
LOOP = NAMES[13:]

# Targets: key, paper value, unit, tolerance (relative), description
TARGETS = [
    ("open_crit_f1", 25780.0, "rpm", 0.02, "free-free critical speed, 1st flexible (Fig. 3b)"),
    ("open_crit_f2", 54890.0, "rpm", 0.02, "free-free critical speed, 2nd flexible (Fig. 3b)"),
    ("crit_r1", 2990.0, "rpm", 0.05, "with PID: 1st rigid-body critical speed (Fig. 3c)"),
    ("crit_r2", 3880.0, "rpm", 0.05, "with PID: 2nd rigid-body critical speed"),
    ("decay_r1", 17.4, "1/s", 0.20, "decay rate of the 1st rigid-body mode at its critical speed"),
    ("decay_r2", 28.9, "1/s", 0.20, "decay rate of the 2nd rigid-body mode at its critical speed"),
    ("crit_c1", 7290.0, "rpm", 0.02, "1st controller mode (whirl = speed)"),
    ("crit_c2", 7350.0, "rpm", 0.02, "2nd controller mode (whirl = speed)"),
    ("decay_c1", 20930.0, "1/s", 0.20, "decay rate of the 1st controller mode"),
    ("decay_c2", 20930.0, "1/s", 0.20, "decay rate of the 2nd controller mode"),
    ("crit_f1", 25860.0, "rpm", 0.02, "with PID: 1st flexible critical speed"),
    ("crit_f2", 54810.0, "rpm", 0.02, "with PID: 2nd flexible critical speed"),
    ("decay_f1", 1.86, "1/s", 0.20, "decay rate of the 1st flexible mode at its critical speed"),
    ("decay_f2", 1.34, "1/s", 0.20, "decay rate of the 2nd flexible mode at its critical speed"),
    ("rest_r1", 47.9, "Hz", 0.02, "Table I: 1st frequency at standstill (numerical)"),
    ("rest_r2", 60.8, "Hz", 0.02, "Table I: 2nd frequency at standstill"),
    ("rest_f1", 419.0, "Hz", 0.02, "Table I: 3rd frequency at standstill"),
    ("rest_f2", 855.0, "Hz", 0.02, "Table I: 4th frequency at standstill"),
]
TARGET_KEYS = [t[0] for t in TARGETS]
RIGID_KEYS = TARGET_KEYS[2:10] + ["rest_r1", "rest_r2"]
FLEX_KEYS = ["open_crit_f1", "open_crit_f2", "crit_f1", "crit_f2", "decay_f1", "decay_f2",
             "rest_f1", "rest_f2"]
# Stability over 0-40 000 rpm (all modes of the full model): a one-sided residual that is
# zero once the smallest decay rate exceeds STABILITY_MARGIN.
STABILITY_RPM = (0.0, 10_000.0, 20_000.0, 30_000.0, 40_000.0)
STABILITY_MARGIN = 0.3  # 1/s
STABILITY_HZ = np.inf  # modes below this whirl frequency enter the stability residual
RESIDUAL_KEYS = [*TARGET_KEYS, "stability"]
# Weights of the relative residuals in the fit: 1 / tolerance, so that every target
# is measured in units of its own tolerance.
WEIGHTS = np.array([1.0 / t[3] for t in TARGETS])

# Layout (0-based nodes, 22 elements, 23 nodes):
#  0 coupling hub | 1 sensor A | 3 actuator A (laminations 2-4) | 4-8 motor, centre 6 |
#  8-12 shaft | 13 actuator B (laminations 12-14) | 15 sensor B | 18 thrust disk | 22 end
NODE_MOTOR, NODE_SENSOR_B, NODE_DISK = 6, 15, 18
L_STACK = 0.050  # AMB lamination stack length (2 elements), actuator at its centre


def machine_dict(p: dict[str, float], n_modes: int | None = 5) -> dict:
    """The machine description (docs/machine_file.md shape) for parameter values ``p``."""
    d = p["d_shaft"]
    d_lam = d + 0.015  # AMB rotor lamination sleeve: shaft + 7.5 mm radial (mass + stiffness)
    d_core_shaft = d + 0.010  # shaft seat under the motor core

    def el(length, od, n=1, idia=0.0):  # length: whole section, split in n
        e = {"length": float(length), "od": float(od), "material": "steel"}
        if idia:
            e["id"] = float(idia)
        if n > 1:
            e["n"] = n
        return e

    elements = [
        el(p["L_drive"], d - 0.010),     # 0-1  drive end (coupling seat) to sensor A
        el(p["gap_A"], d),               # 1-2  sensor A -> lamination stack A
        el(L_STACK, d_lam, 2),           # 2-4  AMB A laminations, actuator A at node 3
        el(p["L_core"], d_core_shaft, 4),  # 4-8  motor core seat, centre node 6
        el(p["L_mid"], d, 4),            # 8-12 shaft
        el(L_STACK, d_lam, 2),           # 12-14 AMB B laminations, actuator B at node 13
        el(p["gap_B"], d),               # 14-15 -> sensor B at node 15
        el(p["L_nde"], d, 3),            # 15-18 -> thrust disk at node 18
        el(p["L_end"], d - 0.010, 4),    # 18-22 axial sensor target, shaft end
    ]
    # motor rotor: lumped (no bending stiffness), its own m, Jp, Jt
    m_core, jp_core = p["m_core"], p["jp_core"]
    jt_core = jp_core / 2 + p["jt_len"]
    # thrust disk: steel, 15 mm thick, bore d
    Dd, t = p["D_disk"], 0.015
    m_disk = STEEL["rho"] * np.pi / 4 * (Dd**2 - d**2) * t
    jp_disk = m_disk * (Dd**2 + d**2) / 8
    jt_disk = jp_disk / 2 + m_disk * t**2 / 12
    masses = [
        {"node": 0, "m": float(p["m_hub"]), "jp": float(p["m_hub"] * 0.035**2 / 2),
         # coupling hub, OD 100 mm, 40 mm long
         "jt": float(p["m_hub"] * (0.035**2 / 4 + 0.04**2 / 12))},
        {"node": NODE_MOTOR, "m": float(m_core), "jp": float(jp_core), "jt": float(jt_core)},
        {"node": NODE_DISK, "m": float(m_disk), "jp": float(jp_disk), "jt": float(jt_disk)},
    ]

    def bearing(name, act, sen, kc, td, tau_d):
        return {
            "name": name, "actuator_node": act, "sensor_node": sen,
            "actuator": dict(ACTUATOR),
            "sensor": {"gain": SENSOR_GAIN, "tau": float(p["tau"])},
            "amplifier": {"gain": AMP_GAIN, "tau": float(p["tau"])},
            "controller": {"pid": {"kc": float(kc), "ti": TI, "td": float(td),
                                   "tau_d": float(tau_d), "form": "parallel"}},
            "clearance": CLEARANCE,
        }

    return {
        "name": "five_axis_motor",
        "materials": {"steel": dict(STEEL)},
        "rotor": {"beam_theory": "timoshenko", "rotating_damping": ROTATING_DAMPING,
                  "elements": elements, "masses": masses},
        "magnetic_bearings": [bearing("A", 3, 1, p["kc_A"], p["td_A"], p["td_A"] / p["lead_A"]),
                              bearing("B", 13, NODE_SENSOR_B, p["kc_B"], p["td_B"],
                                      p["td_B"] / p["lead_B"])],
        "unbalance": [{"node": NODE_MOTOR, "me": float(m_core * E_UNBALANCE), "phase": 0.0}],
        "gravity": False,
        "model": {"guyan": True, "n_modes": n_modes},
    }


def rigid_properties(d: dict) -> dict[str, float]:
    """Rigid-body data of a machine dict: mass, Jt about the centre of mass, Jp, and the
    axial positions of actuators and sensors measured from the centre of mass."""
    z, parts = [0.0], []  # node positions; parts: (m, z, jt_own, jp)
    for e in d["rotor"]["elements"]:
        n = e.get("n", 1)
        le = e["length"] / n
        od, idia = e["od"], e.get("id", 0.0)
        rho = d["materials"][e["material"]]["rho"]
        for _ in range(n):
            m = rho * np.pi / 4 * (od**2 - idia**2) * le
            parts.append((m, z[-1] + le / 2, m * ((od**2 + idia**2) / 16 + le**2 / 12),
                          m * (od**2 + idia**2) / 8))
            z.append(z[-1] + le)
    parts += [(q["m"], z[q["node"]], q["jt"], q["jp"]) for q in d["rotor"]["masses"]]
    m = sum(q[0] for q in parts)
    zg = sum(q[0] * q[1] for q in parts) / m
    jt = sum(q[2] + q[0] * (q[1] - zg) ** 2 for q in parts)
    out = {"m": m, "Jt": jt, "Jp": sum(q[3] for q in parts)}
    for b, key in zip(d["magnetic_bearings"], ("A", "B"), strict=True):
        out[f"z{key.lower()}"] = z[b["actuator_node"]] - zg
        out[f"s{key.lower()}"] = z[b["sensor_node"]] - zg
    return out


# ---------------------------------------------------------------------------------------
# Metrics: what the model says for each target.

def _crit(A, s0: complex, iters: int = 6) -> complex:
    """Follow the eigenvalue that is s0 at rest to the speed where Im s = Omega.

    f(Omega) = Im s(Omega) - Omega is smooth and nearly linear (small gyroscopic
    effect): one fixed-point step, then secant steps, eigenvalue picked by proximity."""
    def at(omega, guess):
        ev = la.eigvals(A(omega), check_finite=False)
        return ev[np.argmin(np.abs(ev - guess))]

    w0 = max(s0.imag, 1.0)
    s = at(w0, s0)
    f0 = s.imag - w0
    w1 = s.imag
    for _ in range(iters):
        s_new = at(w1, s)
        f1 = s_new.imag - w1
        s = s_new
        if abs(f1) < 1e-7 * w1 or f1 == f0:
            break
        w0, w1, f0 = w1, w1 - f1 * (w1 - w0) / (f1 - f0), f1
    return s


def metrics(machine: Machine) -> dict[str, float]:
    """Every target quantity of the model (rpm, Hz, 1/s as in TARGETS)."""
    out: dict[str, float] = {}
    # open loop (free-free, no bearings)
    op = modal_plant(machine, bearings=False)
    s = la.eigvals(op.A(0.0))
    flex = np.sort(s[s.imag > 50 * HZ].imag)
    for key, w in zip(("open_crit_f1", "open_crit_f2"), flex[:2], strict=True):
        out[key] = _crit(op.A, 1j * w).imag / RPM
    # closed loop
    cl = closed_loop(machine)
    s = la.eigvals(cl.A(0.0))
    pos = s[s.imag > 1.0]
    mech = pos[pos.real > -3000.0]
    mech = mech[np.argsort(mech.imag)]
    for key, sm in zip(("r1", "r2", "f1", "f2"), mech[:4], strict=False):
        out[f"rest_{key}"] = sm.imag / HZ
        sc = _crit(cl.A, sm)
        out[f"crit_{key}"] = sc.imag / RPM
        out[f"decay_{key}"] = -sc.real
    # Controller modes: with tau_s = tau_a = tau each loop has (tau s + 1)^2 + L_hf = 0 near
    # s = -1/tau, so s ~ (-1 +- j sqrt(L_hf)) / tau: a heavily damped complex pair whose
    # whirl is set by the high-frequency loop gain, one per rigid-body shape (cylindrical,
    # conical). The forward members (Im s > 0) nearest to -1/tau are taken; a missing
    # pair (turned into two real poles) reads as whirl 0.
    tau = machine.magnetic_bearings[0].sensor.tau
    fast = s[(s.imag > 1.0) & (s.real < -0.3 / tau) & (s.real > -3.0 / tau)]
    fast = fast[np.argsort(np.abs(fast.real + 1.0 / tau))][:2]
    fast = fast[np.argsort(fast.imag)]
    for key, z in zip(("c1", "c2"), fast, strict=False):
        for _ in range(4):  # fixed point Omega = Im s(Omega); the whirl barely moves
            ev = la.eigvals(cl.A(max(z.imag, 0.0)), check_finite=False)
            z = ev[np.argmin(np.abs(ev - z))]
        out[f"crit_{key}"] = z.imag / RPM
        out[f"decay_{key}"] = -z.real
    for key in ("c1", "c2"):
        out.setdefault(f"crit_{key}", 0.0)
        out.setdefault(f"decay_{key}", 1.0 / tau)
    # Stability over the working range: smallest decay rate of every eigenvalue.
    md = np.inf
    for w in STABILITY_RPM:
        ev = la.eigvals(cl.A(w * RPM), check_finite=False)
        md = min(md, float(-ev[np.abs(ev.imag) < 2 * np.pi * STABILITY_HZ].real.max()))
    out["min_decay"] = md
    return out


def residuals_of(values: dict[str, float]) -> np.ndarray:
    """Relative error of each target in units of its tolerance, then the stability hinge."""
    r = []
    for key, target, *_ in TARGETS:
        v = values.get(key, np.nan)
        r.append(float(np.clip((v - target) / abs(target), -1.0, 1.0)) if np.isfinite(v)
                 else 1.0)
    md = values.get("min_decay", -1.0)
    stab = max(0.0, STABILITY_MARGIN - md) / STABILITY_MARGIN if np.isfinite(md) else 10.0
    return np.append(np.array(r) * WEIGHTS, stab)


def params_from_log(x: np.ndarray) -> dict[str, float]:
    return dict(zip(NAMES, np.exp(x), strict=True))


def evaluate(p: dict[str, float]) -> dict[str, float]:
    return metrics(Machine.from_dict(machine_dict(p, n_modes=None)))


# ---------------------------------------------------------------------------------------
# Step 1 of --from-scratch: the loop on a 2-DOF rigid rotor.
#
# Below ~100 Hz the shaft is rigid: the rigid-body and controller targets (10 of 18) depend
# on the loop and on six rigid-body numbers only (m, Jt about the centre of mass, Jp and the
# actuator / sensor positions from the centre of mass). RIGID_2DOF is that model: complex
# coordinates (x_cg, phi), M = diag(m, Jt), G = diag(0, Jp), each bearing's loop
# ki ka ksens PID(s) / (tau s + 1)^2 realised in state space, the same sign convention as
# the beam model. Fitting it (m fixed, it only scales the gains against ks) gives the loop
# and the rigid-body data that the beam layout must then carry.
RIGID_M = 30.0  # kg, fixed in the 2-DOF fit
RIGID_NAMES = ["Jt", "Jp", "na", "zb", "dsa", "dsb"]  # -za, zb: actuators; d: sensor offsets
RIGID_X0 = [1.38, 0.151, 0.217, 0.163, 0.036, 0.100]
RIGID_LO = [0.2, 0.01, 0.1, 0.1, 0.035, 0.035]
RIGID_HI = [8.0, 1.5, 0.5, 0.5, 0.12, 0.12]


def _loop_tf(kc, td, tau_d, tau):
    """i_c / y_s times ki: ki ka ksens kc (1 + 1/(s Ti) + s Td/(s tau_d + 1)) / (tau s + 1)^2."""
    num = kc * np.polyadd(np.polyadd(np.polymul([TI, 0.0], [tau_d, 1.0]), [tau_d, 1.0]),
                          [td * TI, 0.0, 0.0])
    den = np.polymul(np.polymul([TI, 0.0], [tau_d, 1.0]), np.polymul([tau, 1.0], [tau, 1.0]))
    return tf2ss(ACTUATOR_KI * AMP_GAIN * SENSOR_GAIN * num, den)


def rigid_A(r: dict, loop: dict, omega: float) -> np.ndarray:
    """Closed-loop state matrix of the 2-DOF rigid rotor at spin speed omega."""
    Bf = np.array([[1.0, 1.0], [r["za"], r["zb"]]])     # bearing forces on (x_cg, phi)
    Sa = np.array([[1.0, r["za"]], [1.0, r["zb"]]])     # actuator displacements
    Ss = np.array([[1.0, r["sa"]], [1.0, r["sb"]]])     # sensor displacements
    Minv = np.diag([1.0 / r["m"], 1.0 / r["Jt"]])
    blocks = [_loop_tf(loop[f"kc_{k}"], loop[f"td_{k}"], loop[f"td_{k}"] / loop[f"lead_{k}"],
                       loop["tau"]) for k in ("A", "B")]
    n = 4 + sum(bk[0].shape[0] for bk in blocks)
    A = np.zeros((n, n), complex)
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = Minv @ (ACTUATOR_KS * Bf @ Sa)
    A[2:4, 2:4] = Minv @ np.diag([0.0, 1j * omega * r["Jp"]])
    off = 4
    for i, (Ah, Bh, Ch, Dh) in enumerate(blocks):
        k = Ah.shape[0]
        A[off:off + k, off:off + k] = Ah
        A[off:off + k, 0:2] += Bh[:, [0]] @ Ss[[i]]
        A[2:4, off:off + k] -= Minv @ Bf[:, [i]] @ Ch
        A[2:4, 0:2] -= Dh[0, 0] * Minv @ Bf[:, [i]] @ Ss[[i]]
        off += k
    return A


def rigid_metrics(r: dict, loop: dict) -> dict[str, float]:
    """The 10 rigid-body and controller targets (+ min_decay) of the 2-DOF model."""
    def A(omega):
        return rigid_A(r, loop, omega)
    out: dict[str, float] = {}
    s = la.eigvals(A(0.0))
    mech = s[(s.imag > 1.0) & (s.real > -3000.0)]
    for key, sm in zip(("r1", "r2"), mech[np.argsort(mech.imag)][:2], strict=False):
        out[f"rest_{key}"] = sm.imag / HZ
        sc = _crit(A, sm)
        out[f"crit_{key}"], out[f"decay_{key}"] = sc.imag / RPM, -sc.real
    tau = loop["tau"]
    fast = s[(s.imag > 1.0) & (s.real < -0.3 / tau) & (s.real > -3.0 / tau)]
    fast = fast[np.argsort(np.abs(fast.real + 1.0 / tau))][:2]
    for key, z in zip(("c1", "c2"), fast[np.argsort(fast.imag)], strict=False):
        for _ in range(5):
            ev = la.eigvals(A(max(z.imag, 0.0)))
            z = ev[np.argmin(np.abs(ev - z))]
        out[f"crit_{key}"], out[f"decay_{key}"] = z.imag / RPM, -z.real
    out["min_decay"] = min(-la.eigvals(A(w * RPM)).real.max() for w in STABILITY_RPM)
    return out


def _rigid_split(x: np.ndarray) -> tuple[dict, dict]:
    e = dict(zip(RIGID_NAMES + LOOP, np.exp(x), strict=True))
    r = {"m": RIGID_M, "Jt": e["Jt"], "Jp": e["Jp"], "za": -e["na"], "zb": e["zb"],
         "sa": -e["na"] - e["dsa"], "sb": e["zb"] + e["dsb"]}
    return r, {k: e[k] for k in LOOP}


def fit_rigid(log=print) -> tuple[dict, dict]:
    """Step 1: loop + rigid-body data on the 2-DOF model (rigid and controller targets)."""
    li = [NAMES.index(k) for k in LOOP]
    x0 = np.log(RIGID_X0 + list(X0[li]))
    lo = np.log(RIGID_LO + list(LO[li]))
    hi = np.log(RIGID_HI + list(HI[li]))

    def fun(x):
        try:
            v = rigid_metrics(*_rigid_split(x))
        except Exception:  # a degenerate trial point
            return np.full(len(RIGID_KEYS) + 1, 10.0)
        res = residuals_of(v)
        return res[[RESIDUAL_KEYS.index(k) for k in [*RIGID_KEYS, "stability"]]]

    t0 = time.time()
    res = least_squares(fun, x0, bounds=(lo, hi), diff_step=1e-3, max_nfev=200)
    log(f"stage '2-DOF rigid rotor: loop + m, Jt, Jp, bearing/sensor positions -> rigid-body "
        f"and controller targets': {len(x0)} parameters, {len(res.fun)} residuals, "
        f"{res.nfev} iterations, {time.time() - t0:.1f} s, rms residual "
        f"{np.sqrt(np.mean(res.fun**2)):.3f} tolerances")
    return _rigid_split(res.x)


def fit_layout(rigid: dict, loop: dict, log=print) -> np.ndarray:
    """Step 2: beam geometry carrying the 2-DOF rigid-body data (1 % on m, Jt, Jp, 3 mm on
    the positions) and meeting the flexible targets, the loop held at the step-1 values."""
    x = np.log(X0)
    x[[NAMES.index(k) for k in LOOP]] = np.log([loop[k] for k in LOOP])
    gi = [NAMES.index(k) for k in GEOMETRY]
    fi = [RESIDUAL_KEYS.index(k) for k in FLEX_KEYS]

    def rigid_res(xx):
        r = rigid_properties(machine_dict(params_from_log(xx)))
        return np.array([(r[k] / rigid[k] - 1) / 0.01 for k in ("m", "Jt", "Jp")]
                        + [(r[k] - rigid[k]) / 0.003 for k in ("za", "zb", "sa", "sb")])

    def fun(xg, flex):
        xx = x.copy()
        xx[gi] = xg
        if not flex:
            return rigid_res(xx)
        try:
            f = residuals_of(evaluate(params_from_log(xx)))[fi]
        except Exception:  # a degenerate trial point
            f = np.full(len(fi), 10.0)
        return np.concatenate([rigid_res(xx), f])

    lo, hi = np.log(LO[gi]), np.log(HI[gi])
    for flex, nfev in ((False, 100), (True, 60)):
        t0 = time.time()
        res = least_squares(fun, np.clip(x[gi], lo + 1e-9, hi - 1e-9), args=(flex,),
                            bounds=(lo, hi), diff_step=1e-3, max_nfev=nfev)
        x[gi] = res.x
        log(f"stage 'beam layout -> 2-DOF rigid-body data{' + flexible targets' if flex else ''}"
            f"': {len(gi)} parameters, {len(res.fun)} residuals, {res.nfev} iterations, "
            f"{time.time() - t0:.1f} s, rms residual {np.sqrt(np.mean(res.fun**2)):.3f}")
    return x


# Step 3 (both paths): joint least squares of all parameters on all targets + stability.
# --from-scratch (steps 1-3) takes ~1 min and also ends at 18 of 18 targets.
STAGES_SCRATCH = [("joint polish, all parameters, all targets", NAMES, RESIDUAL_KEYS, 60)]
STAGES = [("joint polish from X_START", NAMES, RESIDUAL_KEYS, 6)]
# Stored point: the result of `--from-scratch` exploration (steps 1-3 above, then a
# further joint polish), rounded to 6 digits.
X_START = {
    "d_shaft": 0.0605498, "L_drive": 0.0316635, "gap_A": 0.0785594, "L_core": 0.278523,
    "L_mid": 0.0196712, "gap_B": 0.0979231, "L_nde": 0.0615458, "L_end": 0.0852128,
    "m_hub": 2.11455, "D_disk": 0.118557, "m_core": 11.4974, "jp_core": 0.0514868,
    "jt_len": 0.24578, "kc_A": 1.17388, "kc_B": 1.23128, "td_A": 0.000582603,
    "td_B": 0.000232701, "lead_A": 1.68284, "lead_B": 1.61875, "tau": 4.80999e-05,
}


def fit(x0: np.ndarray | None = None, stages=None, log=print) -> np.ndarray:
    """Staged least squares on log-parameters; returns the fitted log-parameters."""
    x = np.log(X0) if x0 is None else np.array(x0, dtype=float)
    for title, pnames, tkeys, nfev in (STAGES if stages is None else stages):
        pi = [NAMES.index(k) for k in pnames]
        ti = [RESIDUAL_KEYS.index(k) for k in tkeys]

        def fun(xs, pi=pi, ti=ti):
            xx = x.copy()
            xx[pi] = xs
            try:
                return residuals_of(evaluate(params_from_log(xx)))[ti]
            except Exception:  # a degenerate trial point
                return np.full(len(ti), 10.0)

        t0 = time.time()
        lo, hi = np.log(LO[pi]), np.log(HI[pi])
        res = least_squares(fun, np.clip(x[pi], lo + 1e-9, hi - 1e-9), bounds=(lo, hi),
                            diff_step=1e-3, max_nfev=nfev)
        x[pi] = res.x
        log(f"stage '{title}': {len(pi)} parameters, {len(ti)} residuals, "
            f"{res.nfev} iterations, {time.time() - t0:.1f} s, "
            f"rms residual {np.sqrt(np.mean(res.fun**2)):.3f} tolerances")
    return x


HEADER = """\
# Five-active-axis electric motor of the paper's numerical example (issue 5), reconstructed.
# GENERATED by tools/calibrate_paper.py (do not edit by hand; rerun the tool).
# The paper publishes results, not geometry or gains: this geometry and these gains are a
# plausible motor rotor fitted to the published numbers (docs/paper/calibration.md).
#
# Layout, 0-based nodes (22 Timoshenko elements, 23 nodes, 3 masses, 2 radial AMBs):
#   0 coupling hub | 1 sensor A | 3 actuator A (lamination stack 2-4) |
#   4-8 motor core seat, motor rotor lumped at node 6 with its own m, Jp, Jt (paper node 7) |
#   8-12 shaft | 13 actuator B (lamination stack 12-14) | 15 sensor B (paper node 16) |
#   18 thrust disk (axial AMB) | 22 non-drive end.  Sensors sit outboard: not collocated.
# AMB: K = 5.2e-6 N m^2/A^2, i0 = 3 A, c = 0.5 mm -> ki = 250 N/A, ks = 1.5e6 N/m.
# Unbalance: 1 um eccentricity of the motor core, me = m_core * 1e-6 kg m at node 6
# (G 3.6 at 35 000 rpm would be e = 3.6e-3 / 3665 rad/s ~ 1 um).
# model.n_modes = 5 as in the paper's Fig. 4 (see docs/paper/README.md: retained modes).
"""


def write_yaml(p: dict[str, float], path: Path = YAML_PATH) -> Path:
    d = machine_dict(p, n_modes=5)

    def rnd(o):
        if isinstance(o, float):
            return float(f"{o:.6g}")
        if isinstance(o, dict):
            return {k: rnd(v) for k, v in o.items()}
        if isinstance(o, list):
            return [rnd(v) for v in o]
        return o

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + yaml.safe_dump(rnd(d), sort_keys=False, default_flow_style=None,
                                            width=100))
    return path


def residual_table(values: dict[str, float]) -> list[tuple]:
    rows = []
    for key, target, unit, tol, desc in TARGETS:
        v = values.get(key, np.nan)
        err = (v - target) / abs(target)
        rows.append((key, desc, target, v, unit, 100 * err, 100 * tol, abs(err) <= tol))
    return rows


def write_md(p0, p, values, log_lines, path: Path = MD_PATH) -> Path:
    lines = ["# Calibration of the reconstructed five-axis motor to the paper", "",
             "Generated by `tools/calibrate_paper.py` (deterministic; rerun to reproduce "
             "`config/machines/five_axis_motor.yaml`).", "",
             "Method: `scipy.optimize.least_squares` (trust-region reflective, bounded) on the "
             "logarithms of the parameters; residual of each target = relative error divided "
             "by its tolerance (2 % frequencies, 5 % rigid-body critical speeds, 20 % decay "
             "rates), plus a one-sided stability residual (smallest decay rate of all modes at "
             "0, 10k, 20k, 30k, 40k rpm above 0.3 1/s). Targets are evaluated on the full model "
             "(Guyan-reduced, all 23 modes).", "",
             "`--from-scratch` runs three steps from the documented layout (`initial` column):",
             "",
             "1. **2-DOF rigid rotor** (`rigid_A`: x_cg and slope, M = diag(m, Jt), gyroscopic "
             "Jp, the same loop per bearing). The 10 rigid-body and controller targets "
             "(`crit_r*`, `decay_r*`, `rest_r*`, `crit_c*`, `decay_c*`) depend only on the "
             "loop and on m, Jt, Jp and the actuator/sensor positions from the centre of mass; "
             "they are fitted there with m = 30 kg fixed.",
             "2. **Beam layout** (`d_shaft` ... `jt_len`): first the rigid-body data of step 1 "
             "(1 % on m, Jt, Jp; 3 mm on the positions), then these plus the 8 flexible "
             "targets (shaft diameter and section lengths set the bending modes; the motor "
             "rotor's own m, Jp, Jt - untied from the seat length - and the hub/disk keep the "
             "rigid-body data).",
             "3. **Joint polish** of all 20 parameters on all 18 targets + stability (on the "
             "beam, the controller modes see the flexible shaft and move by ~25-50 % from the "
             "2-DOF values: this step retunes the loop).", "",
             "The default run starts from `X_START` (the stored result of that path plus "
             "further joint iterations) and runs a short joint polish.", "",
             "Which parameters fit which targets: `tau` (tau_s = tau_a) -> controller decay "
             "(~1/tau); high-frequency gain kc (1 + Td/tau_d) per bearing over the bearing's "
             "effective mass -> controller whirls; kc, Td -> rigid-body frequencies and decays; "
             "bearing and sensor positions vs the centre of mass, total Jt (near m z_A z_B: the "
             "bearings nearly decoupled, so the two controller whirls stay within 1 %) -> the "
             "rigid-body split with equal controller whirls; Jp -> gyroscopic stiffening "
             "(rest vs critical); shaft diameter, section lengths, motor Jt/Jp at mid-span -> "
             "the flexible frequencies, their ratio and stiffening; sensor/actuator distance "
             "(non-collocation) and the loop phase at 420/900 Hz -> flexible decays.", "",
             "## Stages", ""] + [f"- {x}" for x in log_lines] + [
             "", "## Fitted parameters", "",
             "| parameter | meaning | initial | fitted | bounds | unit |",
             "|---|---|---|---|---|---|"]
    for name, x0, (lo, hi), unit, desc in PARAMS:
        lines.append(f"| `{name}` | {desc} | {x0:.4g} | {p[name]:.4g} | {lo:.3g} - {hi:.3g} "
                     f"| {unit} |")
    r = rigid_properties(machine_dict(p))
    lines += ["", "Rigid-body data of the fitted rotor: "
              f"m {r['m']:.2f} kg, Jt {r['Jt']:.3f} kg m^2 about the centre of mass, Jp "
              f"{r['Jp']:.4f} kg m^2; from the centre of mass: actuator A {1e3 * r['za']:.0f} "
              f"mm, sensor A {1e3 * r['sa']:.0f} mm, actuator B {1e3 * r['zb']:.0f} mm, sensor B "
              f"{1e3 * r['sb']:.0f} mm; m z_A z_B = {r['m'] * -r['za'] * r['zb']:.3f} kg m^2 "
              "(decoupling value of Jt).", "",
              "Fixed (not fitted): steel E 211 GPa, nu 0.3, rho 7810 kg/m^3; actuator "
              f"K {ACTUATOR['K']} N m^2/A^2, "
              f"i0 {ACTUATOR['i0']} A, c {ACTUATOR['c']} m (ki 250 N/A, ks 1.5e6 N/m); sensor "
              f"{SENSOR_GAIN:g} V/m; amplifier {AMP_GAIN} A/V; integral time {TI} s.", "",
              "## Residuals", "",
              "| target | paper | model | unit | error % | tolerance % | ok |",
              "|---|---|---|---|---|---|---|"]
    for key, desc, target, v, unit, err, tol, ok in residual_table(values):
        lines.append(f"| {desc} (`{key}`) | {target:.5g} | {v:.5g} | {unit} | {err:+.2f} | "
                     f"{tol:.0f} | {'yes' if ok else '**no**'} |")
    n_ok = sum(row[7] for row in residual_table(values))
    g = [values["crit_r1"] / 60 / values["rest_r1"], values["crit_r2"] / 60 / values["rest_r2"],
         values["crit_f1"] / 60 / values["rest_f1"], values["crit_f2"] / 60 / values["rest_f2"]]
    lines += ["", "## Is an exact fit possible?", "",
              f"Yes in this model class: {n_ok} of {len(TARGETS)} targets are met. The 2-DOF "
              "step already meets all 10 rigid-body/controller targets with the bearings "
              "nearly decoupled (Jt close to m z_A z_B) and different low/high-frequency gain "
              "ratios per bearing, so the controller-whirl split (0.8 %) and the rigid-body "
              "split (60.8/47.9 Hz) are not in conflict. Minimum decay rate over 0-40 000 rpm "
              f"(full model, 5 speeds): {values['min_decay']:.3g} 1/s.", "",
              "Caveat: the gyroscopic stiffening from standstill to the critical speed (crit / "
              f"rest) is {g[0]:.3f}, {g[1]:.3f} (rigid) and {g[2]:.3f}, {g[3]:.3f} (flexible) "
              "here against the paper's 1.040, 1.064, 1.029, 1.068: the rigid-body pairs are "
              "met only because the critical speeds have a 5 % tolerance (the fit keeps Jp "
              "low, which helps the backward conical mode at 40 000 rpm); the flexible "
              "stiffening is reproduced."]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python tools/calibrate_paper.py",
                                 description=__doc__.split("\n\n")[0],
                                 epilog="the calibration is described in docs/paper/calibration.md")
    ap.add_argument("--from-scratch", action="store_true",
                    help="fit the rigid 2-DOF model first instead of starting from X_START")
    ap.add_argument("--initial", action="store_true",
                    help="print the initial layout's values against the targets and exit")
    return ap.parse_args(argv)


def main(args: argparse.Namespace) -> int:
    t0 = time.time()
    log_lines: list[str] = []

    def log(msg):
        print(msg, flush=True)
        log_lines.append(msg)

    if args.from_scratch:
        rigid, loop = fit_rigid(log=log)
        log("  2-DOF result: " + ", ".join(f"{k} {v:.4g}" for k, v in {**rigid, **loop}.items()))
        x = fit(fit_layout(rigid, loop, log=log), STAGES_SCRATCH, log=log)
    else:
        x = fit(np.log([X_START[k] for k in NAMES]), STAGES, log=log)
    p = params_from_log(x)
    values = evaluate(p)
    print(f"\n{'target':14s} {'paper':>10s} {'model':>10s} unit   error%  tol%")
    for key, _desc, target, v, unit, err, tol, ok in residual_table(values):
        print(f"{key:14s} {target:10.5g} {v:10.5g} {unit:5s} {err:+7.2f} {tol:4.0f} "
              f"{'ok' if ok else 'MISS'}")
    print("\nfitted parameters:")
    for k in NAMES:
        print(f"  {k:8s} {p[k]:.6g}")
    write_yaml(p)
    write_md(dict(zip(NAMES, X0, strict=True)), p, values, log_lines)
    print(f"\nwrote {YAML_PATH.relative_to(ROOT)} and {MD_PATH.relative_to(ROOT)} "
          f"in {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    cli = parse_args()
    if cli.initial:
        v = evaluate(dict(zip(NAMES, X0, strict=True)))
        for key, target, unit, _tol, _desc in TARGETS:
            print(f"{key:14s} {target:10.4g} {v.get(key, np.nan):10.4g} {unit}")
    else:
        sys.exit(main(cli))
