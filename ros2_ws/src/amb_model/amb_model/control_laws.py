"""Which law drives which bearings: the one description the closed loop, the sampled loop
and the controller node all consume (filled once from the machine file).

A law maps the sensor voltages of its input bearings [V] to the amplifier commands of its
output bearings [V]. Every law here acts alike on x and y, so it is one law on the complex
signals ``q = x + j y`` of those bearings:

- a bearing's own ``controller``: one SISO channel from that bearing to itself;
- an entry of ``controllers`` with its twin on the other axis (the machine file gives both,
  with the same numbers): the input matrix, the SISO channels and the output matrix, or a
  continuous state space.

Plain data only (lists of floats, dicts of PID/TF settings): the controller core realises
it without reading the machine file (``amb_controller.mimo.law_state_space``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .machine import ControlLaw, Controller, Machine

__all__ = ["Law", "law_of", "machine_laws"]


def _channel(c: Controller) -> dict:
    return {"pid": c.pid.model_dump() if c.pid else None,
            "tf": c.tf.model_dump() if c.tf else None}


@dataclass(frozen=True)
class Law:
    """One law on the complex signals of some bearings (indices into the machine's
    ``magnetic_bearings``). Either ``channels`` (each ``{"pid": ..., "tf": ...}``) between
    ``input_matrix`` (channels x inputs) and ``output_matrix`` (outputs x channels), or
    ``state_space`` (``{"A", "B", "C", "D"}``, continuous, inputs to outputs)."""

    name: str
    inputs: tuple[int, ...]
    outputs: tuple[int, ...]
    channels: tuple[dict, ...] = ()
    input_matrix: tuple[tuple[float, ...], ...] = ()
    output_matrix: tuple[tuple[float, ...], ...] = ()
    state_space: dict | None = None

    @property
    def siso(self) -> bool:
        """A bearing's own law: one channel from the bearing to itself, unit matrices (the
        test ``amb_controller.discrete`` makes on the settings to keep its realisation)."""
        return (self.inputs == self.outputs and len(self.inputs) == 1
                and self.state_space is None and len(self.channels) == 1
                and self.input_matrix == ((1.0,),) and self.output_matrix == ((1.0,),))

    def settings(self) -> dict:
        """The plain dict ``amb_controller.mimo.law_state_space`` realises."""
        out = {"name": self.name, "inputs": list(self.inputs), "outputs": list(self.outputs)}
        if self.state_space is not None:
            out["state_space"] = self.state_space
        else:
            out.update(channels=list(self.channels),
                       input_matrix=[list(r) for r in self.input_matrix],
                       output_matrix=[list(r) for r in self.output_matrix])
        return out


def _mimo(law: ControlLaw, index: dict[str, int]) -> Law:
    inputs = tuple(index[a.split(".")[0]] for a in law.inputs)
    outputs = tuple(index[a.split(".")[0]] for a in law.outputs)
    if law.state_space is not None:
        return Law(law.name, inputs, outputs, state_space=law.state_space.model_dump())
    return Law(law.name, inputs, outputs, channels=tuple(_channel(c) for c in law.channels),
               input_matrix=tuple(map(tuple, law.input_matrix)),
               output_matrix=tuple(map(tuple, law.output_matrix)))


def machine_laws(machine: Machine) -> tuple[Law, ...]:
    """Every law of ``machine``, in this order: the bearings' own laws (bearing order), then
    the x-axis law of each twin pair of ``controllers`` (file order; its y twin has the same
    numbers, which the machine's validation checks)."""
    laws = [Law(b.name, (j,), (j,), channels=(_channel(b.controller),),
                input_matrix=((1.0,),), output_matrix=((1.0,),))
            for j, b in enumerate(machine.magnetic_bearings) if b.controller is not None]
    index = {b.name: j for j, b in enumerate(machine.magnetic_bearings)}
    laws += [_mimo(c, index) for c in machine.controllers if c.inputs[0].endswith(".x")]
    return tuple(laws)


def law_of(machine: Machine, bearing: str) -> Law:
    """The law that drives ``bearing``."""
    j = [b.name for b in machine.magnetic_bearings].index(bearing)
    return next(law for law in machine_laws(machine) if j in law.outputs)
