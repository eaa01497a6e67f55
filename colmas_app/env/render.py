"""Top view of a run as an RGB array (matplotlib, off screen): terrain, zones, targets by idleness, UAVs."""

from __future__ import annotations

from typing import Any

import numpy as np

from colmas_app.engine.engine import Engine

__all__ = ["top_view"]

SIZE_PX = 640
"""Width and height of the image [px]."""


def top_view(engine: Engine, terrain: Any = None) -> np.ndarray:
    """(H, W, 3) uint8: the hillshaded terrain (when the space has one), no-flight zones (red) and danger
    zones (orange), targets coloured by their idleness now (yellow → dark red), and the UAVs in their
    colours with a line to the target each heads to."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon as PolygonPatch

    fig = Figure(figsize=(SIZE_PX / 100, SIZE_PX / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    ax.set_aspect("equal")
    space = engine.space
    scenario = space.scenario
    if terrain is not None:
        from colmas_app.terrain.shading import hillshade

        x, y = terrain.x_centres_m, terrain.y_centres_m
        ax.imshow(hillshade(terrain), cmap="gray", origin="lower", vmin=0.0, vmax=1.0,
                  extent=(x[0], x[-1], y[0], y[-1]), alpha=0.8)
        if scenario is not None:
            from colmas_app.world.world import obstacle_polygon, zone_geometry

            for z in scenario.zones:
                ring = np.asarray(obstacle_polygon(zone_geometry(z, terrain)).exterior.coords)
                colour = "#d62728" if z.kind == "no_flight_zone" else "#ff7f0e"
                ax.add_patch(PolygonPatch(ring, closed=True, facecolor=colour, alpha=0.35, edgecolor=colour))
    ids = space.target_ids
    if ids:
        xy = np.array([space.target_position(t) for t in ids], dtype=float)
        idle = np.array([engine.ledger.idleness(t, engine.time_s) for t in ids])
        ax.scatter(xy[:, 0], xy[:, 1], c=idle, cmap="YlOrRd", vmin=0.0, vmax=max(float(idle.max()), 1.0),
                   s=80, marker="s", edgecolors="black", zorder=3)
    for uav, spec in space.uavs.items():
        p = engine.position(uav)
        leg = engine.legs.get(uav)
        if leg is not None:
            goal = space.target_position(leg.target)
            ax.plot([p[0], goal[0]], [p[1], goal[1]], color=spec.colour, lw=1.0, ls=":", zorder=2)
        ax.scatter([p[0]], [p[1]], color=spec.colour, s=120, marker="^", edgecolors="black", zorder=4)
    _frame(ax, [np.asarray(space.target_position(t), dtype=float) for t in ids]
           + [engine.position(u) for u in space.uavs])
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _frame(ax: Any, points: list[np.ndarray]) -> None:
    """Zoom on the targets and UAVs, with a margin of a quarter of their extent (a square view)."""
    if not points:
        return
    pts = np.array(points, dtype=float)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1.0) * 1.25
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
