"""Figures of posture and stroke optimisations (``Figure`` objects, as :mod:`impulsekit.plotting.figures`).
Imported only by what draws.

The background of both figures is the impulse map *under the same constraints*: at every grid
point the largest F_imp any posture reaches with the contact pinned there (the
``impulse_optimal`` map of that problem), so the marked optimum is the maximum of the map
over the region, up to the grid's resolution.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from impulsekit.analysis import material_label
from impulsekit.optimize import Box, Point, Polytope
from impulsekit.plotting.figures import UNREACHABLE, draw_arm, save_figure


@dataclass
class MapGrid:
    """A grid of pinned optima over a planar region: the map drawn under an optimum or a stroke.

    Parameters
    ----------
    x : ndarray, shape (nx,)
        Grid abscissae, base frame, m.
    y : ndarray, shape (ny,)
        Grid ordinates, base frame, m.
    impulse : ndarray, shape (ny, nx)
        The optimal F_imp pinned at each point, N s; NaN where unreachable or outside the region.
    inside : ndarray of bool, shape (ny, nx)
        Inside the region.
    """

    x: np.ndarray
    y: np.ndarray
    impulse: np.ndarray  # (ny, nx), NaN where unreachable or outside the region
    inside: np.ndarray  # (ny, nx) bool: inside the region


def _reach(model) -> float:
    from impulsekit.optimize import seed_postures

    lim = np.where(np.isfinite(model.limits), model.limits, [-math.pi, math.pi])
    Q = seed_postures(lim[:, 0], lim[:, 1], 512, 0, model.joint_types)
    r = np.linalg.norm(model.contact_position(Q), axis=1)  # NaN where a closed chain does not assemble
    return float(np.nanmax(r)) if np.isfinite(r).any() else 1.0


def _grid(model, region, centre, step: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(region, Box):
        r = _reach(model)
        lo = np.maximum(np.asarray(region.lower[:2]), -r)
        hi = np.minimum(np.asarray(region.upper[:2]), r)
    elif isinstance(region, Polytope) and region.vertices is not None:
        x0, x1, y0, y1 = region.bounds_2d()
        lo, hi = np.array([x0, y0]), np.array([x1, y1])
    elif isinstance(region, Point):
        lo, hi = np.asarray(region.point) - 0.15, np.asarray(region.point) + 0.15
    else:
        lo, hi = np.asarray(centre) - 0.3, np.asarray(centre) + 0.3
    span = hi - lo
    step = step if step and step > 0 else float(max(span)) / 40
    nx, ny = (int(round(s / step)) + 1 for s in span)
    x, y = np.linspace(lo[0], hi[0], max(nx, 2)), np.linspace(lo[1], hi[1], max(ny, 2))
    X, Y = np.meshgrid(x, y)
    pts = np.c_[X.ravel(), Y.ravel()]
    inside = region.contains(pts, 1e-12) if isinstance(region, Polytope) else np.ones(len(pts), dtype=bool)
    return x, y, pts, inside


def _solve_grid(optimizer, cons, task, x, y, pts, inside) -> MapGrid:
    F = np.full(len(pts), np.nan)
    if inside.any():
        pr = optimizer.solve_points(pts[inside], cons.replace(region=None), **task)
        F[inside] = np.where(pr.success, pr.impulse, np.nan)
    shape = (len(y), len(x))
    return MapGrid(x, y, F.reshape(shape), inside.reshape(shape))


def optimum_map(optimizer, res, cons, task: dict, step: float | None = None) -> MapGrid:
    """The pinned-optimum map over the region of a posture optimisation (planar models).

    Parameters
    ----------
    optimizer : PostureOptimizer
        The optimiser that solved ``res``.
    res : OptimizationResult
        The optimum; its contact point centres the grid when the region is unbounded.
    cons : Constraints
        The optimisation's constraints (their region spans the grid).
    task : dict
        The task (direction, speed, workpiece mass, restitution) solved at each grid point.
    step : float, optional
        Grid spacing, m; default a 40th of the grid's larger side.

    Returns
    -------
    MapGrid
        The pinned optima over the grid.
    """
    x, y, pts, inside = _grid(optimizer.model, cons.region, res.contact_point, step)
    return _solve_grid(optimizer, cons, task, x, y, pts, inside)


def stroke_map(optimizer, res, cons, task: dict, step: float | None = None) -> MapGrid:
    """The pinned-optimum map over the stroke's x range and height bounds.

    Parameters
    ----------
    optimizer : PostureOptimizer
        The optimiser solving each grid point.
    res : StrokeResult
        The optimal stroke (its points and height bounds span the grid; a zero-width height range
        is widened by 0.15 m each side).
    cons : Constraints
        The constraints solved at each grid point.
    task : dict
        The task; a missing direction is the stroke's.
    step : float, optional
        Grid spacing, m; default a 40th of the grid's larger side.

    Returns
    -------
    MapGrid
        The pinned optima over the grid.
    """
    hlo, hhi = res.constraints["height"]
    if hhi - hlo < 1e-9:
        hlo, hhi = hlo - 0.15, hhi + 0.15
    box = Box((float(res.points[:, 0].min()), hlo), (float(res.points[:, 0].max()), hhi))
    x, y, pts, inside = _grid(optimizer.model, box, None, step)
    t = dict(task)
    if t.get("direction") is None:
        t["direction"] = res.task["direction"]
    return _solve_grid(optimizer, cons, t, x, y, pts, inside)


def _heat(fig, ax, grid: MapGrid):
    from matplotlib.colors import ListedColormap

    # grey where the grid point is unreachable under the constraints (only inside the grid)
    holes = np.where(np.isnan(grid.impulse) & grid.inside, 0.0, np.nan)
    if np.isfinite(holes).any():
        ax.pcolormesh(grid.x, grid.y, np.ma.masked_invalid(holes), shading="nearest", cmap=ListedColormap([UNREACHABLE]))
        ax.plot([], [], "s", color=UNREACHABLE, label="unreachable under the constraints")
    pc = ax.pcolormesh(grid.x, grid.y, np.ma.masked_invalid(grid.impulse), shading="nearest", cmap="viridis")
    if np.isfinite(grid.impulse).any():
        # the colour bar in the axes' own coordinates: exactly the height of the (equal-aspect) map
        cb = fig.colorbar(pc, cax=ax.inset_axes([1.03, 0.0, 0.04, 1.0]))
        cb.set_label("largest F_imp with the contact there [N s]", fontsize=8)
    return pc


def _outline(ax, region) -> None:
    if isinstance(region, Box):
        x0, x1, y0, y1 = region.bounds_2d()
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "--", color="C1", lw=1.4, label="region")
    elif isinstance(region, Polytope) and region.vertices is not None:
        V = np.asarray(region.vertices)
        ax.plot(np.r_[V[:, 0], V[0, 0]], np.r_[V[:, 1], V[0, 1]], "--", color="C1", lw=1.4, label="region")


def plot_optimum(model, res, grid: MapGrid, path, region=None) -> Path:
    """The map, the optimum (star), the arm in its optimal posture and the contact direction.

    Parameters
    ----------
    model : Model
        The loaded (planar) model.
    res : OptimizationResult
        The optimum.
    grid : MapGrid
        The map under it (:func:`optimum_map`).
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    region : Box or Polytope or Point, optional
        The region, outlined.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig = Figure(figsize=(7.2, 6.0))
    ax = fig.subplots()
    _heat(fig, ax, grid)
    _outline(ax, region)
    draw_arm(ax, model, res.q[model.independent_index], color="k")  # (a closed chain re-assembles from its independent joints)
    p, n = res.contact_point, res.direction
    scale = 0.12
    ax.annotate("", xy=(p[0] + scale * n[0], p[1] + scale * n[1]), xytext=(p[0], p[1]), arrowprops=dict(arrowstyle="->", color="r", lw=1.8))
    ax.plot(p[0], p[1], "r*", ms=15, mec="w", label=f"optimum {res.impulse:.4g} N s")
    fin = np.isfinite(grid.impulse)
    if fin.any():
        i, j = np.unravel_index(np.nanargmax(grid.impulse), grid.impulse.shape)
        ax.plot(grid.x[j], grid.y[i], "o", color="C9", ms=8, mfc="none", mew=1.6, label=f"best grid point {grid.impulse[i, j]:.4g} N s")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3, color="0.7")
    ax.legend(fontsize=8, loc="best", framealpha=0.85)
    t = res.task
    ax.set_title(_wrap(f"{model.name}: impulse-optimal posture, {material_label(_mass(t))}, {t['speed']:g} m/s along {_dir(res)}",
                       f"q = [{', '.join(f'{v:.3f}' for v in res.q)}] rad", res.constraints["summary"]), fontsize=8)
    return save_figure(fig, path)


def plot_stroke(model, res, grid: MapGrid, path) -> Path:
    """The map with the optimal stroke line, the arm at several stroke points, and F_imp along the stroke.

    Parameters
    ----------
    model : Model
        The loaded (planar) model.
    res : StrokeResult
        The optimal stroke.
    grid : MapGrid
        The map under it (:func:`stroke_map`).
    path : str or os.PathLike
        The figure file (PNG); its folder is made.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig = Figure(figsize=(7.2, 8.4))
    ax, ax2 = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1.6, 0.7]})
    _heat(fig, ax, grid)
    K = len(res.s)
    for k in sorted({0, K // 2, K - 1} | set(range(0, K, max(1, K // 6)))):
        draw_arm(ax, model, res.q[k][model.independent_index], color="k", alpha=0.25 + 0.75 * (k == K // 2))
    ax.plot(res.points[:, 0], res.points[:, 1], "r-", lw=2.2, label=f"stroke at y = {res.height:.3f} m")
    ax.plot(res.points[:, 0], res.points[:, 1], "r.", ms=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3, color="0.7")
    ax.legend(fontsize=8, loc="best", framealpha=0.85)
    t = res.task
    step = res.constraints.get("max_step")
    ax.set_title(_wrap(f"{model.name}: optimal sawing stroke ({res.objective} F_imp {res.value:.4g} N s), {material_label(_mass(t))}, {t['speed']:g} m/s",
                       f"height searched in [{res.constraints['height'][0]:g}, {res.constraints['height'][1]:g}] m; "
                       f"posture change limit {'none' if step is None else step}", res.constraints["summary"]), fontsize=8)
    ax2.plot(res.points[:, 0], res.impulse, "C3-o", ms=3, label="optimised stroke")
    # the map's row nearest the stroke height: the pinned optimum, without the posture-change limit
    i = int(np.argmin(abs(grid.y - res.height)))
    ax2.plot(grid.x, grid.impulse[i], "k--", lw=1, label=f"pinned optimum at y = {grid.y[i]:.3f} m (map row)")
    ax2.set_xlabel("x [m]")
    ax2.set_ylabel("F_imp [N s]")
    ax2.grid(True, lw=0.3)
    ax2.legend(fontsize=8)
    return save_figure(fig, path)


def _wrap(*parts: str, width: int = 75) -> str:
    """Title lines wrapped to the figure's width (8 pt on a 7.2 in figure holds about 75 characters)."""
    return "\n".join(line for part in parts for line in textwrap.wrap(part, width))


def _mass(task: dict):
    m = task["workpiece_mass"]
    return "wall" if (isinstance(m, float) and math.isinf(m)) or m == "inf" else m


def _dir(res) -> str:
    if res.task["direction"] == "tool":
        return "the tool axis"
    d = np.asarray(res.task["direction"], float)
    if d.size == 2 and abs(d[1]) < 1e-12:
        return "+x" if d[0] > 0 else "-x"
    return "[" + ", ".join(f"{v:.3g}" for v in d) + "]"
