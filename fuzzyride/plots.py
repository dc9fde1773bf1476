"""Figures: time traces of a bump (the paper's Figs. 6-11), X(a) curves (Fig. 12),
memberships (Fig. 5) and GA convergence.

Figures are matplotlib ``Figure`` objects saved to files, never pyplot's: importing this
module leaves the matplotlib backend (and any open pyplot figures) of the caller alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

from fuzzyride.cosim.master import Trace
from fuzzyride.cosim.scenarios import SweepResult
from fuzzyride.fmus.membership import memberships
from fuzzyride.fmus.parameters import PLANT_UNITS


def _save(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Lay the figure out and write it (PNG by the file's suffix)."""
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path


def plot_bump(
    closed: Trace | None,
    open_loop: Trace | None,
    path: str | Path,
    title: str = "",
    z1_max: float | None = None,
) -> Path:
    """Body acceleration, suspension travel and actuator force against time; solid the
    closed loop, dashed the open loop (passive suspension)."""
    fig = Figure(figsize=(7.5, 8.0))
    axes = fig.subplots(3, 1, sharex=True)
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
    return _save(fig, path)


def plot_sweeps(sweeps: Sequence[SweepResult], path: str | Path, title: str = "") -> Path:
    """Acceleration amplification X(a) against bump amplitude for one or more sweeps."""
    fig = Figure(figsize=(7.5, 4.5))
    ax = fig.subplots()
    styles = ["-", "--", ":", "-."]
    for i, s in enumerate(sweeps):
        car = f", {s.pattern} bump, worst corner" if s.X_corners else ""
        ax.plot(100 * s.amplitudes, s.X, styles[i % 4], label=f"{s.design}{car} "
                f"(X(0,5) = {s.X_0_5:.3f}, max X 5-9 cm = {s.X_max_mid:.2f}, "
                f"a* = {100 * s.a_star:.2f} cm)")
        if s.a_star_found:
            ax.axvline(100 * s.a_star, color=f"C{i}", lw=0.6, ls=":")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.axvspan(5.0, 9.0, color="0.9", zorder=0, label="5-9 cm (X_max_mid)")
    ax.set_xlabel("bump amplitude a [cm]")
    ax.set_ylabel("X(a) = closed / open-loop peak |ẍ_b|")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_memberships(designs, path: str | Path, z1_max: float) -> Path:
    """The paper's Fig. 5: membership functions of each design against h [cm]."""
    import numpy as np

    fig = Figure(figsize=(7.5, 2.4 * len(designs)))
    axes = fig.subplots(len(designs), 1, sharex=True, squeeze=False)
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
    return _save(fig, path)


def plot_convergence(history: Sequence, path: str | Path,
                     title: str = "") -> Path:
    """Best-so-far and per-generation costs (J1 + J2 + J3 = 1/J, log scale) per generation.
    ``history``: records with generation, best_cost, best_J, generation_best_cost and
    generation_median_cost (tuning's GenerationRecord)."""
    gens = [r.generation for r in history]
    fig = Figure(figsize=(7.0, 4.2))
    ax = fig.subplots()
    ax.semilogy(gens, [r.best_cost for r in history], "-o", label="best so far")
    ax.semilogy(gens, [r.generation_best_cost for r in history], "s", ms=4, alpha=0.7,
                label="best of generation")
    ax.semilogy(gens, [r.generation_median_cost for r in history], ":", color="0.4",
                label="median of generation")
    ax.set_xlabel("generation")
    ax.set_ylabel("J1 + J2 + J3 = 1/J")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if history:
        ax.set_title(title or f"GA convergence, best J = {history[-1].best_J:.4g}")
    return _save(fig, path)


def plot_ride(ride, path: str | Path, passive=None, title: str = "") -> Path:
    """A ride (cosim.ride.RideMetrics): the road, body acceleration and tire load ratio
    against time (the measured part, 1 kHz block means), and the body acceleration's PSD
    (Welch, log-log) with the passive car's when given."""
    fig = Figure(figsize=(7.5, 9.0))
    axes = fig.subplots(4, 1)
    series = ride.series or {}
    static = ride.static_tire_load
    rows = (("road", "road [cm]", 100.0), ("body_acc", "body acceleration [m/s²]", 1.0),
            ("tire_force", "tire load ratio [-]", 1.0 / static))
    for ax, (name, label, scale) in zip(axes[:3], rows, strict=True):
        if passive is not None and passive.series and name != "road":
            ax.plot(passive.series["time"], scale * passive.series[name], color="0.6",
                    lw=0.6, label="passive")
        if series:
            ax.plot(series["time"], scale * series[name], color="C0", lw=0.6,
                    label=ride.design)
        ax.set_ylabel(label)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    axes[2].axhline(-1.0, color="C3", lw=0.8, ls=":", label="wheel leaves the ground")
    axes[2].legend(loc="upper right", fontsize=7)
    _psd_axes(axes[3], [r for r in (passive, ride) if r is not None], "body_acc_psd",
              "body acceleration PSD [(m/s²)²/Hz]")
    if title:
        axes[0].set_title(title)
    return _save(fig, path)


def _colors(rides) -> list[str]:
    """Grey for the passive car, C0, C1, ... for the designs in order."""
    out, k = [], 0
    for r in rides:
        if r.design == "passive":
            out.append("0.45")
        else:
            out.append(f"C{k}")
            k += 1
    return out


def _psd_axes(ax, rides, attr: str, label: str) -> None:
    top = 0.0
    for r, color in zip(rides, _colors(rides), strict=True):
        spec = getattr(r, attr)
        if spec is None:
            continue
        keep = spec.freq > 0
        ax.loglog(spec.freq[keep], spec.psd[keep], lw=0.9, label=r.design, color=color,
                  ls="--" if r.design == "passive" else "-")
        top = max(top, float(spec.psd[keep].max(initial=0.0)))
    if top > 0:  # six decades: beyond the road's band the spectra drop by many more
        ax.set_ylim(top * 1e-6, top * 3.0)
    ax.set_xlim(0.25, 100.0)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(label)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def plot_compare(rides, path: str | Path, title: str = "") -> Path:
    """Several designs on one road: body-acceleration and tire-load PSDs overlaid, and bars
    of a_w and of the RMS tire load ratio."""
    import numpy as np

    fig = Figure(figsize=(9.0, 7.5))
    axes = fig.subplots(2, 2)
    _psd_axes(axes[0, 0], rides, "body_acc_psd", "body acceleration PSD [(m/s²)²/Hz]")
    _psd_axes(axes[0, 1], rides, "tire_force_psd", "dynamic tire load PSD [N²/Hz]")
    names = [r.design for r in rides]
    x = np.arange(len(rides))
    for ax, key, label in ((axes[1, 0], "aw_body_acc", "a_w (ISO 2631-1 Wk) [m/s²]"),
                           (axes[1, 1], "rms_tire_load_ratio", "RMS dynamic / static tire load")):
        ax.bar(x, [getattr(r, key) for r in rides], color=_colors(rides))
        ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_transmissibility(curves, path: str | Path, title: str = "") -> Path:
    """Bode magnitudes (synthesis.frequency.Transmissibility): body acceleration and tire
    load per metre of road against frequency [Hz], one line per loop."""
    fig = Figure(figsize=(7.5, 7.0))
    axes = fig.subplots(2, 1, sharex=True)
    for i, c in enumerate(curves):
        style = {"color": "0.45", "ls": "--"} if c.label == "passive" else {"color": f"C{i}"}
        axes[0].loglog(c.freq, c.body_acc, label=c.label, **style)
        axes[1].loglog(c.freq, c.tire_load, label=c.label, **style)
    axes[0].set_ylabel("|body acc. / road| [(m/s²)/m]")
    axes[1].set_ylabel("|dynamic tire load / road| [N/m]")
    axes[1].set_xlabel("frequency [Hz]")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    if title:
        axes[0].set_title(title)
    return _save(fig, path)


def plot_robust(study: dict, path: str | Path, title: str = "") -> Path:
    """A robustness study (tuning.robust): each summary metric against each varied plant
    parameter (scatter, one row per metric), and its distribution (histogram)."""
    import numpy as np

    samples = [s for s in study["samples"] if not s.get("error")]
    names = list(study["settings"]["vary"])
    metrics = [(k, label) for k, label in (("X_0_5", "X(0,5)"),
                                           ("X_max_mid", "max X, 5 cm..passive a*"),
                                           ("a_star", "a* [cm]"),
                                           ("ride_aw_body_acc", "a_w [m/s²]"),
                                           ("ride_rms_tire_load_ratio", "RMS tire load ratio"))
               if any(s.get(k) is not None for s in samples)]
    fig = Figure(figsize=(3.2 * (len(names) + 1), 2.4 * len(metrics)))
    axes = fig.subplots(len(metrics), len(names) + 1, squeeze=False)
    for r, (key, label) in enumerate(metrics):
        scale = 100.0 if key == "a_star" else 1.0
        y = np.array([scale * s[key] if s.get(key) is not None else np.nan for s in samples])
        for c, name in enumerate(names):
            x = np.array([s["plant"][name] for s in samples])
            hit = np.array([s.get("stop_contacts_11cm", 0) > 0 for s in samples])
            ax = axes[r, c]
            ax.scatter(x[~hit], y[~hit], s=12, color="C0", label="no stop at 11 cm")
            ax.scatter(x[hit], y[hit], s=16, color="C3", marker="x", label="stop at 11 cm")
            ax.set_xlabel(f"{name} [{PLANT_UNITS.get(name, '')}]")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        ax = axes[r, -1]
        ax.hist(y[np.isfinite(y)], bins=min(20, max(3, len(samples) // 2)), color="C0")
        ax.set_xlabel(label)
        ax.set_ylabel("variants")
    axes[0, 0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return _save(fig, path, dpi=110)


def plot_front(names: Sequence[str], front, others=(), references=(), path: str | Path = "",
               title: str = "") -> Path:
    """A Pareto front: each pair of objectives (``names``) in a panel; ``front`` rows of
    objective values, ``others`` the rest of the
    feasible evaluations (grey), ``references`` (label, row) pairs (stars). Members are
    labelled with their index when there are 30 or fewer."""
    return plot_fronts(names, [("front", front)], others, references, path,
                       title or f"Pareto front ({len(front)} designs)")


def plot_fronts(names: Sequence[str], fronts, others=(), references=(),
                path: str | Path = "", title: str = "") -> Path:
    """Pareto fronts side by side: each pair of objectives (``names``) in a panel;
    ``fronts`` (label, rows of objective values) pairs, one colour each; ``others`` the
    rest of the feasible evaluations (grey), ``references`` (label, row) pairs (stars).
    A lone front's members are labelled with their index when there are 30 or fewer."""
    import itertools

    pairs = list(itertools.combinations(range(len(names)), 2))
    cols = min(3, len(pairs))
    rows = -(-len(pairs) // cols)
    fig = Figure(figsize=(4.6 * cols, 4.0 * rows))
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (i, j) in zip(axes, pairs, strict=False):
        if len(others):
            ax.plot([r[i] for r in others], [r[j] for r in others], ".", color="0.75",
                    ms=3, label="feasible, dominated")
        for n, (label, front) in enumerate(fronts):
            ax.plot([r[i] for r in front], [r[j] for r in front], "o", color=f"C{n}",
                    ms=5 if len(fronts) == 1 else 4, label=label,
                    alpha=1.0 if len(fronts) == 1 else 0.7)
            for k, r in enumerate(front if len(fronts) == 1 and len(front) <= 30 else ()):
                ax.annotate(str(k), (r[i], r[j]), fontsize=6, xytext=(2, 2),
                            textcoords="offset points")
        for n, (label, r) in enumerate(references):
            ax.plot([r[i]], [r[j]], "*", ms=12, color=f"C{n + len(fronts)}", label=label)
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
        ax.grid(True, alpha=0.3)
    for ax in axes[len(pairs):]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7)
    fig.suptitle(title or "Pareto fronts")
    return _save(fig, path)


def plot_car(closed: Trace | None, open_loop: Trace | None, path: str | Path,
             title: str = "", z1_max: float | None = None) -> Path:
    """The car over a bump: the body's heave, pitch and roll, the seat's acceleration and
    the four corners' travels against time; solid the closed loop, dashed the passive
    car."""
    corners = ("fl", "fr", "rl", "rr")
    fig = Figure(figsize=(8.0, 10.0))
    axes = fig.subplots(5, 1, sharex=True)
    body = (("heave", "heave z [cm]", 100.0), ("pitch", "pitch θ [mrad] (nose up)", 1e3),
            ("roll", "roll φ [mrad] (left up)", 1e3), ("seat_acc", "seat acc. [m/s²]", 1.0))
    for ax, (name, label, scale) in zip(axes[:4], body, strict=True):
        if open_loop is not None:
            ax.plot(open_loop["time"], scale * open_loop[name], "--", color="0.45",
                    label="passive car")
        if closed is not None:
            ax.plot(closed["time"], scale * closed[name], "-", color="C0", label="controlled")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    ax = axes[4]
    for i, k in enumerate(corners):
        if closed is not None:
            ax.plot(closed["time"], 100 * closed[f"z1_{k}"], "-", color=f"C{i}", label=k)
        if open_loop is not None:
            ax.plot(open_loop["time"], 100 * open_loop[f"z1_{k}"], "--", color=f"C{i}",
                    lw=0.8, label=f"{k} passive" if closed is None else None)
    if z1_max is not None:
        for s in (1, -1):
            ax.axhline(s * 100 * z1_max, color="C3", lw=0.8, ls=":")
    ax.set_ylabel("travels z1 [cm]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=4)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    if title:
        axes[0].set_title(title, fontsize=10)
    return _save(fig, path)


def animate_car(trace: Trace, vehicle, path: str | Path, title: str = "",
                t0: float = 0.4, t1: float | None = None, fps: int = 25,
                slow: float = 4.0, exaggerate: float = 5.0) -> Path:
    """A GIF of the car from the side (pitch: the front axle right) and from behind
    (roll: the left track left), the body's motion and the wheels' ``exaggerate`` times
    larger than they are, ``slow`` times slower than real time, from ``t0`` to ``t1`` [s]
    (default the trace's end). ``vehicle``: the VehicleParameters the trace was run with
    (its axle distances and tracks)."""
    import numpy as np
    from matplotlib.animation import PillowWriter

    t = trace["time"]
    t1 = float(t[-1]) if t1 is None else t1
    frames = np.arange(max(t0, float(t[0])), t1, 1.0 / (fps * slow))

    def at(name):
        return np.interp(frames, t, trace[name]) * exaggerate

    a, b = vehicle.a, vehicle.b
    half = 0.5 * max(vehicle.track_front, vehicle.track_rear)
    ride_h, wheel_r = 0.55, 0.3  # drawing: body above the wheel centres, wheel radius [m]
    heave, pitch, roll = at("heave"), at("pitch"), at("roll")
    wheel = {k: at(f"z3_{k}") for k in ("fl", "fr", "rl", "rr")}
    road = {k: at(f"road_{k}") for k in ("fl", "fr", "rl", "rr")}
    fig = Figure(figsize=(9.0, 3.6))
    side, rear = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1.0]})
    for ax, span in ((side, (-b - 0.8, a + 0.8)), (rear, (-half - 0.8, half + 0.8))):
        ax.set_xlim(*span)
        ax.set_ylim(-0.6, 1.6)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
    side.set_title("side (front right)", fontsize=9)
    rear.set_title("from behind, rear axle", fontsize=9)
    side.set_xlabel("x [m]")
    rear.set_xlabel("-y [m] (left track left)")
    side.set_ylabel(f"z [m], motion x{exaggerate:g}")
    body_s, = side.plot([], [], "-", color="C0", lw=6)
    body_r, = rear.plot([], [], "-", color="C0", lw=6)
    wheels_s = [side.add_patch(_circle(wheel_r)) for _ in range(2)]
    wheels_r = [rear.add_patch(_circle(wheel_r)) for _ in range(2)]
    ground_s, = side.plot([], [], "-", color="0.3")
    ground_r, = rear.plot([], [], "-", color="0.3")
    clock = side.text(0.02, 0.92, "", transform=side.transAxes, fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi=80):
        for i, time in enumerate(frames):
            # side view: the left track (fl, rl); rear view: the rear axle (rl, rr)
            xs = np.array([-b, a])
            zb = ride_h + heave[i] + xs * pitch[i]
            body_s.set_data(xs, zb)
            for patch, k, x in ((wheels_s[0], "rl", -b), (wheels_s[1], "fl", a)):
                patch.center = (x, wheel_r + wheel[k][i])
            ground_s.set_data([-b - 0.8, -b, -b, a, a, a + 0.8],
                              [0, 0, road["rl"][i], road["fl"][i], 0, 0])
            # seen from behind the left track is on the left: across the plot runs -y
            ps = np.array([-half, half])
            body_r.set_data(ps, ride_h + heave[i] - b * pitch[i] - ps * roll[i])
            for patch, k, p in ((wheels_r[0], "rl", -half), (wheels_r[1], "rr", half)):
                patch.center = (p, wheel_r + wheel[k][i])
            ground_r.set_data([-half - 0.8, -half, half, half + 0.8],
                              [0, road["rl"][i], road["rr"][i], 0])
            clock.set_text(f"t = {time:.3f} s")
            writer.grab_frame()
    return Path(path)


def _circle(radius: float):
    from matplotlib.patches import Circle

    return Circle((0.0, radius), radius, fill=False, lw=2, color="0.2")


def plot_car_ride(series: dict, path: str | Path, measure_from: float = 0.0,
                  title: str = "", z1_max: float | None = None) -> Path:
    """The car on a road (the columns of a car ride's CSV by name, cosim.ride
    car_csv_columns): each corner's road, the seat's vertical acceleration, the body's
    pitch and roll accelerations, the four travels and the four dynamic tire load ratios
    (over each corner's static load) against time, from ``measure_from`` [s] on (after a
    random road's lead-in)."""
    import numpy as np

    corners = ("fl", "fr", "rl", "rr")
    t = series["time"]
    keep = t >= measure_from - 1e-9
    if not keep.any():
        keep = np.ones_like(t, dtype=bool)
    t = t[keep]
    fig = Figure(figsize=(8.0, 12.0))
    axes = fig.subplots(6, 1, sharex=True)

    def per_corner(ax, name, scale, label):
        for i, k in enumerate(corners):
            ax.plot(t, scale(k, series[f"{name}_{k}"][keep]), color=f"C{i}", lw=0.6,
                    label=k)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)

    per_corner(axes[0], "road", lambda k, x: 100 * x, "roads [cm]")
    axes[0].legend(loc="upper right", fontsize=7, ncol=4)
    body = (("seat_acc", "seat acc. [m/s²]"), ("pitch_acc", "pitch acc. [rad/s²]"),
            ("roll_acc", "roll acc. [rad/s²]"))
    for ax, (name, label) in zip(axes[1:4], body, strict=True):
        ax.plot(t, series[name][keep], color="C0", lw=0.6)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    per_corner(axes[4], "z1", lambda k, x: 100 * x, "travels z1 [cm]")
    if z1_max is not None:
        for s in (1, -1):
            axes[4].axhline(s * 100 * z1_max, color="C3", lw=0.8, ls=":")
    static = {k: float(series[f"tire_load_{k}"][0] - series[f"tire_force_{k}"][0])
              for k in corners}
    per_corner(axes[5], "tire_force", lambda k, x: x / static[k],
               "dynamic / static tire load [-]")
    axes[5].axhline(-1.0, color="C3", lw=0.8, ls=":", label="wheel leaves the ground")
    axes[-1].set_xlabel("time [s]")
    if title:
        axes[0].set_title(title, fontsize=10)
    return _save(fig, path)


def plot_car_compare(bumps: Sequence[dict], rides: Sequence[dict], path: str | Path,
                     title: str = "") -> Path:
    """Designs on the car side by side (the rows of cosim.compare): per bump row the
    four corners' X against the passive car, and per ride row a_w at the seat, the
    vibration total value a_v and the worst corner's RMS tire load ratio."""
    import numpy as np

    corners = ("fl", "fr", "rl", "rr")
    panels = (["X"] if bumps else []) + (["aw_seat", "av_total", "rms_tire_load_ratio"]
                                         if rides else [])
    fig = Figure(figsize=(8.0, 2.8 * len(panels) + 0.6))
    axes = np.atleast_1d(fig.subplots(len(panels), 1))
    labels = {"aw_seat": "a_w seat (Wk) [m/s²]", "av_total": "a_v total [m/s²]",
              "rms_tire_load_ratio": "worst RMS dynamic / static tire load"}
    names = sorted({r["design"] for r in [*bumps, *rides]},
                   key=[r["design"] for r in [*bumps, *rides]].index)
    color = {n: f"C{i}" for i, n in enumerate(n for n in names if n != "passive")}
    color["passive"] = "0.45"
    k = 0
    if bumps:
        ax, x, w = axes[0], np.arange(len(bumps)), 0.2
        for i, c in enumerate(corners):
            ax.bar(x + (i - 1.5) * w, [np.nan if r["X"][c] is None else r["X"][c]
                                       for r in bumps], w, label=c, color=f"C{i}")
        ax.axhline(1.0, color="0.45", lw=0.8, ls="--")
        ax.set_xticks(x, [f"{r['design']}\n{100 * r['amplitude']:g} cm {r['pattern']}"
                          for r in bumps], fontsize=7)
        ax.set_ylabel("X per corner (passive = 1)")
        ax.legend(fontsize=7, ncol=4)
        ax.grid(True, axis="y", alpha=0.3)
        k = 1
    x = np.arange(len(rides))
    for ax, key in zip(axes[k:], panels[k:], strict=True):
        ax.bar(x, [r[key] for r in rides], color=[color[r["design"]] for r in rides])
        ax.set_xticks(x, [f"{r['design']}\n{r['road']['spec']}" for r in rides], fontsize=7)
        ax.set_ylabel(labels[key], fontsize=8)
        ax.grid(True, axis="y", alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)
