"""The files a tuning run leaves: the best design, its metrics, the history, a plot."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fuzzyride.files import atomic_write
from fuzzyride.plots import plot_convergence

from .driver import TuningResult


@dataclass(frozen=True)
class TuningFiles:
    design: Path
    metrics: Path
    history: Path
    plot: Path


def save_tuning(result: TuningResult, out_dir: str | Path) -> TuningFiles:
    """Write what a run leaves into ``out_dir``: ``best.toml`` (the design with its gains,
    :meth:`Design.save`), ``best.metrics.json`` (its metrics and the run's settings),
    ``history.json`` (per generation) and ``convergence.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    design = result.design.save(out / "best.toml")
    metrics = atomic_write(out / "best.metrics.json",
                           json.dumps(_jsonable(result.metrics()), indent=2) + "\n")
    history = atomic_write(out / "history.json",
                           json.dumps([r.to_dict() for r in result.history], indent=2) + "\n")
    plot = plot_convergence(result.history, out / "convergence.png")
    return TuningFiles(design=design, metrics=metrics, history=history, plot=plot)


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
