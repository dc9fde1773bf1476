"""Bump sweeps on the tuning executors: the grid's runs in worker processes or on a Dask
cluster (``sweep --workers N``), the same results as the serial sweep.

:class:`BumpTask` is the executors' task: ``task((a, closed))`` runs the bump of amplitude
``a`` [m] for the design (``closed`` 1) or the passive car (0) on a runner kept per
process, so each worker extracts the FMUs once. :func:`executor_runs` turns an executor
into the ``runs`` argument of :func:`fuzzyride.cosim.scenarios.sweep`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from fuzzyride.cosim.master import DEFAULT_STEP, DEFAULT_STOP_TIME
from fuzzyride.cosim.scenarios import BumpResult, BumpRunner
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.errors import FMUError, StepAccuracyWarning
from fuzzyride.fmus.build import FMUPaths
from fuzzyride.fmus.parameters import PlantParameters
from fuzzyride.synthesis.design import Design

from .executors import Executor, ShipsFMUs

_runners: dict = {}


@dataclass(frozen=True)
class BumpTask(ShipsFMUs):
    """Runs one bump (see the module docstring); picklable, its FMU files shippable."""

    design: Design | None
    fmus: FMUPaths
    plant: PlantParameters = field(default_factory=PlantParameters)
    step: float = DEFAULT_STEP
    stop_time: float = DEFAULT_STOP_TIME
    early_stop: bool = False
    #: the car's: its vehicle (None: the quarter car of ``plant``), rear axle's design and
    #: bump pattern
    vehicle: Vehicle | None = None
    rear_design: Design | None = None
    pattern: str | None = None

    @property
    def files(self) -> dict[str, str]:
        files = super().files
        if self.vehicle is not None and self.vehicle.is_car:
            files["vehicle"] = str(self.fmus.vehicle)
        return files

    def _runner(self, closed: bool) -> BumpRunner:
        key = (self, closed)
        runner = _runners.get(key)
        if runner is None:
            if len(_runners) > 8:  # an earlier sweep's: free its instances
                for old in _runners.values():
                    old.close()
                _runners.clear()
            with warnings.catch_warnings():  # the sweep in the caller has warned
                warnings.simplefilter("ignore", StepAccuracyWarning)
                runner = _runners[key] = BumpRunner(
                    self.design if closed else None, fmus=self.fmus,
                    vehicle=self.vehicle or Vehicle.quarter(self.plant),
                    rear_design=self.rear_design if closed else None, step=self.step,
                    stop_time=self.stop_time, early_stop=self.early_stop)
        return runner

    def __call__(self, x: Sequence[float]) -> BumpResult:
        a, closed = float(x[0]), bool(x[1])
        try:
            return self._runner(closed).run(a, self.pattern)
        except FMUError as exc:
            return BumpResult.failed(a, str(exc))

    def failure(self, x: Sequence[float], message: str) -> BumpResult:
        return BumpResult.failed(float(x[0]), message)


def executor_runs(executor: Executor, design: Design | None, fmus: FMUPaths, *,
                  plant: PlantParameters | None = None, step: float = DEFAULT_STEP,
                  stop_time: float = DEFAULT_STOP_TIME, early_stop: bool = False,
                  vehicle: Vehicle | None = None, rear_design: Design | None = None,
                  pattern: str | None = None,
                  ) -> Callable[[Design | None, list[float], Callable[[], None]],
                                list[BumpResult]]:
    """The ``runs`` of a sweep of ``design`` on ``executor`` (started here, once), on the
    quarter car of ``plant`` or on ``vehicle`` (the car: ``rear_design``, ``pattern``)."""
    if vehicle is not None and not vehicle.is_car:
        plant, vehicle = vehicle.corner, None
    executor.start(BumpTask(design, fmus, plant or PlantParameters(), step, stop_time,
                            early_stop, vehicle, rear_design, pattern))

    def runs(which: Design | None, amplitudes: list[float], tick: Callable[[], None]
             ) -> list[BumpResult]:
        closed = 0.0 if which is None else 1.0
        return executor.map([(a, closed) for a in amplitudes],
                            on_result=lambda _k, _r: tick())

    return runs
