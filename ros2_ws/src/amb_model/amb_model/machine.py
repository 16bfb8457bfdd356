"""The machine description: one YAML file read by every node and every analysis.

The schema is the public contract of ``docs/machine_file.md``. SI units throughout
(m, kg, s, N, A, V). Bad input raises :class:`MachineError`, a ``ValueError``
whose message names the offending field by its path, for example
``magnetic_bearings[1].sensor.tau: must be >= 0, got -1e-05``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    ValidationError,
    model_validator,
)

__all__ = ["Machine", "MachineError", "G_ACCEL"]

G_ACCEL = 9.81  # m/s^2, gravity acts along -y


class MachineError(ValueError):
    """A machine description that cannot be used; the message names the field path."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


NonNeg = Field(ge=0)


class Material(_Section):
    """Isotropic material; give two of E, G, nu (G = E / (2 (1 + nu)))."""

    E: float | None = Field(default=None, gt=0)  # Pa
    G: float | None = Field(default=None, gt=0)  # Pa
    nu: float | None = Field(default=None, gt=-1.0, lt=0.5)
    rho: float = Field(gt=0)  # kg/m^3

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

    length: float = Field(gt=0)  # m
    od: float = Field(gt=0)  # m
    id: float = Field(default=0.0, ge=0)  # m
    material: str
    n: StrictInt = Field(default=1, ge=1)

    @model_validator(mode="after")
    def _hollow(self) -> Element:
        if self.id >= self.od:
            raise ValueError(f"id must be < od, got id={self.id} and od={self.od}")
        return self


class Mass(_Section):
    """A disk or concentrated mass on a rotor node."""

    node: StrictInt = Field(ge=0)
    m: float = Field(ge=0)  # kg
    jp: float = Field(default=0.0, ge=0)  # kg m^2, polar
    jt: float = Field(default=0.0, ge=0)  # kg m^2, transverse


class Rotor(_Section):
    beam_theory: Literal["timoshenko", "rayleigh", "euler_bernoulli"] = "timoshenko"
    elements: list[Element] = Field(min_length=1)
    masses: list[Mass] = []
    rotating_damping: float = Field(default=0.0, ge=0)  # s, C_r = beta * K_shaft

    @property
    def n_elements(self) -> int:
        return sum(e.n for e in self.elements)

    @property
    def n_nodes(self) -> int:
        return self.n_elements + 1


class Support(_Section):
    """Passive isotropic spring/damper from a rotor node to ground (or to ``to_node``)."""

    node: StrictInt = Field(ge=0)
    k: float = Field(default=0.0, ge=0)  # N/m
    c: float = Field(default=0.0, ge=0)  # N s/m
    to_node: StrictInt | None = Field(default=None, ge=0)


class StatorNode(_Section):
    """A non-rotating point mass on a spring/damper to ground."""

    m: float = Field(gt=0)  # kg
    k: float = Field(default=0.0, ge=0)  # N/m
    c: float = Field(default=0.0, ge=0)  # N s/m


class StatorLink(_Section):
    nodes: tuple[StrictInt, StrictInt]
    k: float = Field(default=0.0, ge=0)
    c: float = Field(default=0.0, ge=0)


class Stator(_Section):
    nodes: list[StatorNode] = Field(min_length=1)
    links: list[StatorLink] = []


class Actuator(_Section):
    """Electromagnet pair: either (K, i0, c) of eq. 5-7 or the coefficients (ki, ks)."""

    K: float | None = Field(default=None, gt=0)  # N m^2/A^2
    i0: float | None = Field(default=None, gt=0)  # A, bias current
    c: float | None = Field(default=None, gt=0)  # m, nominal air gap
    ki: float | None = Field(default=None, gt=0)  # N/A
    ks: float | None = Field(default=None, ge=0)  # N/m
    max_current: float | None = Field(default=None, gt=0)  # A, amplifier limit on i_c

    @model_validator(mode="after")
    def _one_form(self) -> Actuator:
        physical = [v is not None for v in (self.K, self.i0, self.c)]
        coeffs = [v is not None for v in (self.ki, self.ks)]
        if all(physical) and not any(coeffs):
            return self
        if all(coeffs) and not any(physical):
            return self
        raise ValueError("give either {K, i0, c} or {ki, ks}")

    @property
    def coefficients(self) -> tuple[float, float]:
        """(ki [N/A], ks [N/m]) of F = -ki ic + ks x (eq. 7)."""
        if self.ki is not None:
            return self.ki, self.ks
        return 4 * self.K * self.i0 / self.c**2, 4 * self.K * self.i0**2 / self.c**3


class Lag(_Section):
    """First-order block gain / (tau s + 1)."""

    gain: float = Field(gt=0)
    tau: float = Field(default=0.0, ge=0)  # s


class PID(_Section):
    kc: float = Field(gt=0)
    ti: float | None = Field(default=None, gt=0)  # s, None = no integral action
    td: float = Field(default=0.0, ge=0)  # s
    tau_d: float = Field(default=0.0, ge=0)  # s
    form: Literal["parallel", "series"] = "parallel"

    @model_validator(mode="after")
    def _causal(self) -> PID:
        if self.td > 0 and self.tau_d <= 0:
            raise ValueError("tau_d must be > 0 when td > 0 (the derivative needs a causal pole)")
        return self


def _trim(coefficients: list[float]) -> list[float]:
    out = list(coefficients)
    while len(out) > 1 and out[0] == 0:
        out.pop(0)
    return out


class TF(_Section):
    """Polynomial transfer function, highest power first (eq. 13)."""

    num: list[float] = Field(min_length=1)
    den: list[float] = Field(min_length=1)

    @model_validator(mode="after")
    def _proper(self) -> TF:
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


class MagneticBearing(_Section):
    name: str = Field(min_length=1)
    actuator_node: StrictInt = Field(ge=0)
    sensor_node: StrictInt = Field(ge=0)
    stator_actuator_node: StrictInt | None = Field(default=None, ge=0)
    stator_sensor_node: StrictInt | None = Field(default=None, ge=0)
    actuator: Actuator
    sensor: Lag  # V/m, s
    amplifier: Lag  # A/V, s
    controller: Controller
    clearance: float | None = Field(default=None, gt=0)  # m, auxiliary bearing radial clearance


class Unbalance(_Section):
    node: StrictInt = Field(ge=0)
    me: float = Field(ge=0)  # kg m
    phase: float = 0.0  # rad


class StaticLoad(_Section):
    node: StrictInt = Field(ge=0)
    fx: float = 0.0  # N
    fy: float = 0.0  # N


class ModelSettings(_Section):
    guyan: StrictBool = True
    n_modes: StrictInt | None = Field(default=None, ge=1)


class TwinSettings(_Section):
    """How the twin runs this machine: ``dt`` [s] is the sample period the model and
    controller nodes use when their own ``dt`` parameter is 0 (None = not given)."""

    dt: float | None = Field(default=None, gt=0)  # s


class Machine(_Section):
    """A validated machine description (docs/machine_file.md).

    Build with :meth:`from_yaml` or :meth:`from_dict`.
    """

    name: str = "machine"
    materials: dict[str, Material] = Field(min_length=1)
    rotor: Rotor
    supports: list[Support] = []
    stator: Stator | None = None
    magnetic_bearings: list[MagneticBearing] = []
    unbalance: list[Unbalance] = []
    static_loads: list[StaticLoad] = []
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
        for i, b in enumerate(self.magnetic_bearings):
            path = f"magnetic_bearings[{i}]"
            if b.name in names:
                raise ValueError(f"{path}.name: duplicate bearing name {b.name!r}")
            names.add(b.name)
            node(f"{path}.actuator_node", b.actuator_node)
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
        for i, u in enumerate(self.unbalance):
            node(f"unbalance[{i}].node", u.node)
        for i, f in enumerate(self.static_loads):
            node(f"static_loads[{i}].node", f.node)
        return self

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
            text = path.read_text()
        except OSError as exc:
            raise MachineError(f"{path}: cannot read machine file ({exc.strerror})") from None
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise MachineError(f"{path}: not valid YAML ({exc})") from None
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
        path = _path(((prefix,) if prefix else ()) + tuple(err["loc"]))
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
            msg = f"must be {op} {bound:g}, got {err['input']!r}"
        elif "input" in err and kind != "value_error" and not isinstance(err["input"], dict):
            msg = f"{msg}, got {err['input']!r}"
        lines.append(f"{path}: {msg}" if path else msg)
    return "; ".join(lines)


def _path(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out
