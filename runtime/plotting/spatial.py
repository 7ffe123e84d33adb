"""Figures of spatial arms: the arm in 3-D, the impulse geometry as surfaces, posture and stroke
optima in 3-D, and 3-D impulse grids drawn as slices. ``Figure`` objects only (no pyplot), as
:mod:`impulsekit.plotting.figures`; imported only by what draws.

Every 3-D axes here has equal scales on x, y and z (a sphere looks like a sphere).
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from impulsekit.analysis import ImpulseGeometry, ImpulseVolume, material_label
from impulsekit.plotting.base import UNREACHABLE, nice_scale, save_figure


def equal_axes(ax, points) -> None:
    """Equal scales on a 3-D axes: a cube around ``points``.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        The axes.
    points : array_like, shape (K, 3)
        The points to enclose, m (non-finite rows ignored).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    P = P[np.all(np.isfinite(P), axis=1)]
    lo, hi = P.min(axis=0), P.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * float(max(np.max(hi - lo), 1e-6)) * 1.08
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))


def arm_points(model, q) -> list[np.ndarray]:
    """Per chain, its polyline base -> joint frames (-> contact point on the contact chain).

    Parameters
    ----------
    model : Model
        The loaded (spatial) model.
    q : array_like, shape (n,) or (n_joints,)
        The posture (independent joints, rad or m); a closed chain also accepts every joint.

    Returns
    -------
    list of ndarray, shape (3, k)
        One polyline per chain, base frame, m.
    """
    q = np.asarray(q, dtype=float)
    kw = {"joints": q} if model.closed and q.shape[-1] == model.n_joints else {}
    origins, _ = model.body_positions(None if kw else q, **kw)
    tip = model.contact_position(None if kw else q, **kw)
    contact_chain = model.spec.get("contact", {}).get("chain")
    out, col = [], 0
    for chain in model.spec.get("chains", [{"name": contact_chain, "links": [None] * (origins.shape[1] - 1)}]):
        n = 1 + len(chain["links"])
        pts = origins[:, col : col + n]
        col += n
        out.append(np.c_[pts, tip[:, None]] if chain["name"] == contact_chain else pts)
    return out


def draw_arm_3d(ax, model, q, color="k", alpha=1.0, label=None) -> np.ndarray:
    """The arm at posture ``q`` on a 3-D axes.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        The axes to draw on (base frame, m).
    model : Model
        The loaded model.
    q : array_like, shape (n,) or (n_joints,)
        The posture (independent joints, rad or m); a closed chain also accepts every joint.
    color : color, default "k"
        The arm's colour.
    alpha : float, default 1.0
        Opacity.
    label : str, optional
        The legend label (on the first chain).

    Returns
    -------
    ndarray, shape (K, 3)
        Every point drawn, m (for :func:`equal_axes`).
    """
    pts = arm_points(model, q)
    for k, p in enumerate(pts):
        ax.plot(p[0], p[1], p[2], "-", color=color, lw=2.5, alpha=alpha, label=label if k == 0 else None)
        ax.plot(p[0, 1:], p[1, 1:], p[2, 1:], "o", color=color, ms=4, alpha=alpha)
        ax.plot([p[0, 0]], [p[1, 0]], [p[2, 0]], "s", color=color, ms=7, alpha=alpha)
    return np.concatenate([p.T for p in pts])


def _sphere_grid(n: int = 48) -> np.ndarray:
    """Unit directions on a latitude-longitude grid, (n, 2n, 3): surfaces need a grid, not a point set."""
    th = np.linspace(0.0, math.pi, n)
    ph = np.linspace(-math.pi, math.pi, 2 * n)
    T, P = np.meshgrid(th, ph, indexing="ij")
    return np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1)


def plot_geometry_3d(model, geoms: list[tuple[str, ImpulseGeometry]], path, title: str, saw_direction=(1.0, 0.0, 0.0),
                     missing: list[tuple[str, str]] | None = None) -> Path:
    """Spatial impulse geometry as surfaces.

    The external impulse with the chip (eq. 18 + 1/M_c, true scale, kg), the normalised geometry
    of eq. (17) and Walker's ellipsoid (eq. 15), both scaled by the round factors the legend
    states; equal axes; the arm below each panel.

    Parameters
    ----------
    model : Model
        The loaded (spatial) model.
    geoms : list of (str, ImpulseGeometry)
        (label, geometry) per posture.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    title : str
        The figure title.
    saw_direction : array_like, shape (3,), default (1.0, 0.0, 0.0)
        The sawing direction n (base frame), drawn as an arrow; normalised here.
    missing : list of (str, str), optional
        (label, reason) of each posture not drawn.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    missing = list(missing or [])
    k = len(geoms) + len(missing)
    fig = Figure(figsize=(5.2 * k, 9.6))
    D = _sphere_grid()
    flat = D.reshape(-1, 3)
    radii = [g.radii(flat) for _, g in geoms]
    fin = lambda a: a[np.isfinite(a)]  # noqa: E731
    rchip = max((float(np.max(r["normalized_workpiece"])) for r in radii), default=1.0)
    view = 1.3 * rchip
    s17 = nice_scale(max((float(np.max(fin(r["normalized"]))) for r in radii), default=1.0), 0.97 * view)
    sw = nice_scale(max((float(np.max(fin(r["walker"]))) for r in radii), default=1.0), 0.85 * view)
    n = np.asarray(saw_direction, float) / np.linalg.norm(saw_direction)
    times = lambda s: "" if s == 1 else f", drawn x{s:g}"  # noqa: E731
    for c, ((label, g), r) in enumerate(zip(geoms, radii)):
        ax = fig.add_subplot(2, k, c + 1, projection="3d")
        for key, scale, color, alpha in (("normalized", s17, "C0", 0.7), ("normalized_workpiece", 1.0, "C3", 0.18)):
            rad = np.where(np.isfinite(r[key]), r[key], np.nan).reshape(D.shape[:2]) * scale
            P = D * rad[..., None]
            ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], color=color, alpha=alpha, linewidth=0, shade=True)
        rw = np.where(np.isfinite(r["walker"]), r["walker"], np.nan).reshape(D.shape[:2]) * sw
        W = D * rw[..., None]
        ax.plot_wireframe(W[..., 0], W[..., 1], W[..., 2], color="darkgreen", lw=0.6, rstride=4, cstride=4)
        along = g.radius_along(n)
        ax.quiver(0, 0, 0, *(n * along["normalized_workpiece"]), color="k", lw=1.5, arrow_length_ratio=0.15)
        for lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            lim(-view, view)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("n_x F_imp/|v| [kg]", fontsize=8)
        ax.set_ylabel("n_y F_imp/|v| [kg]", fontsize=8)
        ax.set_zlabel("n_z F_imp/|v| [kg]", fontsize=8)
        cp = ", ".join(f"{v:.2f}" for v in g.contact_point)
        ax.set_title(_wrap(f"({chr(97 + c)}) {label}, contact at ({cp}) m", f"along the saw (arrow): {along['normalized_workpiece']:.3g} kg "
                           f"with the chip, {along['normalized']:.3g} kg by eq. (17)", width=55), fontsize=9)
        axa = fig.add_subplot(2, k, k + c + 1, projection="3d")
        equal_axes(axa, np.r_[draw_arm_3d(axa, model, g.q), np.zeros((1, 3))])
        axa.set_xlabel("x [m]")
        axa.set_ylabel("y [m]")
        axa.set_zlabel("z [m]")
        axa.set_title("\n".join(textwrap.wrap(f"posture q = [{', '.join(f'{v:.2f}' for v in g.q)}] rad", 50)), fontsize=9)
    for c, (label, reason) in enumerate(missing, start=len(geoms)):
        ax = fig.add_subplot(2, k, c + 1)
        ax.set_axis_off()
        ax.text(0.5, 0.5, "\n".join(textwrap.wrap(f"({chr(97 + c)}) {label}: not drawn, {reason}", 40)), ha="center", va="center",
                transform=ax.transAxes, fontsize=9)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    mat = material_label(geoms[0][1].workpiece_mass) if geoms else ""
    handles = [Patch(color="C3", alpha=0.3, label=f"external impulse with the chip, eq. (18) + 1/M_c, {mat} (true scale)"),
               Patch(color="C0", alpha=0.7, label=f"normalised impact geometry, eq. (17): (1+e) / (n^T G I*^-1 G^T n){times(s17)}"),
               Line2D([], [], color="darkgreen", lw=0.8, label=f"Walker's dynamic impulse ellipsoid, eq. (15){times(sw)}")]
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.05), fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def _box_edges(lower, upper) -> list[np.ndarray]:
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    corners = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    edges = []
    for a in range(8):
        for b in range(a + 1, 8):
            if bin(a ^ b).count("1") == 1:
                edges.append(corners[[a, b]])
    return edges


def _region(ax, region) -> np.ndarray:
    """Draw a posture optimisation's region (Box edges, a Polytope's vertices, a Point); returns its points."""
    from impulsekit.optimize import Box, Point, Polytope

    if isinstance(region, Box):
        lo = np.where(np.isfinite(region.lower), region.lower, np.nan)
        hi = np.where(np.isfinite(region.upper), region.upper, np.nan)
        if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
            for k, e in enumerate(_box_edges(lo, hi)):
                ax.plot(e[:, 0], e[:, 1], e[:, 2], "--", color="C1", lw=1.2, label="region" if k == 0 else None)
            return np.array([lo, hi])
    elif isinstance(region, Polytope) and region.vertices is not None:
        V = np.asarray(region.vertices, float)
        ax.scatter(V[:, 0], V[:, 1], V[:, 2], color="C1", s=12, label="region (vertices)")
        return V
    elif isinstance(region, Point):
        p = np.asarray(region.point, float)
        ax.scatter([p[0]], [p[1]], [p[2]], color="C1", s=30, marker="x", label="pinned point")
        return p[None, :]
    return np.zeros((0, 3))


def _wrap(*parts: str, width: int = 80) -> str:
    return "\n".join(line for part in parts for line in textwrap.wrap(part, width))


def plot_optimum_3d(model, res, path, region=None) -> Path:
    """A spatial arm in its impulse-optimal posture, with the region, the contact point and the direction.

    Parameters
    ----------
    model : Model
        The loaded (spatial) model.
    res : OptimizationResult
        The optimum.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    region : Box or Polytope or Point, optional
        The region, drawn.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig = Figure(figsize=(7.0, 7.0))
    ax = fig.add_subplot(projection="3d")
    pts = draw_arm_3d(ax, model, res.q[model.independent_index], label="arm at the optimum")
    reg = _region(ax, region)
    p, n = np.asarray(res.contact_point, float), np.asarray(res.direction, float)
    L = 0.25 * float(np.max(np.ptp(np.r_[pts, reg], axis=0)))
    ax.quiver(*p, *(L * n), color="r", lw=2, arrow_length_ratio=0.2)
    ax.scatter([p[0]], [p[1]], [p[2]], color="r", marker="*", s=120, label=f"contact, optimum {res.impulse:.4g} N s (arrow: direction n)")
    equal_axes(ax, np.r_[pts, reg, (p + L * n)[None, :], np.zeros((1, 3))])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8, loc="upper left")
    t = res.task
    d = "the tool axis" if t["direction"] == "tool" else "[" + ", ".join(f"{v:.3g}" for v in res.direction) + "]"
    ax.set_title(_wrap(f"{model.name}: impulse-optimal posture, {material_label(_mass(t))}, {t['speed']:g} m/s along {d}",
                       f"q = [{', '.join(f'{v:.3f}' for v in res.q)}]", res.constraints["summary"]), fontsize=8)
    return save_figure(fig, path)


def plot_stroke_3d(model, res, path) -> Path:
    """A spatial arm along its optimal stroke (several postures), the stroke line, and F_imp along it.

    Parameters
    ----------
    model : Model
        The loaded (spatial) model.
    res : StrokeResult
        The optimal stroke.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig = Figure(figsize=(7.0, 9.0))
    ax = fig.add_subplot(2, 1, 1, projection="3d")
    K = len(res.s)
    pts = [np.zeros((1, 3))]
    for k in sorted({0, K // 2, K - 1}):
        pts.append(draw_arm_3d(ax, model, res.q[k][model.independent_index], alpha=0.3 + 0.7 * (k == K // 2)))
    P = np.asarray(res.points, float)
    ax.plot(P[:, 0], P[:, 1], P[:, 2], "r-", lw=2.2, label=f"stroke at height {res.height:.3f} m")
    ax.legend(fontsize=8, loc="upper left")
    equal_axes(ax, np.concatenate(pts + [P]))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    c = res.constraints
    f = lambda a: "[" + ", ".join(f"{v:.3g}" for v in a) + "]"  # noqa: E731
    ax.set_title(_wrap(f"{model.name}: optimal sawing stroke ({res.objective} F_imp {res.value:.4g} N s), {material_label(_mass(res.task))}",
                       f"stroke along {f(c['axis'])} from {f(c['origin'])} m, height along {f(c['normal'])} in [{c['height'][0]:g}, {c['height'][1]:g}] m",
                       c["summary"]), fontsize=8)
    ax2 = fig.add_subplot(2, 1, 2)
    ax2.plot(res.s, res.impulse, "C3-o", ms=3)
    ax2.set_xlabel("s, position along the stroke axis [m]")
    ax2.set_ylabel("F_imp [N s]")
    ax2.grid(True, lw=0.3)
    return save_figure(fig, path)


def plot_volume(vol: ImpulseVolume, path, levels: int = 6, title: str | None = None) -> Path:
    """A 3-D impulse grid drawn as slices z = const (at most ``levels``, evenly chosen), one colour scale.

    Parameters
    ----------
    vol : ImpulseVolume
        The 3-D grid of F_imp, N s, over x, y, z in the base frame, m.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    levels : int, default 6
        The most slices drawn.
    title : str, optional
        The figure title; default one naming the model, workpiece, speed, direction and policy.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    nz = len(vol.z)
    ks = sorted({int(round(v)) for v in np.linspace(0, nz - 1, min(levels, nz))})
    cols = min(3, len(ks))
    rows = int(math.ceil(len(ks) / cols))
    fig = Figure(figsize=(4.2 * cols + 1.2, 3.9 * rows + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    vals = vol.impulse[vol.reachable]
    lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
    pc = None
    for a, (ax, k) in enumerate(zip(axes, ks)):
        ax.set_facecolor(UNREACHABLE)
        pc = ax.pcolormesh(vol.x, vol.y, np.ma.masked_invalid(vol.impulse[k]), shading="nearest", cmap="viridis", vmin=lo, vmax=hi)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"({chr(97 + a)}) z = {vol.z[k]:.3g} m, {int(vol.reachable[k].sum())} of {vol.reachable[k].size} reachable", fontsize=9)
    for ax in axes[len(ks):]:
        ax.set_axis_off()
    fig.colorbar(pc, ax=list(axes[: len(ks)]), shrink=0.8).set_label("F_imp [N s], one scale for every slice (grey: unreachable)")
    d = "[" + ", ".join(f"{v:.3g}" for v in vol.direction) + "]"
    fig.suptitle(title or _wrap(f"{vol.model}: F_imp over a 3-D grid, slices z = const; {material_label(vol.workpiece_mass)}, "
                                f"{vol.speed:g} m/s along {d}, posture policy {vol.policy.name}", width=110), fontsize=10)
    return save_figure(fig, path)


def _mass(task: dict):
    m = task["workpiece_mass"]
    return "wall" if (isinstance(m, float) and math.isinf(m)) or m == "inf" else m
