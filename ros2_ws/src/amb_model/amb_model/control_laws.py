"""Which law drives which axes: the one description the closed loop, the sampled loop and
the controller node all consume (filled once from the machine file).

A law maps the sensor voltages of its inputs [V] to the amplifier commands of its outputs
[V]. It comes in one of two kinds:

- **on bearings** (``on_axes`` False): it acts alike on x and y, so it is one law on the
  complex signals ``q = x + j y`` of its bearings (indices into ``magnetic_bearings``). A
  bearing's own ``controller`` given once, a per-axis ``controller`` whose two axes have
  the same numbers, and an entry of ``controllers`` with a twin on the other axis (the
  same numbers, the same bearings in the same order) are laws on bearings; every machine
  the same in x and y has only these, and keeps its complex-coordinate model.
- **on axes** (``on_axes`` True): a real law on real signals; inputs and outputs are axis
  indices ``2 j + a`` (bearing ``j``, ``a`` 0 for x, 1 for y) in the signal order ``A.x,
  A.y, B.x, ...``. A per-axis ``controller`` whose axes differ gives one such law per axis
  (named ``A.x``, ``A.y``); an entry of ``controllers`` without an equal twin, or one that
  mixes x and y axes, is one such law. So is any law that drives a bearing whose
  amplifier differs in x and y (the controller node realises each law with the
  amplifiers of its outputs).

Either kind holds ``channels`` (each ``{"pid": ..., "tf": ...}``) between an
``input_matrix`` (channels x inputs) and an ``output_matrix`` (outputs x channels), or a
continuous ``state_space``. Plain data only (lists of floats, dicts of PID/TF settings):
the controller core realises it without reading the machine file
(``amb_controller.mimo.law_state_space``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .machine import ControlLaw, Controller, Machine

__all__ = ["Law", "law_of", "laws_on_axes", "machine_laws"]


def _channel(c: Controller) -> dict:
    return {"pid": c.pid.model_dump() if c.pid else None,
            "tf": c.tf.model_dump() if c.tf else None}


@dataclass(frozen=True)
class Law:
    """One law: on the complex signals of some bearings (``on_axes`` False; indices into the
    machine's ``magnetic_bearings``), or on real axis signals (``on_axes`` True; indices
    ``2 j + a``). Either ``channels`` (each ``{"pid": ..., "tf": ...}``) between
    ``input_matrix`` (channels x inputs) and ``output_matrix`` (outputs x channels), or
    ``state_space`` (``{"A", "B", "C", "D"}``, continuous, inputs to outputs)."""

    name: str
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    channels: tuple[dict, ...] = ()
    input_matrix: tuple[tuple[float, ...], ...] = ()
    output_matrix: tuple[tuple[float, ...], ...] = ()
    state_space: dict | None = None
    on_axes: bool = False

    @property
    def siso(self) -> bool:
        """A bearing's own law: one channel from the bearing to itself, unit matrices (the
        test ``amb_controller.discrete`` makes on the settings to keep its realisation)."""
        return (not self.on_axes and self.inputs == self.outputs and len(self.inputs) == 1
                and self.state_space is None and len(self.channels) == 1
                and self.input_matrix == ((1.0,),) and self.output_matrix == ((1.0,),))

    def output_bearings(self) -> tuple[int, ...]:
        """The bearings whose axes it drives."""
        return tuple(sorted({j // 2 for j in self.outputs})) if self.on_axes else self.outputs

    def settings(self) -> dict:
        """The plain dict ``amb_controller.mimo.law_state_space`` realises (``"on": "axes"``
        for a law on axes)."""
        out = {"name": self.name, "inputs": list(self.inputs), "outputs": list(self.outputs)}
        if self.on_axes:
            out["on"] = "axes"
        if self.state_space is not None:
            out["state_space"] = self.state_space
        else:
            out.update(channels=list(self.channels),
                       input_matrix=[list(r) for r in self.input_matrix],
                       output_matrix=[list(r) for r in self.output_matrix])
        return out


def _own(name: str, index: int, c: Controller, on_axes: bool) -> Law:
    return Law(name, (index,), (index,), channels=(_channel(c),), input_matrix=((1.0,),),
               output_matrix=((1.0,),), on_axes=on_axes)


def _mimo(law: ControlLaw, index: dict[str, int], on_axes: bool) -> Law:
    def signal(axis: str) -> int:
        bearing, a = axis.split(".")
        return 2 * index[bearing] + "xy".index(a) if on_axes else index[bearing]

    inputs, outputs = tuple(map(signal, law.inputs)), tuple(map(signal, law.outputs))
    if law.state_space is not None:
        return Law(law.name, inputs, outputs, state_space=law.state_space.model_dump(),
                   on_axes=on_axes)
    return Law(law.name, inputs, outputs, channels=tuple(_channel(c) for c in law.channels),
               input_matrix=tuple(map(tuple, law.input_matrix)),
               output_matrix=tuple(map(tuple, law.output_matrix)), on_axes=on_axes)


def _twins(controllers: list[ControlLaw], per_axis_amplifiers: set[str] = frozenset()
           ) -> dict[int, int]:
    """x law index -> y law index of every entry of ``controllers`` on x axes only whose
    twin on the y axes of the same bearings, in the same order, has the same numbers, and
    drives no bearing of ``per_axis_amplifiers`` (names: an amplifier that differs in x and
    y makes the law's output differ)."""
    def numbers(law: ControlLaw) -> dict:
        return law.model_dump(exclude={"name", "inputs", "outputs"})

    def bearings(law: ControlLaw, axis: str) -> tuple | None:
        names = law.inputs + law.outputs
        if any(not a.endswith("." + axis) for a in names):
            return None
        return (len(law.inputs), tuple(a.split(".")[0] for a in names))

    ys = {bearings(law, "y"): j for j, law in enumerate(controllers)
          if bearings(law, "y") is not None}
    out = {}
    for i, law in enumerate(controllers):
        key = bearings(law, "x")
        j = ys.get(key) if key is not None else None
        if (j is not None and numbers(controllers[j]) == numbers(law)
                and not {a.split(".")[0] for a in law.outputs} & per_axis_amplifiers):
            out[i] = j
    return out


def _per_axis_amplifiers(machine: Machine) -> set[str]:
    return {b.name for b in machine.magnetic_bearings if not b.amplifier_isotropic}


def _own_on_axes(b) -> bool:
    """The bearing's own law acts on its axis signals: it differs in x and y, or the
    bearing's amplifier does."""
    x, y = b.axis_controllers
    return x != y or not b.amplifier_isotropic


def machine_laws(machine: Machine) -> tuple[Law, ...]:
    """Every law of ``machine``, in this order: the laws on bearings (the bearings' own laws
    in bearing order, then the x law of each twin pair of ``controllers`` in file order),
    then the laws on axes (the bearings' per-axis laws that differ, x then y, in bearing
    order, then the other entries of ``controllers`` in file order)."""
    laws, on_axes = [], []
    for j, b in enumerate(machine.magnetic_bearings):
        axes = b.axis_controllers
        if axes is None:
            continue
        if not _own_on_axes(b):
            laws.append(_own(b.name, j, axes[0], on_axes=False))
        else:
            on_axes += [_own(f"{b.name}.{a}", 2 * j + k, c, on_axes=True)
                        for k, (a, c) in enumerate(zip("xy", axes, strict=True))]
    index = {b.name: j for j, b in enumerate(machine.magnetic_bearings)}
    twins = _twins(machine.controllers, _per_axis_amplifiers(machine))
    paired = set(twins) | set(twins.values())
    laws += [_mimo(machine.controllers[i], index, on_axes=False) for i in sorted(twins)]
    on_axes += [_mimo(c, index, on_axes=True) for i, c in enumerate(machine.controllers)
                if i not in paired]
    return tuple(laws + on_axes)


def laws_on_axes(machine: Machine) -> list[str]:
    """Paths in the machine file of what puts laws on axis signals (they differ in x and
    y, mix them, or drive an amplifier that differs): ``magnetic_bearings[j].controller``
    given per axis, ``magnetic_bearings[j].amplifier``, ``controllers[i]``."""
    twins = _twins(machine.controllers, _per_axis_amplifiers(machine))
    paired = set(twins) | set(twins.values())
    def own(j: int, b) -> str:  # the law differs, or only the amplifier it drives does
        x, y = b.axis_controllers
        return f"magnetic_bearings[{j}].{'controller' if x != y else 'amplifier'}"

    return ([own(j, b) for j, b in enumerate(machine.magnetic_bearings)
             if b.axis_controllers is not None and _own_on_axes(b)]
            + [f"controllers[{i}]" for i in range(len(machine.controllers)) if i not in paired])


def law_of(machine: Machine, bearing: str) -> Law:
    """The first law that drives an axis of ``bearing``."""
    j = [b.name for b in machine.magnetic_bearings].index(bearing)
    return next(law for law in machine_laws(machine) if j in law.output_bearings())
