"""How a plant FMU and its k controller instances connect, once: the quarter car (k = 1)
and the full car (k = 4, one per corner), and the fast calls of a stepping loop made from
that (both of the master's loops use them: master.py, stepping.py)."""

from __future__ import annotations

from collections.abc import Sequence
from ctypes import byref, c_double
from dataclasses import dataclass, replace
from functools import partial
from typing import NamedTuple

from fuzzyride.fmus import interface
from fuzzyride.fmus.vehicle import CORNERS

#: Plant outputs recorded at every communication point (the first five feed the controller).
PLANT_SIGNALS = tuple(s.name for s in interface.PLANT_OUTPUTS)
CONTROLLER_INPUTS = interface.STATE_SIGNALS


@dataclass(frozen=True)
class Wiring:
    """How a plant FMU and its k controller instances connect (one loop steps any k).

    Controller i takes the plant outputs ``state[i]`` (its corner's z1..z4, F, in the
    controller's CONTROLLER_INPUTS order) and drives the plant input ``valve[i]``; its
    recorded outputs carry the suffix ``suffix[i]``. ``outputs``: every plant output a run
    records, each corner's state first and in corner order (the controllers read their
    inputs straight from that buffer). ``road``: the plant's road inputs a road drives,
    in the order of the columns of its ``at(t)`` (one on the quarter car, the four
    corners on the car)."""

    plant_model: str
    state: tuple[tuple[str, ...], ...]
    valve: tuple[str, ...]
    suffix: tuple[str, ...]
    outputs: tuple[str, ...]
    road: tuple[str, ...] = ("road_in",)

    def __post_init__(self):
        flat = tuple(name for corner in self.state for name in corner)
        if self.outputs[: len(flat)] != flat or not (
                len(self.state) == len(self.valve) == len(self.suffix)):
            raise ValueError(f"{self.plant_model}: each corner's state must lead the "
                             "recorded outputs, in corner order, one valve and suffix each")

    @property
    def controllers(self) -> int:
        return len(self.valve)

    def reading(self, sources: Sequence[int]) -> Wiring:
        """This wiring with controller i's input z3 on the plant output
        ``interface.Z3_SOURCES[sources[i]]`` of its corner (0: the wheel's displacement
        z3, as here; 1: the tire deflection z3 - r), each corner's state still leading the
        recorded outputs. ValueError for a source that is not one."""
        if len(sources) != self.controllers:
            raise ValueError(f"{len(sources)} z3 sources for {self.controllers} controllers")
        state = tuple((c[0], c[1], interface.z3_signal(s, sfx), *c[3:])
                      for c, s, sfx in zip(self.state, sources, self.suffix, strict=True))
        if state == self.state:
            return self
        flat = [name for corner in state for name in corner]
        return replace(self, state=state,
                       outputs=(*flat, *(n for n in self.outputs if n not in flat)))

    def controller_columns(self, names) -> list[str]:
        """The recorded names of the controllers' outputs ``names``, controller by
        controller (``u_fl``, ... on the car; unchanged on the quarter car)."""
        return [f"{n}{sfx}" for sfx in self.suffix for n in names]


#: The quarter car: one controller, the plant's first five outputs, its input u.
QUARTER_CAR = Wiring(interface.PLANT_MODEL, (CONTROLLER_INPUTS,), ("u",), ("",),
                     PLANT_SIGNALS)


def _vehicle_wiring() -> Wiring:
    """The full car: corner k's controller takes z1_k..F_k and drives u_k
    (interface.corner_connections); every vehicle plant output is recorded."""
    links = [interface.corner_connections(k) for k in CORNERS]
    state = tuple(tuple(c[1] for c in link[:-1]) for link in links)
    flat = [name for corner in state for name in corner]
    rest = [s.name for s in interface.VEHICLE_OUTPUTS if s.name not in flat]
    return Wiring(interface.VEHICLE_PLANT_MODEL, state, tuple(link[-1][3] for link in links),
                  tuple(f"_{k}" for k in CORNERS), (*flat, *rest),
                  tuple(interface.corner_signal("road_in", k) for k in CORNERS))


#: The full car: four controllers (fl, fr, rl, rr), one per corner.
VEHICLE = _vehicle_wiring()


class ControllerCalls(NamedTuple):
    """The fast calls of a run's controller instances (see :func:`controller_calls`)."""

    #: per controller: (instance, set, get, array, first column, end column); ``set()``
    #: takes its inputs straight from the plant's output buffer, at its corner's offset
    reads: list
    #: per controller: (instance, doStep)
    steps: list
    #: (index, controller's outputs) of each u the loop copies into ``u_in`` (the car)
    gather: list
    #: the buffer the plant's valve inputs are set from: the one controller's own outputs
    #: (u first) on the quarter car, a buffer of each controller's u on the car
    u_in: object
    #: each controller's output buffer (ctypes doubles), in order
    values: list


def controller_calls(ctrls, c_names, wiring: Wiring, p_val, h, clock) -> ControllerCalls:
    """The fast calls of each controller instance of a stepping loop reading ``c_names``,
    connected to the plant's output buffer ``p_val`` as ``wiring`` says."""
    names = list(wiring.outputs)
    reads, steps, values = [], [], []
    col = 1 + len(names)
    for i, ctrl in enumerate(ctrls):
        get, set_, step, val, arr = ctrl.fast_calls(c_names, CONTROLLER_INPUTS, h, clock)
        first = names.index(wiring.state[i][0])
        src = p_val if first == 0 else byref(p_val, 8 * first)
        reads.append((ctrl, partial(set_, src), get, arr, col, col + len(c_names)))
        steps.append((ctrl, step))
        values.append(val)
        col += len(c_names)
    if len(values) == 1:
        return ControllerCalls(reads, steps, [], values[0], values)
    return ControllerCalls(reads, steps, list(enumerate(values)),
                           (c_double * max(1, len(values)))(), values)
