"""The one runner of bump runs: a design (or the passive suspension) on a vehicle, the
quarter car or the full car (fuzzyride/cosim/vehicles.py), reusing its FMU instances
across runs."""

from __future__ import annotations

from fuzzyride.fmus.build import FMUPaths, ensure_fmus
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.design import Design

from .bumps import (
    BUMP_END,
    BUMP_START,
    COARSE_FCMD_JUMP,
    BumpResult,
    as_design,
    bump_metrics,
    check_amplitude,
    check_bump_horizon,
    check_step,
)
from .master import DEFAULT_STEP, DEFAULT_STOP_TIME, ClosedLoop, EarlyStop, Trace
from .stepping import step_control


class BumpRunner:
    """Runs bumps for one controller (``design``) or for the passive suspension
    (``design`` None), reusing one pair of FMU instances across runs."""

    def __init__(
        self,
        design: Design | None = None,
        *,
        fmus: FMUPaths | None = None,
        plant: PlantParameters | None = None,
        step: float = DEFAULT_STEP,
        stop_time: float = DEFAULT_STOP_TIME,
        start_at_bump: bool = True,
        early_stop: bool = False,
    ):
        design = as_design(design)
        check_bump_horizon(stop_time)
        check_step(step, design.inner.lam_t if design is not None else None)
        self.design = design
        self.start_at_bump = start_at_bump
        self.early_stop = EarlyStop(after=BUMP_END) if early_stop else None
        self.fmus = fmus or ensure_fmus()
        self.plant = plant or PlantParameters()
        self.step = step
        self.step_controlled = step_control(step) is not None
        self.stop_time = stop_time
        self.controller_values = design.controller_start_values() if design else None
        self.loop = ClosedLoop(self.fmus.plant, self.fmus.controller if design else None)
        defaults = PlantParameters()
        self.plant_values = {k: v for k, v in self.plant.as_dict().items()
                             if v != getattr(defaults, k)}
        self.plant_values["passive"] = design is None

    def trace(self, amplitude: float, eta_signals: int = 0, start_time: float = 0.0,
              record_controller: bool = True) -> Trace:
        """Co-simulate one bump of ``amplitude`` [m] from ``start_time`` [s]; the full trace
        (of the controller only u unless ``record_controller``)."""
        values = dict(self.plant_values, bump_amplitude=check_amplitude(amplitude))
        return self.loop.run(values, self.controller_values, stop_time=self.stop_time,
                             step=self.step, eta_signals=eta_signals, start_time=start_time,
                             early_stop=self.early_stop, record_controller=record_controller)

    def run(self, amplitude: float) -> BumpResult:
        """Peaks of one bump. With ``start_at_bump`` (default) the stepping starts when the
        bump does: before it the road is flat, the initial state is zero and the controller
        commands nothing, so plant and controller are exactly at rest and the peaks are
        those of the full horizon (tests/cosim/test_closed_loop.py)."""
        start = BUMP_START if self.start_at_bump and self.stop_time > BUMP_START else 0.0
        return bump_metrics(self.trace(amplitude, start_time=start,
                                       record_controller=("F_cmd",)),
                            amplitude, self.plant.z1_max)

    def coarse(self, result: BumpResult) -> bool:
        """Whether ``result`` (a run of this runner) is not step-converged: its force
        command moved by more than COARSE_FCMD_JUMP * F1 in one step."""
        return (self.design is not None and not self.step_controlled
                and result.max_fcmd_step > COARSE_FCMD_JUMP * self.design.inner.F1)

    def close(self) -> None:
        self.loop.close()

    def __enter__(self) -> BumpRunner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
