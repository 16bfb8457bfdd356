"""The machine description: one YAML file read by every node and every analysis.

The schema is the public contract of ``docs/machine_file.md``. SI units throughout
(m, kg, s, N, A, V). Bad input raises :class:`MachineError`, a ``ValueError``
whose message names the offending field by its path, for example
``magnetic_bearings[1].sensor.tau: must be >= 0, got -1e-05``.

Every number is finite and bounded to a physically meaningful range (the bounds and their
reasons are in docs/machine_file.md, "Bounds"): a machine that loads can be assembled,
reduced and analysed without overflow, and names that end up in file names and topic
labels are plain identifiers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    StrictBool,
    StrictInt,
    StringConstraints,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from .safe_yaml import YamlInputError, load_text, read_regular_file

__all__ = ["Machine", "MachineError", "G_ACCEL"]

G_ACCEL = 9.81  # m/s^2, gravity acts along -y


class MachineError(ValueError):
    """A machine description that cannot be used; the message names the field path."""


class _FieldError(ValueError):
    """A section's check that names one of its fields: ``_describe`` adds ``field`` to the
    section's path (``controllers[0].input_matrix: must be 2 x 2 ...``)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    @field_validator("*", mode="before")
    @classmethod
    def _no_boolean_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        """A boolean is not a number: ``k: yes`` would otherwise read as 1 N/m. (Numbers
        stay lax: YAML 1.1 reads ``1e6`` as a string, which is taken as 1e6.)"""
        if not _takes_numbers(cls.model_fields[info.field_name].annotation):
            return value
        items = value if isinstance(value, (list, tuple)) else (value,)
        if any(isinstance(v, bool) for v in items):
            raise ValueError(f"must be a number, not a boolean, got {_short(value)}")
        return value


def _takes_numbers(annotation: Any) -> bool:
    """Whether a field's type is a number, or a list or union of numbers (not a bool)."""
    if annotation in (float, int):
        return True
    return any(_takes_numbers(a) for a in get_args(annotation) if a is not bool)


# --- bounds (docs/machine_file.md, "Bounds") -------------------------------------------
LENGTH = (1e-4, 100.0)  # m, a shaft section: 0.1 mm .. 100 m
DIAMETER = (1e-4, 10.0)  # m, od: 0.1 mm .. 10 m
MIN_WALL = 1e-5  # m, (od - id) / 2: thinner is not a tube
MODULUS = (1e6, 1e18)  # Pa, E and G: soft polymers .. 1e6 x diamond (an ideally rigid
#                        section, as validation models use one)
POISSON = (-0.9, 0.499)  # nu: auxetic foams .. rubber; nu -> -1 sends G to infinity
DENSITY = (1e-4, 1e5)  # kg/m^3: aerogel (1) and a massless-shaft idealisation .. osmium
#                        (22 600) with margin
MASS_MAX = 1e6  # kg, a lumped mass (a large turbogenerator rotor is ~300 t)
INERTIA_MAX = 1e6  # kg m^2
STIFFNESS_MAX = 1e16  # N/m, a spring (a steel contact is ~1e9..1e10; 1e14 and more pin a
#                      node, the usual idealisation of a pinned support)
DAMPING_MAX = 1e9  # N s/m
STATOR_MASS = (1e-3, MASS_MAX)  # kg
CLEARANCE = (1e-6, 0.1)  # m, auxiliary bearing: 1 um .. 100 mm
AIR_GAP = (1e-6, 0.1)  # m
TIME_MAX = 100.0  # s, any time constant
TIME_MIN = 1e-9  # s, a nonzero time constant: shorter is 0 for any AMB (and overflows
#                  the exact discretisation: exp(dt/tau) at dt = 1e-4 s)
GAIN = (1e-12, 1e12)  # sensor, amplifier, PID kc: a loop gain outside this is a typo
COEFF_MAX = 1e30  # |transfer function coefficient|
MAX_ELEMENTS = 1000  # rotor elements after splitting (a dense eigenproblem of 4000 states)
MAX_ITEMS = 1000  # entries of any list section
MAX_BEARINGS = 32
MAX_TF_ORDER = 12
MAX_LAW_STATES = 64  # rows and columns of a law's matrices, channels of one law
# a control axis "bearing.axis": the bearing's name, then x or y
AXIS_NAME = r"^[A-Za-z][A-Za-z0-9_]{0,31}\.[xy]$"
# bearing names become file names (sensitivity_<name>.csv), topic labels (<name>.x) and
# rerun entity paths: a plain identifier, no separators, dots, spaces or "..".
BEARING_NAME = r"^[A-Za-z][A-Za-z0-9_]{0,31}$"
MACHINE_NAME = r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$"

NonNeg = Field(ge=0)


MaterialName = Annotated[str, StringConstraints(min_length=1, max_length=64)]


class Material(_Section):
    """Isotropic material; give two of E, G, nu (G = E / (2 (1 + nu)))."""

    E: float | None = Field(default=None, ge=MODULUS[0], le=MODULUS[1])  # Pa
    G: float | None = Field(default=None, ge=MODULUS[0] / 10, le=MODULUS[1])  # Pa
    nu: float | None = Field(default=None, gt=-1.0, lt=0.5)
    rho: float = Field(ge=DENSITY[0], le=DENSITY[1])  # kg/m^3

    @model_validator(mode="after")
    def _two_of_three(self) -> Material:
        given = [v is not None for v in (self.E, self.G, self.nu)]
        if sum(given) < 2:
            raise ValueError("give two of E, G, nu")
        if all(given):
            g = self.E / (2 * (1 + self.nu))
            if abs(g - self.G) > 1e-3 * self.G:
                raise ValueError(
                    f"E, G and nu disagree: E/(2(1+nu)) = {g:.6g} but G = {self.G:.6g}"
                )
        if not -1.0 < self.poisson_ratio < 0.5:
            raise ValueError(
                f"E and G imply nu = E/(2G) - 1 = {self.poisson_ratio:.4g}, "
                "expected -1 < nu < 0.5"
            )
        if not POISSON[0] <= self.poisson_ratio <= POISSON[1]:
            raise ValueError(f"nu = {self.poisson_ratio:.4g} is outside the physical range "
                             f"{POISSON[0]} .. {POISSON[1]}")
        for name, value in (("E", self.youngs_modulus), ("G", self.shear_modulus)):
            if not MODULUS[0] / 10 <= value <= MODULUS[1]:
                raise ValueError(f"{name} = {value:.4g} Pa (implied) is outside "
                                 f"{MODULUS[0] / 10:g} .. {MODULUS[1]:g} Pa")
        return self

    @property
    def youngs_modulus(self) -> float:
        """E [Pa]."""
        if self.E is not None:
            return self.E
        return 2 * self.G * (1 + self.nu)

    @property
    def shear_modulus(self) -> float:
        """G [Pa]."""
        if self.G is not None:
            return self.G
        return self.E / (2 * (1 + self.nu))

    @property
    def poisson_ratio(self) -> float:
        """nu [-]; from E and G when only those are given (nu = E/(2G) - 1)."""
        if self.nu is not None:
            return self.nu
        return self.E / (2 * self.G) - 1


class Element(_Section):
    """A shaft section spanning nodes i, i+1 (split into ``n`` equal elements)."""

    length: float = Field(ge=LENGTH[0], le=LENGTH[1])  # m
    od: float = Field(ge=DIAMETER[0], le=DIAMETER[1])  # m
    id: float = Field(default=0.0, ge=0)  # m
    material: str = Field(max_length=64)
    n: StrictInt = Field(default=1, ge=1, le=MAX_ELEMENTS)

    @model_validator(mode="after")
    def _hollow(self) -> Element:
        if self.id >= self.od:
            raise ValueError(f"id must be < od, got id={self.id} and od={self.od}")
        if (self.od - self.id) / 2 < MIN_WALL:
            raise ValueError(f"wall (od - id)/2 = {(self.od - self.id) / 2:.3g} m is thinner "
                             f"than {MIN_WALL:g} m")
        if self.length / self.n < LENGTH[0]:
            raise ValueError(f"length/n = {self.length / self.n:.3g} m: split elements must be "
                             f">= {LENGTH[0]:g} m long")
        return self


class Mass(_Section):
    """A disk or concentrated mass on a rotor node."""

    node: StrictInt = Field(ge=0)
    m: float = Field(ge=0, le=MASS_MAX)  # kg
    jp: float = Field(default=0.0, ge=0, le=INERTIA_MAX)  # kg m^2, polar
    jt: float = Field(default=0.0, ge=0, le=INERTIA_MAX)  # kg m^2, transverse


class Rotor(_Section):
    beam_theory: Literal["timoshenko", "rayleigh", "euler_bernoulli"] = "timoshenko"
    elements: list[Element] = Field(min_length=1, max_length=MAX_ELEMENTS)
    masses: list[Mass] = Field(default=[], max_length=MAX_ITEMS)
    rotating_damping: float = Field(default=0.0, ge=0, le=1.0)  # s, C_r = beta * K_shaft

    @model_validator(mode="after")
    def _size(self) -> Rotor:
        if self.n_elements > MAX_ELEMENTS:
            raise ValueError(f"{self.n_elements} elements after splitting, at most "
                             f"{MAX_ELEMENTS}")
        return self

    @property
    def n_elements(self) -> int:
        return sum(e.n for e in self.elements)

    @property
    def n_nodes(self) -> int:
        return self.n_elements + 1




class Support(_Section):
    """Passive spring/damper from a rotor node to ground (or to ``to_node``): isotropic
    ``k``, ``c``, or the axis terms of ``[fx, fy] = -K [x, y] - C [x', y']`` with
    ``K = [[kxx, kxy], [kyx, kyy]]`` and ``C = [[cxx, cxy], [cyx, cyy]]`` (N/m, N s/m)."""

    node: StrictInt = Field(ge=0)
    k: float = Field(default=0.0, ge=0, le=STIFFNESS_MAX)  # N/m
    c: float = Field(default=0.0, ge=0, le=DAMPING_MAX)  # N s/m
    kxx: float | None = Field(default=None, ge=0, le=STIFFNESS_MAX)
    kyy: float | None = Field(default=None, ge=0, le=STIFFNESS_MAX)
    kxy: float = Field(default=0.0, ge=-STIFFNESS_MAX, le=STIFFNESS_MAX)
    kyx: float = Field(default=0.0, ge=-STIFFNESS_MAX, le=STIFFNESS_MAX)
    cxx: float | None = Field(default=None, ge=0, le=DAMPING_MAX)
    cyy: float | None = Field(default=None, ge=0, le=DAMPING_MAX)
    cxy: float = Field(default=0.0, ge=-DAMPING_MAX, le=DAMPING_MAX)
    cyx: float = Field(default=0.0, ge=-DAMPING_MAX, le=DAMPING_MAX)
    to_node: StrictInt | None = Field(default=None, ge=0)

    @model_validator(mode="after")
    def _either_isotropic_or_axis_terms(self) -> Support:
        # by value, not by the keys given: a dumped support (every field written, the
        # unused ones None or 0) must load back as it was
        for letter in ("k", "c"):
            direct = [letter + a for a in ("xx", "yy")]
            cross = [letter + a for a in ("xy", "yx")]
            given = [key for key in direct if getattr(self, key) is not None]
            given += [key for key in cross if getattr(self, key) != 0]
            if given and getattr(self, letter) != 0:
                raise ValueError(f"give either {letter} or the axis terms {given}, not both")
            missing = [key for key in direct if getattr(self, key) is None]
            if given and missing:
                raise ValueError(f"{given} need the direct terms {direct} both (missing "
                                 f"{missing})")
        return self

    def _matrix(self, letter: str) -> np.ndarray:
        """The 2 x 2 matrix of ``k`` or ``c``: the isotropic value on the diagonal, or the
        axis terms ``[[xx, xy], [yx, yy]]``."""
        xx, yy = getattr(self, letter + "xx"), getattr(self, letter + "yy")
        if xx is None or yy is None:
            value = getattr(self, letter)
            return np.array([[value, 0.0], [0.0, value]])
        return np.array([[xx, getattr(self, letter + "xy")], [getattr(self, letter + "yx"), yy]])

    @property
    def stiffness(self) -> np.ndarray:
        """K [N/m] as the 2 x 2 matrix of ``[fx, fy] = -K [x, y]``."""
        return self._matrix("k")

    @property
    def damping(self) -> np.ndarray:
        """C [N s/m] as the 2 x 2 matrix of ``[fx, fy] = -C [x', y']``."""
        return self._matrix("c")

    @property
    def isotropic(self) -> bool:
        """The same in x and y and uncoupled (``k``/``c`` alone). A cross-coupling with
        ``kxy = -kyx`` is not, though the complex-coordinate model holds it too
        (``plant.anisotropic_supports`` names the supports that need conj(q))."""
        return all(m[0, 1] == 0 and m[1, 0] == 0 and m[0, 0] == m[1, 1]
                   for m in (self.stiffness, self.damping))


class StatorNode(_Section):
    """A non-rotating point mass on a spring/damper to ground."""

    m: float = Field(ge=STATOR_MASS[0], le=STATOR_MASS[1])  # kg
    k: float = Field(default=0.0, ge=0, le=STIFFNESS_MAX)  # N/m
    c: float = Field(default=0.0, ge=0, le=DAMPING_MAX)  # N s/m


class StatorLink(_Section):
    nodes: tuple[StrictInt, StrictInt]
    k: float = Field(default=0.0, ge=0, le=STIFFNESS_MAX)
    c: float = Field(default=0.0, ge=0, le=DAMPING_MAX)


class Stator(_Section):
    nodes: list[StatorNode] = Field(min_length=1, max_length=MAX_ITEMS)
    links: list[StatorLink] = Field(default=[], max_length=MAX_ITEMS)


class Actuator(_Section):
    """Electromagnet pair: either (K, i0, c) of eq. 5-7 or the coefficients (ki, ks)."""

    K: float | None = Field(default=None, ge=1e-12, le=1e3)  # N m^2/A^2
    i0: float | None = Field(default=None, ge=1e-6, le=1e4)  # A, bias current
    c: float | None = Field(default=None, ge=AIR_GAP[0], le=AIR_GAP[1])  # m, air gap
    ki: float | None = Field(default=None, ge=1e-6, le=1e8)  # N/A
    ks: float | None = Field(default=None, ge=0, le=STIFFNESS_MAX)  # N/m
    max_current: float | None = Field(default=None, gt=0, le=1e4)  # A, amplifier limit

    @model_validator(mode="after")
    def _one_form(self) -> Actuator:
        physical = [v is not None for v in (self.K, self.i0, self.c)]
        coeffs = [v is not None for v in (self.ki, self.ks)]
        if all(coeffs) and not any(physical):
            return self
        if not (all(physical) and not any(coeffs)):
            raise ValueError("give either {K, i0, c} or {ki, ks}")
        ki, ks = self.coefficients
        if not (1e-6 <= ki <= 1e8 and ks <= STIFFNESS_MAX):
            raise ValueError(f"K, i0, c give ki = {ki:.3g} N/A and ks = {ks:.3g} N/m, outside "
                             f"1e-06 .. 1e+08 N/A and <= {STIFFNESS_MAX:g} N/m")
        return self

    @property
    def coefficients(self) -> tuple[float, float]:
        """(ki [N/A], ks [N/m]) of F = -ki ic + ks x (eq. 7)."""
        if self.ki is not None:
            return self.ki, self.ks
        return 4 * self.K * self.i0 / self.c**2, 4 * self.K * self.i0**2 / self.c**3


class ActuatorAxes(_Section):
    """An actuator given per axis, ``{x: {...}, y: {...}}``: a gravity-loaded bearing runs
    another bias current (so another ki and ks) in y than in x."""

    x: Actuator
    y: Actuator


def _per_axis_form(value: Any, axes_type: type) -> str:
    """Which form a per-axis-capable section takes: a dict of the file (validation) or an
    instance (serialisation)."""
    if isinstance(value, axes_type) or (isinstance(value, dict)
                                        and ("x" in value or "y" in value)):
        return "~axes"
    return "~one"


def _per_axis_pair(value: Any) -> tuple:
    """(x, y) of a section given per axis (``{x: ..., y: ...}``), or (it, it)."""
    return (value.x, value.y) if isinstance(value, (ActuatorAxes, LagAxes, ControllerAxes)) \
        else (value, value)


# one actuator for both axes, or one per axis (the "~" tags are left out of error paths)
ActuatorField = Annotated[Union[Annotated[Actuator, Tag("~one")],  # noqa: UP007
                                Annotated[ActuatorAxes, Tag("~axes")]],
                          Discriminator(lambda v: _per_axis_form(v, ActuatorAxes))]


class Lag(_Section):
    """First-order block gain / (tau s + 1)."""

    gain: float = Field(ge=GAIN[0], le=GAIN[1])
    tau: float = Field(default=0.0, ge=0, le=TIME_MAX)  # s

    @model_validator(mode="after")
    def _not_tiny(self) -> Lag:
        _time_constant("tau", self.tau)
        return self


class LagAxes(_Section):
    """A sensor or an amplifier given per axis, ``{x: {gain, tau}, y: {gain, tau}}``."""

    x: Lag
    y: Lag


# one sensor or amplifier for both axes, or one per axis
LagField = Annotated[Union[Annotated[Lag, Tag("~one")],  # noqa: UP007
                           Annotated[LagAxes, Tag("~axes")]],
                     Discriminator(lambda v: _per_axis_form(v, LagAxes))]


class PID(_Section):
    kc: float = Field(ge=GAIN[0], le=GAIN[1])
    ti: float | None = Field(default=None, ge=1e-9, le=1e4)  # s, None = no integral
    td: float = Field(default=0.0, ge=0, le=TIME_MAX)  # s
    tau_d: float = Field(default=0.0, ge=0, le=TIME_MAX)  # s
    form: Literal["parallel", "series"] = "parallel"

    @model_validator(mode="after")
    def _causal(self) -> PID:
        _time_constant("td", self.td)
        _time_constant("tau_d", self.tau_d)
        if self.td > 0 and self.tau_d <= 0:
            raise ValueError("tau_d must be > 0 when td > 0 (the derivative needs a causal pole)")
        return self


def _time_constant(name: str, value: float) -> None:
    if 0 < value < TIME_MIN:
        raise ValueError(f"{name}: a time constant must be 0 or >= {TIME_MIN:g} s, got {value:g}")


def _trim(coefficients: list[float]) -> list[float]:
    out = list(coefficients)
    while len(out) > 1 and out[0] == 0:
        out.pop(0)
    return out


class TF(_Section):
    """Polynomial transfer function, highest power first (eq. 13)."""

    num: list[float] = Field(min_length=1, max_length=MAX_TF_ORDER + 1)
    den: list[float] = Field(min_length=1, max_length=MAX_TF_ORDER + 1)

    @model_validator(mode="after")
    def _proper(self) -> TF:
        for key in ("num", "den"):
            for i, v in enumerate(getattr(self, key)):
                if v != 0 and not 1 / COEFF_MAX <= abs(v) <= COEFF_MAX:
                    raise ValueError(f"{key}[{i}] = {v:.3g}: a nonzero coefficient must lie "
                                     f"within {1 / COEFF_MAX:g} .. {COEFF_MAX:g} in magnitude")
        num, den = _trim(self.num), _trim(self.den)
        if den == [0]:
            raise ValueError("den must not be zero")
        if len(num) > len(den):
            raise ValueError(
                f"must be proper: numerator degree {len(num) - 1} > "
                f"denominator degree {len(den) - 1}"
            )
        return self


class Controller(_Section):
    pid: PID | None = None
    tf: TF | None = None

    @model_validator(mode="after")
    def _some_law(self) -> Controller:
        if self.pid is None and self.tf is None:
            raise ValueError("give pid, tf or both (tf then in series with pid)")
        return self


class ControllerAxes(_Section):
    """A bearing's law given per axis, ``{x: {pid/tf}, y: {pid/tf}}``: e.g. other gains on
    the gravity-loaded axis."""

    x: Controller
    y: Controller


# one law for both axes, or one per axis (the "~" tags are left out of error paths)
ControllerField = Annotated[Union[Annotated[Controller, Tag("~one")],  # noqa: UP007
                                  Annotated[ControllerAxes, Tag("~axes")]],
                            Discriminator(lambda v: _per_axis_form(v, ControllerAxes))]


Entry = Annotated[float, Field(ge=-COEFF_MAX, le=COEFF_MAX)]
Matrix = Annotated[list[Annotated[list[Entry], Field(max_length=MAX_LAW_STATES)]],
                   Field(max_length=MAX_LAW_STATES)]
AxisName = Annotated[str, StringConstraints(pattern=AXIS_NAME)]


def _shape(name: str, rows: list[list[float]], n_rows: int, n_cols: int,
           meaning: str) -> None:
    """A matrix given as a list of rows must be n_rows x n_cols."""
    lengths = sorted({len(r) for r in rows})
    if len(lengths) > 1:
        raise _FieldError(name, f"rows of different lengths {lengths}")
    if len(rows) != n_rows or (rows and lengths[0] != n_cols):
        got = f"{len(rows)} x {lengths[0]}" if rows else "an empty matrix"
        raise _FieldError(name, f"must be {n_rows} x {n_cols} ({meaning}), got {got}")


class StateSpaceLaw(_Section):
    """A continuous law ``w' = A w + B u``, ``y = C w + D u``: ``u`` the sensor voltages of
    the law's inputs [V], ``y`` the amplifier commands of its outputs [V], ``A`` in 1/s.
    ``A``, ``B`` and ``C`` may be left out together (a static gain ``D``)."""

    A: Matrix = []
    B: Matrix = []
    C: Matrix = []
    D: Matrix


class ControlLaw(_Section):
    """One entry of ``controllers``: a law from sensor signals to amplifier commands
    (docs/machine_file.md, "Controllers"). Either SISO ``channels`` between an
    ``input_matrix`` (channels x inputs) and an ``output_matrix`` (outputs x channels),
    or a ``state_space``."""

    name: str = Field(pattern=BEARING_NAME)
    inputs: list[AxisName] = Field(min_length=1, max_length=2 * MAX_BEARINGS)
    outputs: list[AxisName] = Field(min_length=1, max_length=2 * MAX_BEARINGS)
    input_matrix: Matrix | None = None
    channels: list[Controller] | None = Field(default=None, min_length=1,
                                              max_length=MAX_LAW_STATES)
    output_matrix: Matrix | None = None
    state_space: StateSpaceLaw | None = None

    @model_validator(mode="after")
    def _one_form_of_the_right_shape(self) -> ControlLaw:
        for key in ("inputs", "outputs"):
            names = getattr(self, key)
            twice = sorted({a for a in names if names.count(a) > 1})
            if twice:
                raise _FieldError(key, f"{twice} named more than once")
        n_in, n_out = len(self.inputs), len(self.outputs)
        channel_keys = ("input_matrix", "channels", "output_matrix")
        given = [k for k in channel_keys if getattr(self, k) is not None]
        if self.state_space is not None:
            if given:
                raise ValueError(f"give either state_space or {list(channel_keys)}, not both "
                                 f"(got state_space and {given})")
            ss = self.state_space
            n = len(ss.A)
            if n == 0 and (ss.B or ss.C):
                raise _FieldError("state_space", "A is empty (a static gain D), so B and C "
                                  "must be empty too")
            _shape("state_space.A", ss.A, n, n, "states x states")
            if n:
                _shape("state_space.B", ss.B, n, n_in, "states x inputs")
                _shape("state_space.C", ss.C, n_out, n, "outputs x states")
            _shape("state_space.D", ss.D, n_out, n_in, "outputs x inputs")
            return self
        missing = [k for k in channel_keys if getattr(self, k) is None]
        if missing:
            raise ValueError(f"give state_space, or {list(channel_keys)} together (missing "
                             f"{missing})")
        n_ch = len(self.channels)
        _shape("input_matrix", self.input_matrix, n_ch, n_in, "channels x inputs")
        _shape("output_matrix", self.output_matrix, n_out, n_ch, "outputs x channels")
        return self


class MagneticBearing(_Section):
    name: str = Field(min_length=1, pattern=BEARING_NAME)
    actuator_node: StrictInt = Field(ge=0)
    sensor_node: StrictInt = Field(ge=0)
    stator_actuator_node: StrictInt | None = Field(default=None, ge=0)
    stator_sensor_node: StrictInt | None = Field(default=None, ge=0)
    actuator: ActuatorField
    sensor: LagField  # V/m, s; or {x: ..., y: ...}
    amplifier: LagField  # A/V, s; or {x: ..., y: ...}
    # None: entries of `controllers` drive it; {x: ..., y: ...}: a law per axis
    controller: ControllerField | None = None
    clearance: float | None = Field(default=None, ge=CLEARANCE[0],
                                    le=CLEARANCE[1])  # m, auxiliary bearing radial clearance
    # Two bearings on one rotor actuator node are refused unless this says why (e.g. a
    # redundant actuator pair on one lamination stack): a typo in a node index is common.
    shares_actuator_node: str | None = Field(default=None, min_length=1, max_length=200)

    @model_validator(mode="after")
    def _clearance_inside_the_gap(self) -> MagneticBearing:
        c = self.air_gap
        if self.clearance is not None and c is not None and self.clearance >= c:
            raise ValueError(f"clearance: the auxiliary bearing clearance {self.clearance:g} m "
                             f"must be smaller than the magnetic air gap c = {c:g} m (the "
                             "rotor must touch down before it hits the magnets)")
        return self

    @property
    def axis_actuators(self) -> tuple[Actuator, Actuator]:
        """The actuator of the x axis and of the y axis (the same one unless given per
        axis)."""
        return _per_axis_pair(self.actuator)

    @property
    def air_gap(self) -> float | None:
        """The smallest magnetic air gap ``c`` [m] its actuators give (None if none does)."""
        gaps = [a.c for a in self.axis_actuators if a.c is not None]
        return min(gaps) if gaps else None

    @property
    def axis_coefficients(self) -> np.ndarray:
        """``[[ki_x, ks_x], [ki_y, ks_y]]`` [N/A, N/m] (eq. 7 per axis)."""
        return np.array([a.coefficients for a in self.axis_actuators], dtype=float)

    @property
    def actuator_isotropic(self) -> bool:
        """The same ki and ks in x and y (the complex-coordinate model holds it)."""
        (kx, sx), (ky, sy) = self.axis_coefficients
        return kx == ky and sx == sy

    @property
    def axis_sensors(self) -> tuple[Lag, Lag]:
        """The sensor of the x axis and of the y axis (the same one unless given per axis)."""
        return _per_axis_pair(self.sensor)

    @property
    def sensor_isotropic(self) -> bool:
        """The same sensor gain and lag in x and y."""
        return self.axis_sensors[0] == self.axis_sensors[1]

    @property
    def axis_amplifiers(self) -> tuple[Lag, Lag]:
        """The amplifier of the x axis and of the y axis (the same one unless given per
        axis)."""
        return _per_axis_pair(self.amplifier)

    @property
    def amplifier_isotropic(self) -> bool:
        """The same amplifier gain and lag in x and y."""
        return self.axis_amplifiers[0] == self.axis_amplifiers[1]

    @property
    def axis_controllers(self) -> tuple[Controller, Controller] | None:
        """The bearing's own law of the x axis and of the y axis (the same one unless given
        per axis); None when entries of ``controllers`` drive it."""
        return None if self.controller is None else _per_axis_pair(self.controller)

    @property
    def axis_max_current(self) -> tuple[float | None, float | None]:
        """The amplifier limit [A] of the x and the y axis (None = none)."""
        return tuple(a.max_current for a in self.axis_actuators)


class Unbalance(_Section):
    node: StrictInt = Field(ge=0)
    me: float = Field(ge=0, le=10.0)  # kg m
    phase: float = Field(default=0.0, ge=-1e3, le=1e3)  # rad


class StaticLoad(_Section):
    node: StrictInt = Field(ge=0)
    fx: float = Field(default=0.0, ge=-1e9, le=1e9)  # N
    fy: float = Field(default=0.0, ge=-1e9, le=1e9)  # N


class ModelSettings(_Section):
    """Reduction and modal damping: ``modal_damping`` is the equivalent viscous damping
    ratio [-] given to every retained mode of the non-rotating mechanical model (the
    paper's stand-in for hysteretic damping; a rigid-body mode, at 0 rad/s, gets none)."""

    guyan: StrictBool = True
    n_modes: StrictInt | None = Field(default=None, ge=1, le=4 * MAX_ELEMENTS + 4 * MAX_ITEMS)
    modal_damping: float = Field(default=0.0, ge=0.0, lt=1.0)


class TwinSettings(_Section):
    """How the twin runs this machine: ``dt`` [s] is the sample period the model and
    controller nodes use when their own ``dt`` parameter is 0 (None = not given)."""

    dt: float | None = Field(default=None, ge=1e-7, le=1.0)  # s


class Machine(_Section):
    """A validated machine description (docs/machine_file.md).

    Build with :meth:`from_yaml` or :meth:`from_dict`.
    """

    name: str = Field(default="machine", pattern=MACHINE_NAME)
    materials: dict[MaterialName, Material] = Field(min_length=1, max_length=100)
    rotor: Rotor
    supports: list[Support] = Field(default=[], max_length=MAX_ITEMS)
    stator: Stator | None = None
    magnetic_bearings: list[MagneticBearing] = Field(default=[], max_length=MAX_BEARINGS)
    controllers: list[ControlLaw] = Field(default=[], max_length=2 * MAX_BEARINGS)
    unbalance: list[Unbalance] = Field(default=[], max_length=MAX_ITEMS)
    static_loads: list[StaticLoad] = Field(default=[], max_length=MAX_ITEMS)
    gravity: StrictBool = False
    model: ModelSettings = ModelSettings()
    twin: TwinSettings = TwinSettings()

    @model_validator(mode="after")
    def _references(self) -> Machine:
        n = self.rotor.n_nodes
        last = f"rotor has {n} nodes, 0..{n - 1}"

        def node(path: str, index: int | None) -> None:
            if index is not None and index >= n:
                raise ValueError(f"{path}: node {index} does not exist ({last})")

        for i, e in enumerate(self.rotor.elements):
            if e.material not in self.materials:
                raise ValueError(
                    f"rotor.elements[{i}].material: unknown material {e.material!r}, "
                    f"expected one of {sorted(self.materials)}"
                )
        for i, d in enumerate(self.rotor.masses):
            node(f"rotor.masses[{i}].node", d.node)
        for i, s in enumerate(self.supports):
            node(f"supports[{i}].node", s.node)
            node(f"supports[{i}].to_node", s.to_node)
            if s.to_node == s.node:
                raise ValueError(f"supports[{i}].to_node: must differ from node {s.node}")
        n_stator = len(self.stator.nodes) if self.stator else 0
        if self.stator:
            for i, link in enumerate(self.stator.links):
                if link.nodes[0] == link.nodes[1]:
                    raise ValueError(f"stator.links[{i}].nodes: a link needs two different "
                                     f"stator nodes, got {list(link.nodes)}")
                for j, a in enumerate(link.nodes):
                    if a >= n_stator:
                        raise ValueError(
                            f"stator.links[{i}].nodes[{j}]: stator node {a} does not exist "
                            f"(stator has {n_stator} nodes)"
                        )
        names = set()
        actuators: dict[int, str] = {}
        for i, b in enumerate(self.magnetic_bearings):
            path = f"magnetic_bearings[{i}]"
            if b.name in names:
                raise ValueError(f"{path}.name: duplicate bearing name {b.name!r}")
            names.add(b.name)
            node(f"{path}.actuator_node", b.actuator_node)
            other = actuators.get(b.actuator_node)
            if other is not None and b.shares_actuator_node is None:
                raise ValueError(
                    f"{path}.actuator_node: node {b.actuator_node} already carries bearing "
                    f"{other!r}; one bearing per actuator node (give shares_actuator_node: "
                    "<reason> to place two there on purpose)")
            actuators.setdefault(b.actuator_node, b.name)
            node(f"{path}.sensor_node", b.sensor_node)
            for key in ("stator_actuator_node", "stator_sensor_node"):
                index = getattr(b, key)
                if index is None:
                    continue
                if n_stator == 0:
                    raise ValueError(f"{path}.{key}: needs a stator section (the stator is rigid)")
                if index >= n_stator:
                    raise ValueError(
                        f"{path}.{key}: stator node {index} does not exist "
                        f"(stator has {n_stator} nodes)"
                    )
        self._every_axis_driven_once()
        for i, u in enumerate(self.unbalance):
            node(f"unbalance[{i}].node", u.node)
        for i, f in enumerate(self.static_loads):
            node(f"static_loads[{i}].node", f.node)
        return self

    def _every_axis_driven_once(self) -> None:
        """Each axis of every bearing is driven by exactly one law: its bearing's
        ``controller`` or one entry of ``controllers``; every axis a law names exists."""
        bearings = {b.name for b in self.magnetic_bearings}
        driver: dict[str, str] = {}
        for i, b in enumerate(self.magnetic_bearings):
            if b.controller is not None:
                for a in "xy":
                    driver[f"{b.name}.{a}"] = f"magnetic_bearings[{i}].controller"
        for i, law in enumerate(self.controllers):
            path = f"controllers[{i}]"
            if law.name in {c.name for c in self.controllers[:i]}:
                raise ValueError(f"{path}.name: duplicate law name {law.name!r}")
            for key in ("inputs", "outputs"):
                for j, axis in enumerate(getattr(law, key)):
                    if axis.split(".")[0] not in bearings:
                        raise ValueError(f"{path}.{key}[{j}]: no bearing named "
                                         f"{axis.split('.')[0]!r} (bearings: {sorted(bearings)})")
            for j, axis in enumerate(law.outputs):
                if axis in driver:
                    raise ValueError(f"{path}.outputs[{j}]: axis {axis} is already driven by "
                                     f"{driver[axis]}")
                driver[axis] = path
        undriven = [a for a in self.axis_names if a not in driver]
        if undriven:
            raise ValueError(f"magnetic_bearings: axes {undriven} are driven by no law (give "
                             "the bearing a controller, or name them in the outputs of an "
                             "entry of controllers)")

    # --- construction ---------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Machine:
        """Validate a dict of the docs/machine_file.md shape; raises :class:`MachineError`."""
        if not isinstance(data, dict):
            raise MachineError(f"machine: expected a mapping, got {type(data).__name__}")
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise MachineError(_describe(exc)) from None

    @classmethod
    def from_yaml(cls, path: str | Path) -> Machine:
        """Read and validate a machine file; raises :class:`MachineError`."""
        path = Path(path)
        try:
            text = read_regular_file(path)
        except YamlInputError as exc:
            raise MachineError(f"{path}: cannot read machine file ({exc})") from None
        try:
            data = load_text(text)
        except YamlInputError as exc:
            raise MachineError(f"{path}: {exc}") from None
        try:
            return cls.from_dict(data)
        except MachineError as exc:
            raise MachineError(f"{path}: {exc}") from None

    def with_model(self, **settings: Any) -> Machine:
        """A copy with other reduction settings, e.g. ``m.with_model(n_modes=8)``,
        validated like the file's ``model`` section."""
        try:
            model = ModelSettings.model_validate({**self.model.model_dump(), **settings})
        except ValidationError as exc:
            raise MachineError(_describe(exc, prefix="model")) from None
        return self.model_copy(update={"model": model})

    def bearing(self, name: str) -> MagneticBearing:
        """The magnetic bearing called ``name``."""
        for b in self.magnetic_bearings:
            if b.name == name:
                return b
        known = [b.name for b in self.magnetic_bearings]
        raise MachineError(f"magnetic_bearings: no bearing named {name!r}, expected one of {known}")

    # --- derived geometry -----------------------------------------------------------------

    @property
    def n_nodes(self) -> int:
        """Number of rotor nodes."""
        return self.rotor.n_nodes

    @property
    def node_positions(self) -> np.ndarray:
        """Axial position of every rotor node [m], node 0 at z = 0."""
        lengths = [e.length / e.n for e in self.rotor.elements for _ in range(e.n)]
        return np.concatenate([[0.0], np.cumsum(lengths)])

    @property
    def axis_names(self) -> list[str]:
        """Names of the control axes in message order: ``A.x, A.y, B.x, ...``."""
        return [f"{b.name}.{a}" for b in self.magnetic_bearings for a in ("x", "y")]


def _describe(exc: ValidationError, prefix: str = "") -> str:
    """One line per problem: ``path: what was expected, got value``."""
    lines = []
    for err in exc.errors():
        loc = ((prefix,) if prefix else ()) + tuple(err["loc"])
        cause = err.get("ctx", {}).get("error")
        if isinstance(cause, _FieldError):
            loc += tuple(cause.field.split("."))
        path = _path(loc)
        msg = err["msg"].removeprefix("Value error, ")
        kind = err["type"]
        if kind == "extra_forbidden":
            msg = "unknown key"
        elif kind == "missing":
            msg = "required field missing"
        elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
                  "less_than_equal": "<="}[kind]
            bound = next(iter(err["ctx"].values()))
            msg = f"must be {op} {bound:g}, got {_short(err['input'])}"
        elif "input" in err and kind != "value_error" and not isinstance(err["input"], dict):
            msg = f"{msg}, got {_short(err['input'])}"
        lines.append(f"{path}: {msg}" if path else msg)
    return "; ".join(lines)


def _short(value: Any, limit: int = 60) -> str:
    """repr of an offending input, cut short: never echo a large input back."""
    if isinstance(value, (dict, list, tuple)):
        return f"a {type(value).__name__} of {len(value)} items"
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _path(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, str) and part.startswith("~"):  # a union member's tag
            continue
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            part = str(part)
            if len(part) > 40 or not part.isprintable():
                part = part[:40].encode("unicode_escape").decode()[:40] + "..."
            out += f".{part}" if out else part
    return out
