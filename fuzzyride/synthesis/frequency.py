"""Frequency view of the linear loops: body-acceleration and tire-load transmissibility
from road displacement, of the passive car and of each rule's closed loop.

The synthesis model (SPEC §1, fuzzyride.synthesis.linear_model) with the force F = K_i z
of rule i (the inner loop taken as ideal, as in the synthesis; the passive car: F = 0).
Transfer functions from road displacement r [m] at s = j 2 pi f:

* body acceleration x_b'' / r [(m/s^2)/m] = (C_acc + D_acc K) (sI - A - B2 K)^-1 B1;
* dynamic tire load / r [N/m] = Kt (1 - e3 (sI - A - B2 K)^-1 B1), e3 picking z3 = x_w.

At low frequency the body follows the road (|x_b''/r| -> (2 pi f)^2), the tire load
vanishes; above wheel hop (~10 Hz) the tire load tends to Kt r.

The gains of a road-velocity design (synthesis/disturbance.py) feed back the tire
deflection x_w - r as z3: F = K z - K3 r in the paper's states, so B1 gains -B2 K3
(``z3="tire_deflection"``; design_transmissibilities reads it from the design).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzyride.fmus.parameters import PlantParameters

from .linear_model import linear_model


@dataclass(frozen=True)
class Transmissibility:
    """|H| of one loop at ``freq`` [Hz]: body acceleration [(m/s^2)/m], tire load [N/m]."""

    label: str
    freq: np.ndarray
    body_acc: np.ndarray
    tire_load: np.ndarray


@dataclass(frozen=True)
class RoadResponse:
    """The complex responses of one loop to the road displacement r at ``freq`` [Hz], per
    metre of r: the states ``x`` (shape (n, 4): z1, z2, x_w, x_w'), the force ``force``
    [N/m] and the body acceleration ``acc`` [(m/s^2)/m]."""

    freq: np.ndarray
    x: np.ndarray
    force: np.ndarray
    acc: np.ndarray


def road_response(gain=None, freq: np.ndarray | None = None,
                  plant: PlantParameters | None = None, z3: str = "x_w") -> RoadResponse:
    """The loop F = K z of ``gain`` (4 values [N/m, N s/m, N/m, N s/m]; None: the passive
    car) at ``freq`` [Hz] (default 0.1-100 Hz), its z3 the wheel's displacement ("x_w") or
    the tire deflection ("tire_deflection": F = K z - K3 r in the paper's states)."""
    m = linear_model(plant or PlantParameters())
    freq = np.logspace(-1, 2, 600) if freq is None else np.asarray(freq, dtype=float)
    k = np.zeros((1, 4)) if gain is None else np.asarray(gain, dtype=float).reshape(1, 4)
    k_r = -k[0, 2] if z3 == "tire_deflection" else 0.0  # F = K z + k_r r
    a = m.A + m.B2 @ k
    b = m.B1[:, 0] + m.B2[:, 0] * k_r
    eye = np.eye(4)
    x = np.array([np.linalg.solve(2j * np.pi * f * eye - a, b) for f in freq])
    force = x @ k[0] + k_r
    return RoadResponse(freq, x, force, x @ m.C_acc[0] + m.D_acc[0, 0] * force)


def transmissibility(gain=None, freq: np.ndarray | None = None,
                     plant: PlantParameters | None = None, label: str = "passive",
                     z3: str = "x_w") -> Transmissibility:
    """The magnitudes of the module docstring for the gain K = ``gain`` (4 values [N/m,
    N s/m, N/m, N s/m]; None: the passive car) at ``freq`` [Hz] (default 0.1-100 Hz), its
    z3 the wheel's displacement ("x_w") or the tire deflection ("tire_deflection")."""
    plant = plant or PlantParameters()
    r = road_response(gain, freq, plant, z3)
    tire = plant.Kt * (1.0 - r.x[:, 2])
    return Transmissibility(label, r.freq, np.abs(r.acc), np.abs(tire))


def design_transmissibilities(design, freq: np.ndarray | None = None,
                              plant: PlantParameters | None = None,
                              ) -> list[Transmissibility]:
    """The passive car's and each rule's closed loop of a design with gains (rule i
    labelled with its lambda when known)."""
    out = [transmissibility(None, freq, plant)]
    for i, row in enumerate(design.gains or (), start=1):
        lam = f", λ = {design.lam[i - 1]:g}" if design.lam else ""
        out.append(transmissibility(row, freq, plant, label=f"rule {i}{lam}",
                                    z3=design.controller_z3))
    return out
