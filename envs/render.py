"""``rgb_array`` rendering: a top view of the car in its lane with steering and aero traces."""

from __future__ import annotations

import numpy as np

from aerohandling.vehicle import plant as pl

_FIG = None


def _figure():
    global _FIG
    if _FIG is None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        _FIG = Figure(figsize=(8, 4), dpi=80)
        FigureCanvasAgg(_FIG)
    _FIG.clear()
    return _FIG


#: Distances (m, from the car) at which the view draws the lane.
VIEW_AHEAD = np.linspace(-10.0, 60.0, 71)


def render_top_view(
    x: np.ndarray,
    t: float,
    centre: np.ndarray,
    lane_width: float,
    car_width: float,
    history: np.ndarray,
) -> np.ndarray:
    """RGB image (H, W, 3) uint8 of one car.

    ``x``: plant state (20,), order ``aerohandling.vehicle.STATES``; ``t``: time (s);
    ``centre``: lateral position of the lane centre (m) at :data:`VIEW_AHEAD`; ``lane_width``,
    ``car_width`` in m. ``history`` rows: t, y, psi, theta_sw, T_sw, F_y, M_z, M_x.
    """
    fig = _figure()
    top = fig.add_axes((0.05, 0.1, 0.35, 0.85))
    half_lane = lane_width / 2
    ahead = VIEW_AHEAD
    for off, style in ((0.0, "--"), (half_lane, "-"), (-half_lane, "-")):
        top.plot(centre + off, ahead, "k" + style, lw=1)
    # car body: columns (lateral, forward) in the car frame, then yawed by psi, offset by y
    L, W = 4.2, car_width
    lat = np.array([-W / 2, W / 2, W / 2, -W / 2])
    fwd = np.array([-L / 3, -L / 3, 2 * L / 3, 2 * L / 3])
    c, s = np.cos(x[pl.PSI]), np.sin(x[pl.PSI])
    top.fill(x[pl.Y] + fwd * s + lat * c, fwd * c - lat * s, color="tab:blue", alpha=0.8)
    top.set_xlim(-4, 4)
    top.set_ylim(-10, 60)
    top.set_xlabel("lateral, m (left <-)")
    top.set_title(f"t = {t:.2f} s, y = {x[pl.Y]:+.3f} m", fontsize=9)
    top.invert_xaxis()
    if history.size:
        t = history[:, 0]
        keep = t > t[-1] - 10.0
        ax1 = fig.add_axes((0.5, 0.58, 0.47, 0.37))
        ax1.plot(t[keep], np.degrees(history[keep, 3]), label="SWA, deg")
        ax1.plot(t[keep], history[keep, 4], label="T_sw, N m")
        ax1.legend(fontsize=7, loc="upper left")
        ax1.tick_params(labelsize=7)
        ax2 = fig.add_axes((0.5, 0.1, 0.47, 0.37))
        ax2.plot(t[keep], history[keep, 5], label="F_y, N")
        ax2.plot(t[keep], history[keep, 6], label="M_z, N m")
        ax2.plot(t[keep], history[keep, 7], label="M_x, N m")
        ax2.legend(fontsize=7, loc="upper left")
        ax2.set_xlabel("t, s", fontsize=8)
        ax2.tick_params(labelsize=7)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
