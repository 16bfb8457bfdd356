"""The twin as the model node steps it: sampled plant, input delay, actuator law, noise,
run-up, initial offset and the clearance / touchdown watch. No ROS here.

Signals at the edge are real arrays per axis in ``Machine.axis_names`` order
(``A.x, A.y, B.x, ...``); inside, each bearing is one complex channel ``x + j y``.

One sample (k -> k+1)::

    y_k = C_v x_k / sensor_gain + noise_k              measure()  [m] (per axis)
    i_k = u_{k-d}                                      input delay d = input_delay_steps
    x_{k+1} = Ad x_k + Bd (i_k + i_nl,k) + ...          step(u_k)  (SampledPlant, exact ZOH)

``i_nl,k`` is the nonlinear actuator correction (``actuator_law="nonlinear"``): the
difference between the force of eq. 6 and the linearised force ``-ki i + ks x`` (eq. 7)
at sample k, held over the sample as a nodal force at the actuator node. A nodal force
``F`` at the actuator acts exactly like the current ``-F/ki`` (the bearing's input
column is ``-ki`` at that node), so it enters through the same exact ZOH input.
In either law the amplifier limit ``max_current`` (when the machine file gives one)
clips the held coil current, whatever the controller sent.

Touchdown: the auxiliary bearing of each magnetic bearing is taken at its actuator node
with the radial ``clearance`` of the machine file. Beyond it a stiff spring-damper
(``aux_stiffness``, default 20 ks; ``aux_damping``, default for a damping ratio of 0.3
on the rotor mass per bearing; radial, no friction) pushes the rotor back, as a force held
over the sample like the actuator correction. Inside the clearance the twin is exactly the
linear sampled loop. The contact force is limited to what the spring gives at
``AUX_MAX_PENETRATION`` of the clearance (and the damper to as much again), so it stays
finite at any penetration: it holds the rotor near the clearance against any drive
below that force.

Fault: a state that is not finite, or a rotor displacement at an actuator beyond the
runaway bound (``RUNAWAY_FACTOR`` x its clearance; without a clearance
``RUNAWAY_GAP_SHARE`` x the actuator air gap ``c`` when the file gives it, else
``RUNAWAY_ABSOLUTE``), sets :attr:`Twin.fault` (a sentence naming what happened);
the twin then refuses to step until :meth:`Twin.reset`.
"""

from __future__ import annotations

import cmath
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .control_laws import machine_laws
from .machine import Machine
from .sampled import SampledPlant

__all__ = [
    "ZONE_LIMITS", "ACTUATOR_LAWS", "AUX_MAX_PENETRATION", "RUNAWAY_FACTOR",
    "RUNAWAY_GAP_SHARE", "RUNAWAY_ABSOLUTE", "runaway_bounds", "Twin", "BearingWatch",
    "clearance_zone", "rigid_offset_state", "speed_profile", "controller_settings",
    "controller_laws",
]

ACTUATOR_LAWS = ("linear", "nonlinear")

AUX_MAX_PENETRATION = 0.5  # of the clearance: the auxiliary spring force saturates there
RUNAWAY_FACTOR = 2.0  # displacement / clearance beyond which the state is a runaway
RUNAWAY_GAP_SHARE = 0.5  # no clearance: runaway beyond this share of the air gap c [-]
RUNAWAY_ABSOLUTE = 1e-2  # no clearance and no air gap given: runaway bound [m]

# Zones of the rotor displacement at a bearing as a fraction of its auxiliary-bearing
# clearance, in the style of ISO 14839-2 (which grades displacement against the minimum
# clearance C_min): A < 0.3, B < 0.4, C < 0.5, D above; touchdown at 1.0.
ZONE_LIMITS = (("A", 0.3), ("B", 0.4), ("C", 0.5))


def clearance_zone(use: float) -> str:
    """Zone letter for a clearance use ``|z| / clearance`` [-] (``ZONE_LIMITS``)."""
    for letter, limit in ZONE_LIMITS:
        if use < limit:
            return letter
    return "D"


def speed_profile(speed: float, target: float, acceleration: float, dt: float) -> float:
    """Run-up: move ``speed`` towards ``target`` [rad/s] at ``acceleration`` [rad/s^2]
    over one sample ``dt`` [s]; ``acceleration <= 0`` jumps straight to the target."""
    if acceleration <= 0 or abs(target - speed) <= acceleration * dt:
        return float(target)
    return float(speed + math.copysign(acceleration * dt, target - speed))


def rigid_offset_state(plant: SampledPlant, offset: complex) -> np.ndarray:
    """State of a rotor displaced rigidly by ``offset`` = x + j y [m] and at rest.

    The rigid translation ``q`` (every rotor translation DOF = offset) is projected on the
    mass-normalised modes: ``eta = Psi^T M q``; modal velocities are zero and the sensor
    lags start settled on the displaced reading (no sensor transient).
    """
    sensed = plant.sensed
    p = sensed.plant
    model = p.model
    q = np.zeros(model.n_dofs, dtype=complex)
    q[model.translation_dofs] = offset
    psi = p.reduction.Psi
    eta = psi.T @ (model.M @ q)
    x = np.zeros(sensed.n_states, dtype=complex)
    n = p.n_modes
    x[n:2 * n] = eta
    n_p = sensed.n_plant
    if sensed.n_states > n_p:  # sensor states at equilibrium: 0 = A_ss x_s + A_sp x_p
        A = sensed.A0
        if sensed.C_voltage_conj is None:  # the sensor rows hold no conj term
            x[n_p:] = np.linalg.solve(A[n_p:, n_p:], -A[n_p:, :n_p] @ x[:n_p])
        else:  # sensors that differ in x and y: with their conj terms, and the conjugate
            Ac, ns = sensed.A_conj, sensed.n_states - n_p
            lhs = np.block([[A[n_p:, n_p:], Ac[n_p:, n_p:]],
                            [Ac[n_p:, n_p:].conj(), A[n_p:, n_p:].conj()]])
            rhs = -(A[n_p:, :n_p] @ x[:n_p] + Ac[n_p:, :n_p] @ x[:n_p].conj())
            x[n_p:] = np.linalg.solve(lhs, np.concatenate([rhs, rhs.conj()]))[:ns]
    return x


def runaway_bounds(machine: Machine) -> np.ndarray:
    """Per bearing, the rotor displacement at the actuator [m] beyond which the state is
    a runaway: ``RUNAWAY_FACTOR`` x the clearance; without a clearance
    ``RUNAWAY_GAP_SHARE`` x the smallest actuator air gap ``c`` given, else
    ``RUNAWAY_ABSOLUTE``."""
    out = []
    for b in machine.magnetic_bearings:
        if b.clearance is not None:
            out.append(RUNAWAY_FACTOR * b.clearance)
        elif b.air_gap is not None:
            out.append(RUNAWAY_GAP_SHARE * b.air_gap)
        else:
            out.append(RUNAWAY_ABSOLUTE)
    return np.array(out, dtype=float)


@dataclass
class BearingWatch:
    """Clearance use and touchdown of each bearing since the last report; the number of
    samples in contact is counted until reset; the runaway check of every sample."""

    names: tuple[str, ...]
    clearance: np.ndarray  # m, inf where the machine gives none
    bound: np.ndarray  # m, runaway bound (runaway_bounds)
    peak_r: np.ndarray  # max |z| [m] since the last report
    touchdown: np.ndarray  # bool, contact since the last report
    touchdowns: np.ndarray  # int, number of samples in contact
    in_contact: bool = False  # some bearing in contact at the last update

    @classmethod
    def for_machine(cls, machine: Machine) -> BearingWatch:
        nb = len(machine.magnetic_bearings)
        c = np.array([b.clearance if b.clearance is not None else np.inf
                      for b in machine.magnetic_bearings], dtype=float)
        return cls(tuple(b.name for b in machine.magnetic_bearings), c,
                   runaway_bounds(machine), np.zeros(nb),
                   np.zeros(nb, dtype=bool), np.zeros(nb, dtype=int))

    def update(self, z: np.ndarray) -> str:
        """``z`` complex rotor displacement at each bearing's actuator node [m] (finite).
        Returns "" or the sentence of a runaway. (Runs every sample: the common case, no
        bearing at its clearance or bound, costs two array operations.)"""
        r = np.abs(z)
        np.maximum(self.peak_r, r, out=self.peak_r)
        # plain floats: on a few bearings cheaper than a numpy comparison and reduction
        if not any(a >= b for a, b in zip(r.tolist(), self._alarm_list, strict=True)):
            self.in_contact = False
            return ""
        contact = r >= self.clearance
        self.in_contact = bool(contact.any())
        if self.in_contact:
            self.touchdown |= contact
            self.touchdowns += contact
        over = r > self.bound
        if over.any():
            j = int(np.argmax(over))
            what = (f"{RUNAWAY_FACTOR:g} x its clearance {self.clearance[j]:.3g} m"
                    if math.isfinite(self.clearance[j]) else
                    f"the runaway bound {self.bound[j]:.3g} m (no clearance given)")
            return f"runaway: bearing {self.names[j]} displaced {r[j]:.3g} m, beyond {what}"
        return ""

    def __post_init__(self) -> None:
        # the first of clearance and runaway bound per bearing: below it nothing to do
        self._alarm_list = np.minimum(self.clearance, self.bound).tolist()

    @property
    def peak(self) -> np.ndarray:
        """Peak clearance use (max |z| / clearance) since the last report."""
        return self.peak_r / self.clearance

    def report(self) -> list[dict]:
        """One entry per bearing (clearance use, zone, touchdown); restarts the peak.
        A bearing without clearance has no zone: its entry gives ``clearance`` "none",
        the peak displacement and the runaway bound instead."""
        out = []
        for n, u, r, t, c, cl, bd in zip(self.names, self.peak, self.peak_r, self.touchdown,
                                         self.touchdowns, self.clearance, self.bound,
                                         strict=True):
            e = {"bearing": n, "touchdown": bool(t), "touchdown_samples": int(c),
                 "displacement_m": float(r), "runaway_bound_m": float(bd)}
            if math.isfinite(cl):
                e.update(clearance_use=float(u), zone=clearance_zone(u), clearance_m=float(cl))
            else:
                e["clearance"] = "none"
            out.append(e)
        self.peak_r[:] = 0.0
        self.touchdown[:] = False
        return out

    def reset(self) -> None:
        self.peak_r[:] = 0.0
        self.touchdown[:] = False
        self.touchdowns[:] = 0


class _NonlinearLaw:
    """Eq. 6 per axis (A.x, A.y, B.x, ...) for :meth:`Twin._nonlinear_input`: for each
    axis ``(c, i0, -0.95 c, 0.95 c, K / ki, ks / ki)`` from its actuator's ``K`` [N m^2/A^2],
    bias ``i0`` [A] and air gap ``c`` [m] and its linearisation ``ki`` [N/A], ``ks``
    [N/m]."""

    def __init__(self, actuators, ki: np.ndarray, ks: np.ndarray) -> None:
        self.axes = [(float(a.c), float(a.i0), -0.95 * a.c, 0.95 * a.c, a.K / k, s / k)
                     for a, k, s in zip(actuators, ki.tolist(), ks.tolist(), strict=True)]
        self.out = np.empty(len(self.axes))


class Twin:
    """What the model node steps. Arrays per axis in, arrays per axis out.

    ``dt`` [s]; ``speed`` initial spin speed and ``target_speed`` run-up target [rad/s];
    ``acceleration`` [rad/s^2] (0 = jump); the exact step is rebuilt whenever the spin
    speed has moved by ``speed_resolution`` [rad/s] or reached its target.
    ``initial_offset`` x + j y [m] rigid start; ``sensor_noise`` [m rms] per axis from a
    generator seeded with ``seed``.
    """

    def __init__(self, machine: Machine, dt: float, *, speed: float = 0.0,
                 target_speed: float | None = None, acceleration: float = 0.0,
                 actuator_law: str = "linear", input_delay_steps: int = 0,
                 sensor_noise: float = 0.0, seed: int = 0, initial_offset: complex = 0j,
                 speed_resolution: float = 1.0, aux_stiffness: float | None = None,
                 aux_damping: float | None = None) -> None:
        if actuator_law not in ACTUATOR_LAWS:
            raise ValueError(f"actuator_law: expected one of {ACTUATOR_LAWS}, got {actuator_law!r}")
        if isinstance(input_delay_steps, bool) or int(input_delay_steps) != input_delay_steps \
                or input_delay_steps < 0:
            raise ValueError(
                f"input_delay_steps: must be an integer >= 0, got {input_delay_steps!r}")
        if not (math.isfinite(sensor_noise) and sensor_noise >= 0):
            raise ValueError(f"sensor_noise: must be finite and >= 0 [m rms], got {sensor_noise!r}")
        if not (math.isfinite(acceleration) and acceleration >= 0):
            raise ValueError(
                f"acceleration: must be finite and >= 0 [rad/s^2], got {acceleration!r}")
        for name, value in (("speed", speed), ("speed_resolution", speed_resolution)):
            if not math.isfinite(value):
                raise ValueError(f"{name}: must be finite [rad/s], got {value!r}")
        if not speed_resolution > 0:
            raise ValueError(f"speed_resolution: must be > 0 [rad/s], got {speed_resolution!r}")
        if not machine.magnetic_bearings:
            raise ValueError("magnetic_bearings: the twin needs at least one magnetic bearing")
        bearings = machine.magnetic_bearings
        if actuator_law == "nonlinear":
            plain = [b.name for b in bearings if any(a.K is None for a in b.axis_actuators)]
            if plain:
                raise ValueError(
                    f"actuator_law: nonlinear needs the actuator as {{K, i0, c}} (eq. 6); "
                    f"bearing(s) {plain} give only {{ki, ks}}")
        self.machine = machine
        self.dt = float(dt)
        self.plant = SampledPlant(machine, self.dt, speed)  # validates dt
        self.actuator_law = actuator_law
        self.delay = int(input_delay_steps)
        self.sensor_noise = float(sensor_noise)
        self.seed = int(seed)
        self.initial_offset = complex(initial_offset)
        self.acceleration = float(acceleration)
        self.speed_resolution = float(speed_resolution)
        self._initial_speed = float(speed)
        self._initial_target = float(speed if target_speed is None else target_speed)
        if not math.isfinite(self._initial_target):
            raise ValueError(f"target_speed: must be finite [rad/s], got {target_speed!r}")
        self.names = list(machine.axis_names)
        self.n_bearings = len(bearings)
        self._gain = np.array([b.axis_sensors[0].gain for b in bearings], dtype=float)
        # per axis (A.x, A.y, B.x, ...): an actuator may differ in x and y
        ki_ks = np.array([b.axis_coefficients for b in bearings], dtype=float).reshape(-1, 2)
        self._ki_axis, self._ks_axis = ki_ks[:, 0].copy(), ki_ks[:, 1].copy()
        self._ks = self._ks_axis.reshape(-1, 2).mean(axis=1)  # per bearing: the aux default
        self._nl = (_NonlinearLaw([a for b in bearings for a in b.axis_actuators],
                                  self._ki_axis, self._ks_axis)
                    if actuator_law == "nonlinear" else None)
        # Rotor displacement at the actuators: the air gap of eq. 6 and the watch.
        p = self.plant.sensed.plant
        psi = p.reduction.Psi
        rows = []
        for e in p.bearings:
            r = psi[e.k].astype(complex)
            if e.l is not None:
                r = r - psi[e.l]
            rows.append(r)
        n = p.n_modes
        C_gap = np.zeros((self.n_bearings, self.plant.sensed.n_states), dtype=complex)
        C_gap[:, n:2 * n] = np.array(rows)
        self._C_gap = C_gap
        C_vel = np.zeros_like(C_gap)
        C_vel[:, :n] = np.array(rows)
        self._C_vel = C_vel
        r = np.zeros(p.model.n_dofs)
        r[p.model.translation_dofs] = 1.0
        mass = float(r @ (p.model.M @ r))  # rotor mass: r^T M r for the rigid translation
        if aux_stiffness is None:
            soft = [b.name for b, ks in zip(bearings, self._ks, strict=True)
                    if ks == 0 and b.clearance is not None]
            if soft:
                raise ValueError(f"aux_stiffness: the default (20 ks) is zero for bearing(s) "
                                 f"{soft} with ks = 0; give aux_stiffness [N/m]")
            k_aux = 20 * self._ks
        else:
            k_aux = np.full(self.n_bearings, float(aux_stiffness))
        m_b = mass / self.n_bearings
        c_aux = (2 * 0.3 * np.sqrt(k_aux * m_b) if aux_damping is None
                 else np.full(self.n_bearings, float(aux_damping)))
        if not (np.all(np.isfinite(k_aux)) and np.all(k_aux >= 0) and np.all(np.isfinite(c_aux))
                and np.all(c_aux >= 0)):
            raise ValueError("aux_stiffness, aux_damping: must be finite and >= 0")
        self._k_aux, self._c_aux = k_aux, c_aux
        clear = np.array([b.clearance if b.clearance is not None else np.inf
                          for b in bearings], dtype=float)
        with np.errstate(invalid="ignore"):  # inf clearance: no contact ever, no limit used
            self._f_aux_max = np.where(np.isfinite(clear),
                                       2 * k_aux * AUX_MAX_PENETRATION * clear, 0.0)
        limits = [lim for b in bearings for lim in b.axis_max_current]
        self._limit = (np.array([lim if lim is not None else np.inf for lim in limits])
                       if any(lim is not None for lim in limits) else None)
        self._neg_limit = None if self._limit is None else -self._limit
        sensed = self.plant.sensed
        self._C_meas = sensed.C_voltage / self._gain[:, None]
        self._C_out_conj = None
        if sensed.C_voltage_conj is not None:
            # a sensor that differs in x and y: y_x = v_x / g_x, y_y = v_y / g_y, i.e.
            # y = h+ v + h- conj(v) with h+- = (1/g_x +- 1/g_y) / 2, v = Cv x + Cv_c conj(x)
            gx, gy = (np.array([b.axis_sensors[a].gain for b in bearings]) for a in (0, 1))
            hp, hm = ((1 / gx + 1 / gy) / 2)[:, None], ((1 / gx - 1 / gy) / 2)[:, None]
            Cv, Cvc = sensed.C_voltage, sensed.C_voltage_conj
            self._C_meas = hp * Cv + hm * Cvc.conj()
            self._C_out_conj = np.vstack([hp * Cvc + hm * Cv.conj(), np.zeros_like(C_gap)])
        # every output of a state in one product: measured displacement, then actuator gap
        self._C_out = np.vstack([self._C_meas, C_gap])
        self._out = np.empty(2 * self.n_bearings, dtype=complex)
        self._meas, self._gap = self._out[:self.n_bearings], self._out[self.n_bearings:]
        self._y = np.empty(2 * self.n_bearings)
        self._i = np.empty(self.n_bearings, dtype=complex)
        self._i_axes = self._i.view(np.float64)  # views made once: each costs a call per step
        self._meas_axes = self._meas.view(np.float64)
        self._gap_axes = self._gap.view(np.float64)
        self.watch = BearingWatch.for_machine(machine)
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self) -> None:
        """Back to the initial conditions: offset rotor at rest, empty delay line, speed and
        noise generator as at construction."""
        self.k = 0
        self.plant.set_speed(self._initial_speed)
        self.plant.x = rigid_offset_state(self.plant, self.initial_offset)
        self.plant.phasor = 1.0 + 0j
        self.plant.t = 0.0
        self.speed = self._initial_speed
        self.target_speed = self._initial_target
        self.rng = np.random.default_rng(self.seed)
        self._queue = deque(np.zeros(self.n_bearings, dtype=complex) for _ in range(self.delay))
        self.watch.reset()
        self.fault = ""
        self._outputs()

    def _outputs(self) -> None:
        """Outputs of the current state (one product), the clearance watch and the fault
        check on them."""
        x = self.plant.x
        np.dot(self._C_out, x, out=self._out)
        if self._C_out_conj is not None:
            self._out += self._C_out_conj @ x.conj()
        # one sum: any nan or inf in the state makes it non-finite (so does a state near
        # 1e308, far beyond every runaway bound)
        if not cmath.isfinite(np.add.reduce(x)):
            self.fault = f"non-finite state at sample {self.k} (t = {self.t:.6g} s)"
            return
        why = self.watch.update(self._gap)
        if why:
            self.fault = f"{why} at sample {self.k} (t = {self.t:.6g} s)"

    @property
    def t(self) -> float:
        """Time of the current sample k [s]."""
        return self.k * self.dt

    def set_target_speed(self, target: float) -> None:
        """New run-up target [rad/s] (reached at ``acceleration``)."""
        target = float(target)
        if not math.isfinite(target):
            raise ValueError(f"speed: must be finite [rad/s], got {target!r}")
        self.target_speed = target

    # ------------------------------------------------------------------ the sample

    def measure(self) -> np.ndarray:
        """Measured displacement of sample k per axis [m] (sensor voltage / gain + noise).
        The returned array is reused by the next call."""
        y = self._y
        np.copyto(y, self._meas_axes)  # (x0, y0, x1, y1, ...): the axis order
        if self.sensor_noise > 0:
            y += self.rng.normal(0.0, self.sensor_noise, y.shape)
        return y

    def gap_displacements(self) -> np.ndarray:
        """Complex rotor displacement at each actuator (relative to its stator node) [m]."""
        return self._gap.copy()

    def step(self, currents: np.ndarray) -> None:
        """Hold the control currents ``currents`` [A] per axis, computed from sample k, and
        advance to sample k+1 (through the input delay line and the actuator law).
        The amplifier limit clips the currents; non-finite currents are refused
        (ValueError), and so is a step of a faulted twin (RuntimeError: reset it)."""
        if self.fault:
            raise RuntimeError(f"twin in fault ({self.fault}): reset it first")
        i, iv = self._i, self._i_axes
        np.copyto(iv, currents)  # axis pairs (x, y) -> x + j y per bearing
        if not np.isfinite(iv).all():
            raise ValueError(f"currents: must be finite [A], got {list(currents)}")
        if self._limit is not None:  # np.clip, without its Python layers
            np.minimum(np.maximum(iv, self._neg_limit, out=iv), self._limit, out=iv)
        if self.delay:
            self._queue.append(i.copy())
            i = self._queue.popleft()
        if self._nl is not None:
            i = self._nonlinear_input(i)
        if self.watch.in_contact:  # auxiliary bearing force, as the current that gives it
            z = self._gap
            r = np.abs(z)
            contact = r >= self.watch.clearance
            f = np.where(contact, self._contact_force(z, r), 0.0)
            # the current that gives it, axis by axis: -ki i = f
            i = i - (f.view(np.float64) / self._ki_axis).view(np.complex128)
        self.plant.step(i)
        self.k += 1
        if self.acceleration > 0 and self.speed != self.target_speed:
            self.speed = speed_profile(self.speed, self.target_speed, self.acceleration, self.dt)
        elif self.speed != self.target_speed:
            self.speed = self.target_speed
        if (abs(self.speed - self.plant.speed) >= self.speed_resolution
                or (self.speed == self.target_speed and self.speed != self.plant.speed)):
            self.plant.set_speed(self.speed)
        self._outputs()

    def _contact_force(self, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Radial force of the auxiliary bearings on the rotor [N] (complex, per bearing)."""
        c = self.watch.clearance
        n = z / np.where(r > 0, r, 1.0)
        v = self._C_vel @ self.plant.x
        v_r = (np.conj(n) * v).real
        pen = np.minimum(np.maximum(r - c, 0.0), AUX_MAX_PENETRATION * c)
        f = np.minimum(self._k_aux * pen + self._c_aux * v_r, self._f_aux_max)
        return -np.maximum(f, 0.0) * n  # the aux bearing can push, not pull

    def _nonlinear_input(self, i: np.ndarray) -> np.ndarray:
        """The held input under eq. 6 at sample k: per bearing (complex, x + jy) the
        current ``i_eff`` [A] for which the linear plant's force ``-ki i_eff + ks x``
        (eq. 7) is the pair force ``F_nl(i, x)`` of eq. 6, ``i_eff = (ks x - F_nl) / ki``,
        axis by axis. ``i`` [A] is within the amplifier limit (:meth:`step` clips it).
        Returns a view of a work array, valid until the next call.

        Plain floats, axis by axis: on a few axes a dozen float operations each cost less
        than as many numpy calls (measured here: 3.6 µs against 11.7 µs for 4 axes)."""
        out = []
        for ic, x, (c, i0, lo, hi, K_ki, ks_ki) in zip(
                np.ascontiguousarray(i).view(np.float64).tolist(),
                self._gap_axes.tolist(), self._nl.axes, strict=True):
            x = lo if x < lo else hi if x > hi else x  # the linear plant may cross the gap
            near = i0 - ic  # the coil of the +x magnet, over its air gap c - x
            far = i0 + ic
            near = near / (c - x) if near > 0.0 else 0.0  # a coil current cannot reverse
            far = far / (c + x) if far > 0.0 else 0.0
            out.append(ks_ki * x + K_ki * (far * far - near * near))  # (ks x - F_nl) / ki
        work = self._nl.out
        work[:] = out
        return work.view(np.complex128)

    def report(self) -> dict:
        """Plain summary for diagnostics: sample, time, speed, per-bearing clearance watch."""
        return {"k": self.k, "t": self.t, "speed": self.plant.speed,
                "bearings": self.watch.report()}


def controller_settings(machine: Machine) -> list[dict]:
    """Each bearing's amplifier and sensor gain (``[x, y]`` values when given per axis and
    different) and current limit as plain dicts, the shape
    :class:`amb_controller.channel.ControllerBank` takes (the controller core never reads
    the machine file itself); the laws are :func:`controller_laws`."""
    def amp(b, key: str):  # one value, or [x, y] for an amplifier given per axis
        x, y = (getattr(a, key) for a in b.axis_amplifiers)
        return x if b.amplifier_isotropic else [x, y]

    def sensor_gain(b):  # one value, or [x, y] for a sensor given per axis
        x, y = (a.gain for a in b.axis_sensors)
        return x if x == y else [x, y]

    return [{"name": b.name, "amp_gain": amp(b, "gain"), "amp_tau": amp(b, "tau"),
             "sensor_gain": sensor_gain(b), "max_current": list(b.axis_max_current)}
            for b in machine.magnetic_bearings]


def controller_laws(machine: Machine) -> list[dict]:
    """The machine's laws (:func:`amb_model.control_laws.machine_laws`) as the plain
    settings :class:`amb_controller.channel.ControllerBank` takes."""
    return [law.settings() for law in machine_laws(machine)]
