"""Figures: time traces of a bump (the paper's Figs. 6-11) and X(a) curves (Fig. 12)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from fuzzyride.cosim.master import Trace  # noqa: E402
from fuzzyride.cosim.scenarios import SweepResult  # noqa: E402
from fuzzyride.fmus.membership import memberships  # noqa: E402


def plot_bump(
    closed: Trace | None,
    open_loop: Trace | None,
    path: str | Path,
    title: str = "",
    z1_max: float | None = None,
) -> Path:
    """Body acceleration, suspension travel and actuator force against time; solid the
    closed loop, dashed the open loop (passive suspension)."""
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.0), sharex=True)
    rows = (("body_acc", "body acceleration [m/s²]", 1.0),
            ("z1", "suspension travel z1 [cm]", 100.0),
            ("F", "actuator force F [N]", 1.0))
    for ax, (name, label, scale) in zip(axes, rows, strict=True):
        if open_loop is not None:
            ax.plot(open_loop["time"], scale * open_loop[name], "--", color="0.45",
                    label="open loop (passive)")
        if closed is not None:
            ax.plot(closed["time"], scale * closed[name], "-", color="C0", label="closed loop")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if name == "z1" and z1_max is not None:
            for s in (1, -1):
                ax.axhline(s * 100 * z1_max, color="C3", lw=0.8, ls=":")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_sweeps(sweeps: Sequence[SweepResult], path: str | Path, title: str = "") -> Path:
    """Acceleration amplification X(a) against bump amplitude for one or more sweeps."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    styles = ["-", "--", ":", "-."]
    for i, s in enumerate(sweeps):
        ax.plot(100 * s.amplitudes, s.X, styles[i % 4], label=f"{s.design} "
                f"(X(0,5) = {s.X_0_5:.3f}, a* = {100 * s.a_star:.2f} cm)")
        if s.a_star_found:
            ax.axvline(100 * s.a_star, color=f"C{i}", lw=0.6, ls=":")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.set_xlabel("bump amplitude a [cm]")
    ax.set_ylabel("X(a) = closed / open-loop peak |ẍ_b|")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_memberships(designs, path: str | Path, z1_max: float) -> Path:
    """The paper's Fig. 5: membership functions of each design against h [cm]."""
    import numpy as np

    fig, axes = plt.subplots(len(designs), 1, figsize=(7.5, 2.4 * len(designs)), sharex=True,
                             squeeze=False)
    h = np.linspace(0.0, z1_max, 801)
    for ax, d in zip(axes[:, 0], designs, strict=True):
        mu = np.array([memberships(x, d.c, d.d) for x in h])
        for i in range(mu.shape[1]):
            ax.plot(100 * h, mu[:, i], label=f"μ{i + 1}")
        for x in (*d.c, *d.d):
            ax.axvline(100 * x, color="0.7", lw=0.6, ls=":")
        ax.set_ylabel(d.name)
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=7, loc="center right")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("suspension travel amplitude h = |z1| [cm]")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
