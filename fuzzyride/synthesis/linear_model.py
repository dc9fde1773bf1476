"""Linear quarter-car model of SPEC §1 and the local performance outputs of §6.

States z_l = [z1, z2, z3, z4] = [travel, travel rate, wheel displacement, wheel velocity],
inputs r (road displacement, m) and F (actuator force, N, or F_cmd once the inner loop
is in place). The matrices are built from :class:`fuzzyride.fmus.parameters.PlantParameters`,
the same values the plant FMU uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzyride.fmus.parameters import ACC_SCALE, FORCE_SCALE, TRAVEL_SCALE, PlantParameters


@dataclass(frozen=True)
class LinearModel:
    """z_l' = A z_l + B1 r + B2 F;  body acceleration = C_acc z_l + D_acc F.

    Units: A [1/s, 1/s^2 ...], B1 per metre of road, B2 per newton; C_acc, D_acc give m/s^2.
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C_acc: np.ndarray
    D_acc: np.ndarray


def linear_model(p: PlantParameters | None = None) -> LinearModel:
    """Matrices of SPEC §1 for the plant parameters ``p`` (defaults: the paper's)."""
    p = p or PlantParameters()
    M = p.M
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-p.Ka / M, -p.Ca / M, p.Kt / p.Mw, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [p.Ka / p.Mw, p.Ca / p.Mw, -p.Kt / p.Mw, 0.0],
        ]
    )
    B1 = np.array([[0.0], [-p.Kt / p.Mw], [0.0], [p.Kt / p.Mw]])
    B2 = np.array([[0.0], [1.0 / M], [0.0], [-1.0 / p.Mw]])
    C_acc = np.array([[-p.Ka / p.Mb, -p.Ca / p.Mb, 0.0, 0.0]])
    D_acc = np.array([[1.0 / p.Mb]])
    return LinearModel(A=A, B1=B1, B2=B2, C_acc=C_acc, D_acc=D_acc)


@dataclass(frozen=True)
class PerformanceOutputs:
    """Nondimensional outputs of one rule (SPEC §6):

    e1 = lam * body_acc / 10 m/s^2 = C1 z + D1 F,
    e2 = (1 - lam) z1 / 8 cm = C2 z + D2 F,
    eF = F / 13 000 N = DF F.
    """

    C1: np.ndarray
    D1: np.ndarray
    C2: np.ndarray
    D2: np.ndarray
    DF: np.ndarray


def performance_outputs(lam: float, model: LinearModel) -> PerformanceOutputs:
    """Performance output matrices of a rule with weight ``lam`` in [0, 1]."""
    C1 = lam * model.C_acc / ACC_SCALE
    D1 = lam * model.D_acc / ACC_SCALE
    C2 = (1.0 - lam) * np.array([[1.0, 0.0, 0.0, 0.0]]) / TRAVEL_SCALE
    D2 = np.zeros((1, 1))
    DF = np.array([[1.0 / FORCE_SCALE]])
    return PerformanceOutputs(C1=C1, D1=D1, C2=C2, D2=D2, DF=DF)
