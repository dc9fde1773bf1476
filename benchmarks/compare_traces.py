"""Bit-for-bit check of a refactoring: record the traces of 16 runs, or compare two records.

    python benchmarks/compare_traces.py record before.npz     # on the old commit
    python benchmarks/compare_traces.py record after.npz      # on the new one
    python benchmarks/compare_traces.py compare before.npz after.npz

The runs: paper-C2fs, paper-C4fs, tuned-m4 and the passive suspension, at 5 and 11 cm,
at steps 5e-5 and 2.5e-5 s, every recorded signal (the memberships too) and the stop
count. ``compare`` prints how many signals differ in any bit and exits 1 if one does.
"""

from __future__ import annotations

import sys

import numpy as np

DESIGNS = ("paper-C2fs", "paper-C4fs", "tuned-m4", None)
STEPS = (5e-5, 2.5e-5)
AMPLITUDES = (0.05, 0.11)


def record(path: str) -> None:
    from fuzzyride.cosim.scenarios import BumpRunner
    from fuzzyride.synthesis.design import resolve_design

    out = {}
    for name in DESIGNS:
        design = resolve_design(name) if name else None
        for step in STEPS:
            with BumpRunner(design, step=step) as runner:
                for a in AMPLITUDES:
                    trace = runner.trace(a, eta_signals=design.rules if design else 0)
                    key = f"{name or 'passive'}_{step}_{a}"
                    for signal in trace.names:
                        out[f"{key}:{signal}"] = trace[signal]
                    out[f"{key}:contacts"] = np.array([trace.stop_contacts])
    np.savez(path, **out)
    print(f"{len(out)} arrays of {len(DESIGNS) * len(STEPS) * len(AMPLITUDES)} runs -> {path}")


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    if set(a.files) != set(b.files):
        print("different signals:", sorted(set(a.files) ^ set(b.files)))
        return 1
    bad = [k for k in a.files if not np.array_equal(a[k], b[k])]
    runs = {k.split(":")[0] for k in a.files}
    print(f"{len(runs)} runs, {len(a.files)} signals, {len(bad)} differ", bad[:5])
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "record":
        record(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
