"""pymoo sampling of the GA's first generation with given individuals in front (a module
of its own so that checkpoints, which pickle the algorithm, find the class by name)."""

from __future__ import annotations

import numpy as np
from pymoo.operators.sampling.rnd import FloatRandomSampling


class SeededSampling(FloatRandomSampling):
    """Random individuals, the first ``len(seeds)`` replaced by ``seeds`` (rows of x)."""

    def __init__(self, seeds):
        super().__init__()
        self.seeds = np.asarray(seeds, dtype=float).reshape(len(seeds), -1)

    def _do(self, problem, n_samples, *args, random_state=None, **kwargs):
        X = super()._do(problem, n_samples, *args, random_state=random_state, **kwargs)
        k = min(len(self.seeds), n_samples)
        X[:k] = self.seeds[:k]
        return X
