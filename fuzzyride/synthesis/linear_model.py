"""Linear quarter-car model of SPEC §1 and the local performance outputs of §6, in the two
sets of states the synthesis knows (SPEC §13; the formulations: synthesis/disturbance.py).

The paper's (:func:`linear_model`): states z_l = [z1, z2, z3, z4] = [travel, travel rate,
wheel displacement, wheel velocity], inputs r (road displacement, m) and F (actuator force,
N, or F_cmd once the inner loop is in place). The road-velocity states
(:func:`road_velocity_model`): z3 replaced by the tire deflection z3 - r = x_w - r, the
disturbance the road velocity w = r' [m/s]; A and B2 are the same matrices (Kt/Mw (z3 - r)
is what the paper's A z + B1 r adds up to), B1 = [0, 0, -1, 0]^T, and the dynamic tire
load Kt (r - x_w) = -Kt (z3 - r) is a state output (``C_tire``), which it is not in the
paper's states (it has a feedthrough from r there). The matrices are built from
:class:`fuzzyride.fmus.parameters.PlantParameters`, the same values the plant FMU uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzyride.fmus.parameters import ACC_SCALE, FORCE_SCALE, TRAVEL_SCALE, PlantParameters


@dataclass(frozen=True)
class LinearModel:
    """z_l' = A z_l + B1 r + B2 F;  body acceleration = C_acc z_l + D_acc F.

    Units: A [1/s, 1/s^2 ...], B1 per metre of road (per m/s of road velocity in the
    road-velocity states), B2 per newton; C_acc, D_acc give m/s^2. ``C_tire``: the row
    giving Kt (z3 - r) / static tire load [1] (minus the dynamic tire load ratio) in the
    road-velocity states, None in the paper's (there the tire load is not a state output).
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C_acc: np.ndarray
    D_acc: np.ndarray
    C_tire: np.ndarray | None = None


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


def road_velocity_model(p: PlantParameters | None = None) -> LinearModel:
    """The road-velocity states of SPEC §13, [z1, z2, z3 - r, z4], disturbance w = r' [m/s]:
    A, B2, C_acc, D_acc those of :func:`linear_model`, B1 = [0, 0, -1, 0]^T (unscaled: the
    named road's intensity is applied by the formulation), C_tire = [0, 0, Kt, 0] / ((Mb +
    Mw) g) [1/m]."""
    p = p or PlantParameters()
    paper = linear_model(p)
    C_tire = np.array([[0.0, 0.0, p.Kt / p.static_tire_load, 0.0]])
    return LinearModel(A=paper.A, B1=np.array([[0.0], [0.0], [-1.0], [0.0]]), B2=paper.B2,
                       C_acc=paper.C_acc, D_acc=paper.D_acc, C_tire=C_tire)


@dataclass(frozen=True)
class PerformanceOutputs:
    """Nondimensional outputs of one rule (SPEC §6):

    e1 = lam * body_acc / 10 m/s^2 = C1 z + D1 F,
    e2 = (1 - lam) z1 / 8 cm = C2 z + D2 F,
    eF = F / 13 000 N = DF F,
    e3 = mu Kt (z3 - r) / static tire load = C3 z + D3 F (the road-holding channel, SPEC
    §13; only in the road-velocity states: C3 and D3 are None in the paper's).
    """

    C1: np.ndarray
    D1: np.ndarray
    C2: np.ndarray
    D2: np.ndarray
    DF: np.ndarray
    C3: np.ndarray | None = None
    D3: np.ndarray | None = None


def performance_outputs(lam: float, model: LinearModel, mu: float = 0.0) -> PerformanceOutputs:
    """Performance output matrices of a rule with weight ``lam`` in [0, 1] and, for a model
    with the tire channel, road-holding weight ``mu`` >= 0 [1] (ValueError for mu != 0 on
    the paper's states, where the channel does not exist)."""
    C1 = lam * model.C_acc / ACC_SCALE
    D1 = lam * model.D_acc / ACC_SCALE
    C2 = (1.0 - lam) * np.array([[1.0, 0.0, 0.0, 0.0]]) / TRAVEL_SCALE
    D2 = np.zeros((1, 1))
    DF = np.array([[1.0 / FORCE_SCALE]])
    if model.C_tire is None:
        if mu != 0.0:
            raise ValueError(f"mu = {mu!r}: the road-holding channel needs the road-velocity "
                             "states (disturbance = 'road-velocity')")
        return PerformanceOutputs(C1=C1, D1=D1, C2=C2, D2=D2, DF=DF)
    return PerformanceOutputs(C1=C1, D1=D1, C2=C2, D2=D2, DF=DF, C3=mu * model.C_tire,
                              D3=np.zeros((1, 1)))
