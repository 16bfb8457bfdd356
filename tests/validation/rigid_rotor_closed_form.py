"""Closed forms for a rigid rotor on two identical collocated AMB loops.

Independent of the project code (numpy/scipy only). The derivation is in
``rigid_rotor_amb.md`` next to this file; equation numbers (eq. N) are the
paper's (Genta et al., see README.md), (Dn) are the derivation's.

Conventions: z = x + j y, phi = phi_y - j phi_x = dz/dz_axial, q = q0 e^{st},
M q'' + (C - j Omega G) q' + K q = F, bearing force F = -ki i_c + ks z (eq. 7),
i_c = Ga C Gs z (collocated sensor), all gains positive restore.

Polynomials are numpy coefficient arrays, highest power first (np.polyval).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

G_ACC = 9.81  # m/s^2, along -y


@dataclass(frozen=True)
class RigidRotorAMB:
    """Point disk (m, jp, jt) midway between two identical AMBs at -a and +a."""

    m: float  # kg
    jp: float  # kg m^2
    jt: float  # kg m^2
    a: float  # m, half bearing span
    ki: float  # N/A
    ks: float  # N/m (negative stiffness, eq. 7)
    sensor_gain: float  # V/m
    sensor_tau: float  # s
    amp_gain: float  # A/V
    amp_tau: float  # s
    kc: float  # V/V
    ti: float | None  # s, None = no integral action
    td: float  # s
    tau_d: float  # s

    @property
    def kp_stiffness(self) -> float:
        """Proportional (DC) electrical stiffness ki ka kc ksens [N/m]."""
        return self.ki * self.amp_gain * self.kc * self.sensor_gain


# ---------------------------------------------------------------- transfer functions


def pid_num_den(p: RigidRotorAMB) -> tuple[np.ndarray, np.ndarray]:
    """Parallel PID (eq. 11) kc (1 + 1/(s Ti) + s Td/(s tau_d + 1)) as num/den. (D1)"""
    if p.ti is None:
        num = p.kc * np.array([p.tau_d + p.td, 1.0])
        den = np.array([p.tau_d, 1.0])
    else:
        num = p.kc * np.array([p.ti * (p.tau_d + p.td), p.ti + p.tau_d, 1.0])
        den = np.array([p.ti * p.tau_d, p.ti, 0.0])
    return num, den


def loop_num_den(p: RigidRotorAMB) -> tuple[np.ndarray, np.ndarray]:
    """ki Ga(s) C(s) Gs(s) = N(s)/D(s) [N/m] (D2)."""
    cn, cd = pid_num_den(p)
    num = p.ki * p.amp_gain * p.sensor_gain * cn
    den = np.polymul(np.polymul([p.amp_tau, 1.0], [p.sensor_tau, 1.0]), cd)
    return num, den


def bearing_stiffness(p: RigidRotorAMB, s) -> np.ndarray:
    """Dynamic stiffness of one closed bearing H(s) = ki Ga C Gs - ks [N/m] (D3)."""
    num, den = loop_num_den(p)
    s = np.asarray(s, dtype=complex)
    return np.polyval(num, s) / np.polyval(den, s) - p.ks


# ---------------------------------------------------------------- characteristic polynomials


def cylindrical_polynomial_parts(p: RigidRotorAMB) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) with P_g(s) = A(s) + g B(s): (m s^2 - 2 ks) D + g 2 N (D5)."""
    num, den = loop_num_den(p)
    return np.polymul([p.m, 0.0, -2.0 * p.ks], den), 2.0 * num


def conical_polynomial_parts(p: RigidRotorAMB, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B): (Jt s^2 - j Omega Jp s - 2 a^2 ks) D + g 2 a^2 N (D6)."""
    num, den = loop_num_den(p)
    mech = np.array([p.jt, -1j * speed * p.jp, -2.0 * p.a**2 * p.ks])
    return np.polymul(mech, den), 2.0 * p.a**2 * num


def _combine(parts: tuple[np.ndarray, np.ndarray], gain: float) -> np.ndarray:
    a, b = parts
    return np.polyadd(a, gain * b)


def cylindrical_polynomial(p: RigidRotorAMB, gain: float = 1.0) -> np.ndarray:
    return _combine(cylindrical_polynomial_parts(p), gain)


def conical_polynomial(p: RigidRotorAMB, speed: float, gain: float = 1.0) -> np.ndarray:
    return _combine(conical_polynomial_parts(p, speed), gain)


def cylindrical_roots(p: RigidRotorAMB, gain: float = 1.0) -> np.ndarray:
    return np.roots(cylindrical_polynomial(p, gain))


def conical_roots(p: RigidRotorAMB, speed: float, gain: float = 1.0) -> np.ndarray:
    return np.roots(conical_polynomial(p, speed, gain))


def closed_loop_roots(p: RigidRotorAMB, speed: float, gain: float = 1.0) -> np.ndarray:
    """Union of cylindrical and conical roots: every eigenvalue of the rigid closed loop."""
    return np.concatenate([cylindrical_roots(p, gain), conical_roots(p, speed, gain)])


# ---------------------------------------------------------------- stability limits


def imaginary_axis_crossings(parts: tuple[np.ndarray, np.ndarray]) -> list[tuple[float, float]]:
    """Loop-gain factors g > 0 and frequencies w at which A(jw) + g B(jw) = 0 (D8).

    g = -A(jw)/B(jw) must be real: Im(A(jw) conj(B(jw))) = 0, a real polynomial in w.
    Returns sorted (g, w) pairs (w may be negative: backward whirl).
    """
    a, b = parts

    def in_w(c):  # coefficients of c(j w) as a polynomial in w
        n = len(c) - 1
        return np.array([c[i] * (1j) ** (n - i) for i in range(n + 1)])

    aw, bw = in_w(np.asarray(a, complex)), in_w(np.asarray(b, complex))
    prod = np.polymul(aw, np.conj(bw))
    crossings = []
    for w in np.roots(np.imag(prod)):
        if abs(w.imag) > 1e-6 * max(1.0, abs(w)):
            continue
        w = w.real
        bv = np.polyval(bw, w)
        if abs(bv) == 0.0:
            continue
        g = -np.polyval(aw, w) / bv
        if g.real > 0 and abs(g.imag) < 1e-8 * abs(g):
            crossings.append((float(g.real), float(w)))
    return sorted(crossings)


def max_real_part(roots: np.ndarray) -> float:
    return float(np.max(np.real(roots)))


def stable_gain_interval(parts, lo=1e-3, hi=1e3) -> tuple[float, float]:
    """Stable range (g_min, g_max) of the scaled channel around g = 1 (root crossings)."""
    gs = [g for g, _ in imaginary_axis_crossings(parts)]
    below = [g for g in gs if g < 1.0]
    above = [g for g in gs if g > 1.0]
    return (max(below) if below else lo, min(above) if above else hi)


# ---------------------------------------------------------------- forced responses


def unbalance_response(p: RigidRotorAMB, speeds, me: float, phase: float,
                       z_unbalance: float, z_out) -> np.ndarray:
    """Complex amplitude Z (z = Z e^{j Omega t}) at axial positions z_out (D10, D11).

    Unbalance force Omega^2 me e^{j phase} at axial position z_unbalance (disk = 0).
    """
    w = np.asarray(speeds, dtype=float)
    f = w**2 * me * np.exp(1j * phase)
    h = bearing_stiffness(p, 1j * w)
    zc = f / (-p.m * w**2 + 2.0 * h)
    tilt = f * z_unbalance / ((p.jp - p.jt) * w**2 + 2.0 * p.a**2 * h)
    return zc[:, None] + tilt[:, None] * np.asarray(z_out, dtype=float)[None, :]


def gravity_sag(p: RigidRotorAMB, mass: float | None = None) -> complex:
    """DC displacement under self weight (D12): 0 with integral action, else
    -j m g / (2 (ki ka kc ksens - ks))."""
    mass = p.m if mass is None else mass
    if p.ti is not None:
        return 0.0j
    return -1j * mass * G_ACC / (2.0 * (p.kp_stiffness - p.ks))


def sensitivity(p: RigidRotorAMB, omega, speed: float = 0.0) -> np.ndarray:
    """S(j w) of bearing A (at -a), broken at its amplifier input, bearing B closed (D15).

    S = det Z(A open) / det Z(A closed)
      = [(m s^2 + H - ks)(J + a^2 (H - ks)) - a^2 (H + ks)^2] / [(m s^2 + 2H)(J + 2 a^2 H)]
    with J = Jt s^2 - j Omega Jp s. At speed 0 this is also the x-axis sensitivity.
    """
    s = 1j * np.asarray(omega, dtype=float)
    h = bearing_stiffness(p, s)
    jj = p.jt * s**2 - 1j * speed * p.jp * s
    a2 = p.a**2
    num = (p.m * s**2 + h - p.ks) * (jj + a2 * (h - p.ks)) - a2 * (h + p.ks) ** 2
    den = (p.m * s**2 + 2.0 * h) * (jj + 2.0 * a2 * h)
    return num / den


def sensitivity_peak(p: RigidRotorAMB, speed: float = 0.0,
                     f_lo: float = 0.1, f_hi: float = 1e5) -> tuple[float, float]:
    """(max |S|, frequency [Hz]) by a dense log grid then golden-section refinement."""
    f = np.geomspace(f_lo, f_hi, 200001)
    mag = np.abs(sensitivity(p, 2 * np.pi * f, speed))
    k = int(np.argmax(mag))
    lo, hi = f[max(k - 1, 0)], f[min(k + 1, len(f) - 1)]
    gr = (np.sqrt(5) - 1) / 2
    for _ in range(100):
        c, d = hi - gr * (hi - lo), lo + gr * (hi - lo)
        if abs(sensitivity(p, 2 * np.pi * c, speed)) > abs(sensitivity(p, 2 * np.pi * d, speed)):
            hi = d
        else:
            lo = c
    fp = 0.5 * (lo + hi)
    return float(abs(sensitivity(p, 2 * np.pi * fp, speed))), float(fp)


def iso_14839_zone(peak: float) -> str:
    """ISO 14839-3 zone on peak |S|: A < 3, B 3-4, C 4-5, D > 5."""
    return "A" if peak < 3 else "B" if peak < 4 else "C" if peak < 5 else "D"


# ---------------------------------------------------------------- sampled loop, first order


def delay_sensitivity(parts: tuple[np.ndarray, np.ndarray], roots: np.ndarray) -> np.ndarray:
    """ds/dtau of each root when the loop term gets a pure delay e^{-s tau} (D17):
    ds/dtau = s B(s) / P'(s), P = A + B. A ZOH-sampled loop with Tustin controller is,
    to first order in dt, the continuous loop delayed by dt/2 (+ delay_steps dt)."""
    a, b = parts
    p = np.polyadd(a, b)
    return roots * np.polyval(b, roots) / np.polyval(np.polyder(p), roots)


# ---------------------------------------------------------------- brute-force state space


def tf_to_ss(num, den):
    """Controllable canonical realisation of a proper SISO num/den (independent check)."""
    num = np.atleast_1d(np.asarray(num, dtype=complex))
    den = np.atleast_1d(np.asarray(den, dtype=complex))
    num = np.concatenate([np.zeros(len(den) - len(num)), num]) / den[0]
    den = den / den[0]
    n = len(den) - 1
    d = num[0]
    if n == 0:
        return np.zeros((0, 0), complex), np.zeros((0, 1), complex), np.zeros((1, 0), complex), \
            np.array([[d]])
    rem = num[1:] - d * den[1:]
    a = np.zeros((n, n), complex)
    a[0, :] = -den[1:]
    a[1:, :-1] = np.eye(n - 1)
    b = np.zeros((n, 1), complex)
    b[0, 0] = 1.0
    c = rem.reshape(1, n)
    return a, b, c, np.array([[d]])


def ss_series(s1, s2):
    """s2 after s1 (y = s2(s1(u)))."""
    a1, b1, c1, d1 = s1
    a2, b2, c2, d2 = s2
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.block([[a1, np.zeros((n1, n2))], [b2 @ c1, a2]])
    b = np.vstack([b1, b2 @ d1])
    c = np.hstack([d2 @ c1, c2])
    return a, b, c, d2 @ d1


def _blocks(p: RigidRotorAMB):
    sens = tf_to_ss([p.sensor_gain], [p.sensor_tau, 1.0])
    ctrl = tf_to_ss(*pid_num_den(p))
    amp = tf_to_ss([p.amp_gain], [p.amp_tau, 1.0])
    return sens, ctrl, amp


def rigid_mechanics(p: RigidRotorAMB, speed: float):
    """4-DOF (2 complex DOF: z_c, phi) mechanics with the ks of both bearings."""
    mm = np.diag([p.m, p.jt]).astype(complex)
    gg = np.diag([0.0, p.jp]).astype(complex)
    e = np.array([[1.0, -p.a], [1.0, p.a]])  # rows: bearing A at -a, B at +a
    kk = -p.ks * e.T @ e
    return mm, -1j * speed * gg, kk.astype(complex), e


def brute_force_state_space(p: RigidRotorAMB, speed: float, gain: float = 1.0,
                            disturbance_at_a: bool = False):
    """Closed loop (A, B, C, D) assembled from blocks, not from the polynomials.

    States: [q (2), q' (2), per bearing: sensor+controller states, amplifier state].
    Inputs: external forces on (z_c, phi) [and the disturbance d at A's amplifier input].
    Outputs: z_A, z_B, z_c [and u_A = amplifier input of A].
    """
    mm, cc, kk, e = rigid_mechanics(p, speed)
    sens, ctrl, amp = _blocks(p)
    sc = ss_series(sens, ctrl)  # y -> v (controller output)
    nsc, na = sc[0].shape[0], amp[0].shape[0]
    nb = nsc + na
    nm = 4
    n = nm + 2 * nb
    minv = np.linalg.inv(mm)
    a = np.zeros((n, n), complex)
    a[0:2, 2:4] = np.eye(2)
    a[2:4, 0:2] = -minv @ kk
    a[2:4, 2:4] = -minv @ cc
    nin = 2 + (1 if disturbance_at_a else 0)
    b = np.zeros((n, nin), complex)
    b[2:4, 0:2] = minv
    for k in range(2):
        o = nm + k * nb
        isc, iam = slice(o, o + nsc), slice(o + nsc, o + nb)
        # sensor+controller driven by z_k = e[k] q
        a[isc, 0:2] += sc[1] @ e[k : k + 1, :]
        a[isc, isc] += sc[0]
        # amplifier input u = gain * v (+ d at A)
        a[iam, isc] += gain * amp[1] @ sc[2]
        a[iam, 0:2] += gain * amp[1] @ sc[3] @ e[k : k + 1, :]
        a[iam, iam] += amp[0]
        # coil current i = C_a x_a (+ D_a u, zero here) -> force -ki i at bearing k
        a[2:4, iam] += -p.ki * minv @ e[k : k + 1, :].T @ amp[2]
        if disturbance_at_a and k == 0:
            b[iam, 2:3] = amp[1]
    c = np.zeros((3 + (1 if disturbance_at_a else 0), n), complex)
    c[0, 0:2] = e[0]
    c[1, 0:2] = e[1]
    c[2, 0] = 1.0
    d = np.zeros((c.shape[0], nin), complex)
    if disturbance_at_a:
        o = nm
        c[3, o : o + nsc] = gain * sc[2]
        c[3, 0:2] = gain * (sc[3] @ e[0:1, :])[0]
        d[3, 2] = 1.0
    return a, b, c, d


def brute_force_frequency_response(ss, omega, inp: int, out: int) -> np.ndarray:
    a, b, c, d = ss
    eye = np.eye(a.shape[0])
    return np.array([c[out] @ np.linalg.solve(1j * w * eye - a, b[:, inp]) + d[out, inp]
                     for w in np.atleast_1d(omega)])


# ---------------------------------------------------------------- brute-force sampled loop


def tustin(a, b, c, d, dt):
    """Bilinear (Tustin) discretisation: H_d(z) = H((2/dt)(z-1)/(z+1))."""
    n = a.shape[0]
    m = np.linalg.inv(np.eye(n) - a * dt / 2)
    return m @ (np.eye(n) + a * dt / 2), m @ b * dt, c @ m, d + c @ m @ b * dt / 2


def zoh(a, b, dt):
    n, k = b.shape
    big = np.zeros((n + k, n + k), complex)
    big[:n, :n], big[:n, n:] = a * dt, b * dt
    e = scipy.linalg.expm(big)
    return e[:n, :n], e[:n, n:]


def brute_force_discrete_roots(p: RigidRotorAMB, speed: float, dt: float,
                               delay_steps: int = 0) -> np.ndarray:
    """s = ln(z)/dt of the sampled loop: plant (rotor + sensor lag) from held coil
    currents to sensor outputs by ZOH; controller + amplifier by Tustin;
    delay_steps whole samples between a sensor sample and the current it sets."""
    mm, cc, kk, e = rigid_mechanics(p, speed)
    sens, ctrl, amp = _blocks(p)
    minv = np.linalg.inv(mm)
    ns = sens[0].shape[0]
    npl = 4 + 2 * ns
    ap = np.zeros((npl, npl), complex)
    bp = np.zeros((npl, 2), complex)
    cp = np.zeros((2, npl), complex)
    ap[0:2, 2:4] = np.eye(2)
    ap[2:4, 0:2] = -minv @ kk
    ap[2:4, 2:4] = -minv @ cc
    bp[2:4, :] = -p.ki * minv @ e.T
    for k in range(2):
        o = slice(4 + k * ns, 4 + (k + 1) * ns)
        ap[o, o] = sens[0]
        ap[o, 0:2] = sens[1] @ e[k : k + 1, :]
        cp[k, o] = sens[2]
    phi, gam = zoh(ap, bp, dt)
    ca = ss_series(ctrl, amp)  # controller + amplifier, discretised together
    ad, bd, cd, dd = tustin(*ca, dt)
    nc = ad.shape[0]
    # block-diagonal controller for 2 bearings
    adc = np.kron(np.eye(2), ad)
    bdc, cdc, ddc = np.kron(np.eye(2), bd), np.kron(np.eye(2), cd), np.kron(np.eye(2), dd)
    if delay_steps == 0:
        top = np.hstack([phi + gam @ ddc @ cp, gam @ cdc])
        bot = np.hstack([bdc @ cp, adc])
        ad_cl = np.vstack([top, bot])
    else:
        nd = 2 * delay_steps
        n = npl + 2 * nc + nd
        ad_cl = np.zeros((n, n), complex)
        ad_cl[:npl, :npl] = phi
        ad_cl[:npl, npl + 2 * nc + nd - 2 :] = gam  # oldest command is applied
        ad_cl[npl : npl + 2 * nc, :npl] = bdc @ cp
        ad_cl[npl : npl + 2 * nc, npl : npl + 2 * nc] = adc
        r0 = npl + 2 * nc
        ad_cl[r0 : r0 + 2, :npl] = ddc @ cp
        ad_cl[r0 : r0 + 2, npl : npl + 2 * nc] = cdc
        for k in range(1, delay_steps):
            ad_cl[r0 + 2 * k : r0 + 2 * k + 2, r0 + 2 * (k - 1) : r0 + 2 * k] = np.eye(2)
    return np.log(np.linalg.eigvals(ad_cl).astype(complex)) / dt


# ---------------------------------------------------------------- brute-force FE shaft


def beam_fe_closed_loop(p: RigidRotorAMB, speed: float, e_mod: float, rho: float,
                        od: float, n_el: int = 2) -> np.ndarray:
    """Eigenvalues of the same machine with an Euler-Bernoulli shaft of 2a length
    (n_el elements, disk at the middle node): quantifies the residual error of a
    'numerically rigid, massless' shaft. Complex coords: (u, phi) per node use the
    real x-z plane matrices (phi = dz/dz_axial)."""
    length = 2 * p.a / n_el
    area, inertia = np.pi * od**2 / 4, np.pi * od**4 / 64
    L = length
    ke = e_mod * inertia / L**3 * np.array([[12, 6 * L, -12, 6 * L],
                                             [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                                             [-12, -6 * L, 12, -6 * L],
                                             [6 * L, 2 * L**2, -6 * L, 4 * L**2]])
    me = rho * area * L / 420 * np.array([[156, 22 * L, 54, -13 * L],
                                           [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                                           [54, 13 * L, 156, -22 * L],
                                           [-13 * L, -3 * L**2, -22 * L, 4 * L**2]])
    ndof = 2 * (n_el + 1)
    kk, mm, gg = (np.zeros((ndof, ndof)) for _ in range(3))
    for i in range(n_el):
        s = slice(2 * i, 2 * i + 4)
        kk[s, s] += ke
        mm[s, s] += me
    mid = n_el // 2
    mm[2 * mid, 2 * mid] += p.m
    mm[2 * mid + 1, 2 * mid + 1] += p.jt
    gg[2 * mid + 1, 2 * mid + 1] += p.jp
    e = np.zeros((2, ndof))
    e[0, 0], e[1, 2 * n_el] = 1.0, 1.0
    kk = kk - p.ks * e.T @ e
    sens, ctrl, amp = _blocks(p)
    loop = ss_series(ss_series(sens, ctrl), amp)
    nl = loop[0].shape[0]
    n = 2 * ndof + 2 * nl
    minv = np.linalg.inv(mm)
    a = np.zeros((n, n), complex)
    a[:ndof, ndof : 2 * ndof] = np.eye(ndof)
    a[ndof : 2 * ndof, :ndof] = -minv @ kk
    a[ndof : 2 * ndof, ndof : 2 * ndof] = 1j * speed * minv @ gg
    for k in range(2):
        o = slice(2 * ndof + k * nl, 2 * ndof + (k + 1) * nl)
        a[o, o] = loop[0]
        a[o, :ndof] = loop[1] @ e[k : k + 1]
        a[ndof : 2 * ndof, o] = -p.ki * minv @ e[k : k + 1].T @ loop[2]
    return np.linalg.eigvals(a)


def match_roots(reference: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Candidates matched one-to-one to the reference roots (min total relative distance)."""
    from scipy.optimize import linear_sum_assignment

    ref = np.asarray(reference)
    cand = np.asarray(candidates)
    cost = np.abs(ref[:, None] - cand[None, :]) / np.maximum(np.abs(ref[:, None]), 1.0)
    rows, cols = linear_sum_assignment(cost)
    out = np.empty_like(ref, dtype=complex)
    out[rows] = cand[cols]
    return out
