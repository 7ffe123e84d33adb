"""Figures of maps, impulse geometry and stroke profiles. Imported only by what draws.

Every figure is a ``matplotlib.figure.Figure`` written with ``savefig``: no pyplot, no global
figure state, and the backend a user selected stays as it was.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from impulsekit.analysis import ImpulseGeometry, ImpulseMap, StrokeProfile, material_label
from impulsekit.core.errors import InputError
from impulsekit.planes import intervals
from impulsekit.plotting.base import UNREACHABLE, nice_scale, save_figure  # noqa: F401  (UNREACHABLE, save_figure: used by plotting.optimize)


def draw_arm(ax, model, q, color="k", label=None, alpha=1.0) -> None:
    """Each chain as a polyline base -> joints (-> contact point on the contact chain), x-y.

    Drawn at the posture it is given, joint limits unchecked (an optimum under overridden
    ``--limits``, say).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes to draw on (base-frame x-y plane, m).
    model : Model
        The loaded model.
    q : array_like, shape (n,) or (n_joints,)
        The posture (independent joints, rad or m); for a closed chain every joint is also
        accepted (an assembled posture of ``model.n_joints`` values).
    color : color, default "k"
        The arm's colour.
    label : str, optional
        The legend label (on the first chain).
    alpha : float, default 1.0
        Opacity.
    """
    q = np.asarray(q, dtype=float)
    kw = {"joints": q} if model.closed and q.shape[-1] == model.n_joints else {}
    # a drawing shows the posture it is given (an optimum under overridden --limits, say)
    origins, _ = model.body_positions(None if kw else q, check_limits=False, **kw)
    tip = model.contact_position(None if kw else q, check_limits=False, **kw)
    contact_chain = model.spec.get("contact", {}).get("chain")
    col = 0
    for k, chain in enumerate(model.spec.get("chains", [{"name": contact_chain, "links": [None] * (origins.shape[1] - 1)}])):
        n = 1 + len(chain["links"])
        pts = origins[:, col : col + n]
        col += n
        if chain["name"] == contact_chain:
            pts = np.c_[pts, tip[:, None]]
        ax.plot(pts[0], pts[1], "-", color=color, lw=2.5, alpha=alpha, solid_capstyle="round", label=label if k == 0 else None)
        ax.plot(pts[0, 1:n], pts[1, 1:n], "o", color=color, ms=5, alpha=alpha)
        ax.plot(pts[0, 0], pts[1, 0], "s", color=color, ms=8, alpha=alpha)
    ax.plot(tip[0], tip[1], "^", color=color, ms=7, alpha=alpha)


def _map_scale(mp: ImpulseMap, vmin=None, vmax=None) -> tuple[float, float]:
    """One colour scale for every region of a map: its reachable range (finding (a) reads off it)."""
    vals = mp.impulse[mp.reachable & np.isfinite(mp.impulse)]
    lo = float(np.min(vals)) if vals.size else 0.0
    hi = float(np.max(vals)) if vals.size else 1.0
    return (lo if vmin is None else float(vmin)), (hi if vmax is None else float(vmax))


def _stroke_line(mp: ImpulseMap, stroke) -> tuple[float, str] | None:
    """(height, label) of the stroke to draw: a height, (height, label), or "best" (the map's best stroke)."""
    if stroke is None:
        return None
    if isinstance(stroke, str) and stroke == "best":
        try:
            y, mean = mp.best_stroke()
        except InputError:  # no stroke reachable over the whole range: nothing to draw
            return None
        return y, f"best stroke: {mp.axis_labels()[1].split(' ')[0]} = {y:.3g} m, mean {mean:.4g} N s"
    if isinstance(stroke, tuple):
        return float(stroke[0]), str(stroke[1])
    y = float(stroke)
    return (y, f"best stroke height, {mp.axis_labels()[1].split(' ')[0]} = {y:.3g} m") if np.isfinite(y) else None


def plot_map(mp: ImpulseMap, path, region: str = "all", title: str | None = None, model=None, mark=None, stroke=None,
             vmin: float | None = None, vmax: float | None = None) -> Path:
    """Heat map of F_imp over the grid; unreachable points grey.

    The colour scale is the whole map's reachable range (``vmin``, ``vmax`` override it), so the
    upper and lower halves drawn from one map share it. Labels go in a legend under the axes.

    Parameters
    ----------
    mp : ImpulseMap
        The map (:func:`~impulsekit.analysis.impulse_map`), F_imp in N s over x-y, m.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    region : str, default "all"
        The part of the map drawn (:meth:`ImpulseMap.region`).
    title : str, optional
        The figure title.
    model : Model, optional
        The model the map is of.
    mark : list of (float, float, str), optional
        (x, y, label) points to mark, m.
    stroke : float or (float, str) or "best", optional
        A stroke height (m), (height, label) or ``"best"``, drawn as a line over the whole x range.
    vmin, vmax : float, optional
        The colour scale's ends, N s.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from matplotlib.patches import Patch

    sel = mp.region(region)
    rows = np.any(sel, axis=1)
    y = mp.y[rows]
    Z = np.where(sel & mp.reachable, mp.impulse, np.nan)[rows]
    lo, hi = _map_scale(mp, vmin, vmax)
    xl, yl = mp.axis_labels()
    aspect = (y[-1] - y[0]) / (mp.x[-1] - mp.x[0]) if len(y) > 1 else 0.1
    fig = Figure(figsize=(5.6, 1.9 + 4.2 * max(0.45, min(1.6, aspect))))
    ax = fig.subplots()
    ax.set_facecolor(UNREACHABLE)
    pc = ax.pcolormesh(mp.x, y, np.ma.masked_invalid(Z), shading="nearest", cmap="viridis", vmin=lo, vmax=hi)
    if np.isfinite(Z).any():
        cax = ax.inset_axes([1.04, 0.0, 0.05, 1.0])
        cb = fig.colorbar(pc, cax=cax)
        cb.set_label("F_imp [N s], one scale for the whole map", fontsize=8)
    else:
        ax.text(0.5, 0.5, "no point of this region is reachable\nunder the policy", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax.set_aspect("equal")
    handles = []
    if not (sel & mp.reachable)[rows].all():
        handles.append(Patch(color=UNREACHABLE, label="grey: unreachable under the policy"))
    st = _stroke_line(mp, stroke)
    if st is not None and y[0] - 1e-9 <= st[0] <= y[-1] + 1e-9:
        dx = 0.5 * (mp.x[1] - mp.x[0]) if len(mp.x) > 1 else 0.0
        handles += ax.plot([mp.x[0] - dx, mp.x[-1] + dx], [st[0], st[0]], "-", color="r", lw=2.5, label=st[1])
    for (px, py, lab) in mark or []:
        handles += ax.plot(px, py, "r*", ms=12, mec="w", ls="none", label=lab)
    if handles:
        # under the x label: 0.5 in below the axes, whatever their height
        drop = 0.5 / (ax.get_position().height * fig.get_figheight())
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -drop), fontsize=8, frameon=False, ncol=1)
    reg = {"upper": "upper workspace (y > 0)", "lower": "lower workspace (y < 0)", "all": "test workspace"}[region]
    if mp.plane is not None:
        reg = {"upper": "upper half (v > 0)", "lower": "lower half (v < 0)", "all": "grid"}[region] + f" of {mp.plane.describe()}"
    ax.set_title(title or "\n".join(textwrap.wrap(f"{mp.model}: {material_label(mp.workpiece_mass)}, {reg}; saw at {mp.speed:g} m/s along "
                                                  f"{_dir(mp.direction)}, posture policy: {mp.policy.name}", 70)), fontsize=9)
    return save_figure(fig, path)


def plot_map_surface(maps: list[tuple[str, ImpulseMap, str]], path, title: str) -> Path:
    """3-D surfaces of F_imp (the paper's style for Figs. 5, 6).

    One panel per (label, map, region), one colour scale and z range for all, a colour bar, and
    panel letters (a), (b), ... where a label has none.

    Parameters
    ----------
    maps : list of (str, ImpulseMap, str)
        (label, map, region) per panel.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    title : str
        The figure title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    fig = Figure(figsize=(4.6 * len(maps) + 1.0, 4.6))
    vals = np.concatenate([m.impulse[m.region(r) & m.reachable] for _, m, r in maps])
    zmin = float(np.min(vals)) if vals.size else 0.0
    zmax = float(np.max(vals)) if vals.size else 1.0
    norm = Normalize(vmin=zmin, vmax=zmax)
    axes = []
    for k, (label, mp, region) in enumerate(maps):
        ax = fig.add_subplot(1, len(maps), k + 1, projection="3d")
        axes.append(ax)
        sel = mp.region(region)
        rows = np.any(sel, axis=1)
        X, Y = np.meshgrid(mp.x, mp.y[rows])
        Z = np.where((sel & mp.reachable)[rows], mp.impulse[rows], np.nan)
        if np.isfinite(Z).any():
            ax.plot_surface(X, Y, np.ma.masked_invalid(Z), cmap="viridis", norm=norm, linewidth=0, antialiased=True)
        else:
            ax.text2D(0.2, 0.5, "unreachable under the policy", transform=ax.transAxes)
        xl, yl = mp.axis_labels()
        ax.set_xlabel(xl.split(",")[0])
        ax.set_ylabel(yl.split(",")[0])
        ax.set_zlabel("F_imp [N s]")
        ax.set_zlim(0, zmax * 1.05)
        letter = "" if label.lstrip().startswith("(") else f"({chr(97 + k)}) "
        ax.set_title(letter + label, fontsize=9)
        ax.view_init(elev=28, azim=-125)
    sm = ScalarMappable(norm=norm, cmap="viridis")
    fig.colorbar(sm, ax=axes, shrink=0.7, pad=0.04).set_label("F_imp [N s], one scale for every panel")
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def _geometry_scales(geoms) -> tuple[float, float, float]:
    """(view radius, eq. (17) scale, Walker scale): the view fits the chip curve; the two others are
    scaled by round factors (the same in every panel) so that every curve is inside it."""
    rchip = max(float(np.nanmax(g.normalized_workpiece)) for _, g in geoms)
    view = 1.3 * rchip
    r17 = max(float(np.nanmax(np.where(np.isfinite(g.normalized), g.normalized, np.nan))) for _, g in geoms)
    wmax = max(float(np.nanmax(np.where(np.isfinite(g.walker), g.walker, np.nan))) for _, g in geoms)
    return view, nice_scale(r17, 0.97 * view), nice_scale(wmax, 0.85 * view)


def plot_geometry(model, geoms: list[tuple[str, ImpulseGeometry]], path, title: str, saw_direction=(1.0, 0.0),
                  missing: list[tuple[str, str]] | None = None) -> Path:
    """Normalised impact geometry (eq. 17/18), with the workpiece, and Walker's ellipsoid (eq. 15).

    One column per posture, and one per ``missing`` (label, reason) saying why it is not drawn.
    Every curve is inside the axes: the view fits the curve with the chip (kg, true scale); the
    eq. (17) curve and Walker's ellipsoid are scaled by the round factors their legend states.
    A spatial model (``task_dim == 3``) is drawn by :func:`~impulsekit.plotting.spatial.plot_geometry_3d`.

    Parameters
    ----------
    model : Model
        The loaded model.
    geoms : list of (str, ImpulseGeometry)
        (label, geometry) per posture.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    title : str
        The figure title.
    saw_direction : array_like, shape (2,) or (3,), default (1.0, 0.0)
        The sawing direction n (base frame), drawn as an arrow; normalised here.
    missing : list of (str, str), optional
        (label, reason) of each posture not drawn.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    if model.task_dim == 3:
        from impulsekit.plotting.spatial import plot_geometry_3d

        return plot_geometry_3d(model, geoms, path, title, saw_direction, missing)
    missing = list(missing or [])
    k = len(geoms) + len(missing)
    fig = Figure(figsize=(4.6 * k, 8.4))
    axes = np.atleast_2d(fig.subplots(2, k, gridspec_kw={"height_ratios": [1.3, 0.7]})).reshape(2, k)
    view, s17, sw = (_geometry_scales(geoms) if geoms else (1.0, 1.0, 1.0))
    n = np.asarray(saw_direction, float) / np.linalg.norm(saw_direction)
    close = lambda r: np.r_[r, r[:1]]  # noqa: E731
    times = lambda s: "" if s == 1 else f", drawn x{s:g}"  # noqa: E731
    for c, (label, g) in enumerate(geoms):
        ax = axes[0, c]
        d = g.directions
        ax.plot(close(d[:, 0] * g.normalized_workpiece), close(d[:, 1] * g.normalized_workpiece), "-", color="C3", lw=2.2,
                label=f"external impulse with the chip, eq. (18) + 1/M_c, {material_label(g.workpiece_mass)} (true scale)")
        ax.plot(close(d[:, 0] * g.normalized * s17), close(d[:, 1] * g.normalized * s17), "--", color="C0", lw=1.8,
                label=f"normalised impact geometry, eq. (17): (1+e) / (n^T G I*^-1 G^T n){times(s17)}")
        ax.plot(close(d[:, 0] * g.walker * sw), close(d[:, 1] * g.walker * sw), ":", color="C2", lw=1.5,
                label=f"Walker's dynamic impulse ellipsoid, eq. (15){times(sw)}")
        r = g.radius_along(n)
        ax.annotate("", xy=(n[0] * r["normalized_workpiece"], n[1] * r["normalized_workpiece"]), xytext=(0, 0),
                    arrowprops=dict(arrowstyle="->", color="k"))
        ax.set_xlim(-view, view)
        ax.set_ylim(-view, view)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.8", lw=0.5)
        ax.axvline(0, color="0.8", lw=0.5)
        ax.set_xlabel("n_x F_imp / |v| [kg]")
        ax.set_ylabel("n_y F_imp / |v| [kg]")
        letter = "" if label.lstrip().startswith("(") else f"({chr(97 + c)}) "  # a label may carry its own
        head = "\n".join(textwrap.wrap(f"{letter}{label}, contact at ({g.contact_point[0]:.2f}, {g.contact_point[1]:.2f}) m", 44))
        ax.set_title(f"{head}\nalong the saw (arrow): {r['normalized_workpiece']:.3g} kg with the chip,\n"
                     f"{r['normalized']:.3g} kg by eq. (17)", fontsize=9)
        axa = axes[1, c]
        draw_arm(axa, model, g.q)
        axa.set_aspect("equal")
        axa.set_xlabel("x [m]")
        axa.set_ylabel("y [m]")
        axa.grid(True, lw=0.3)
        axa.set_title(f"posture q = [{', '.join(f'{v:.2f}' for v in g.q)}] rad", fontsize=9)
    for c, (label, reason) in enumerate(missing, start=len(geoms)):
        for ax in axes[:, c]:
            ax.set_axis_off()
        axes[0, c].text(0.5, 0.5, "\n".join(textwrap.wrap(f"({chr(97 + c)}) {label}: not drawn, {reason}", 40)), ha="center", va="center",
                        transform=axes[0, c].transAxes, fontsize=9)
    if geoms:
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", fontsize=8, ncol=1, frameon=False, bbox_to_anchor=(0.5, 0.04))
        arm_axes = axes[1, : len(geoms)]
        lims = [(min(a.get_xlim()[0] for a in arm_axes), max(a.get_xlim()[1] for a in arm_axes)),
                (min(a.get_ylim()[0] for a in arm_axes), max(a.get_ylim()[1] for a in arm_axes))]
        for a in arm_axes:
            a.set_xlim(*lims[0])
            a.set_ylim(*lims[1])
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def common_reachable(profiles: list[StrokeProfile]) -> np.ndarray | None:
    """The chips reachable in every profile, or None when the strokes differ in their chips.

    Parameters
    ----------
    profiles : list of StrokeProfile
        Profiles of the same stroke (e.g. at several heights or postures).

    Returns
    -------
    ndarray of bool, shape (K,), or None
        Per cutting chip, whether every profile reaches it; None when the profiles' cutting chips
        differ in number or position.
    """
    masks = [p.reachable[p.cutting] for p in profiles]
    pos = [p.position[p.cutting] for p in profiles]
    if len({m.size for m in masks}) != 1 or not all(np.allclose(pp, pos[0]) for pp in pos):
        return None
    return np.logical_and.reduce(masks)


def plot_profiles(profiles: list[tuple[str, StrokeProfile, str]], path, title: str) -> Path:
    """Impulse of each chip over one sawing period (Fig. 9a).

    When part of a stroke is out of reach the legend says where, and every mean is over the chips
    reachable on every stroke (the same span for all lines).

    Parameters
    ----------
    profiles : list of (str, StrokeProfile, str)
        (label, profile, matplotlib line style) per line.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    title : str
        The figure title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig = Figure(figsize=(7.5, 4.2))
    ax = fig.subplots()
    ps = [p for _, p, _ in profiles]
    common = common_reachable(ps)
    partial = any(not p.fully_reachable() for p in ps)
    for label, p, style in profiles:
        cut = p.cutting
        s, imp, reach = p.position[cut], p.impulse[cut], p.reachable[cut]
        if partial and common is not None:
            mean = float(np.mean(imp[common])) if common.any() else float("nan")
        else:
            mean = p.mean()
        text = f"{label}: height {p.height:g} m, mean {mean:.4g} N s"
        if not reach.all():
            gaps = intervals(np.sort(s), (~reach)[np.argsort(s)])
            text += "; out of reach at s = " + ", ".join(f"{a:.3g}..{b:.3g}" for a, b in gaps) + " m"
        ax.plot(p.time, p.impulse, style, lw=1.4, label=text)
    p0 = ps[0]
    if partial:
        if common is not None and common.any():
            span = intervals(np.sort(p0.position[p0.cutting]), common[np.argsort(p0.position[p0.cutting])])
            note = "means over the chips every stroke reaches: s = " + ", ".join(f"{a:.3g}..{b:.3g}" for a, b in span) + " m"
        else:
            note = "means over each stroke's own reachable chips (no span is reachable on every stroke)"
        ax.plot([], [], " ", label=note)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("impulse per chip F_imp [N s]")
    ax.set_xlim(0, p0.period * p0.cycles)
    ax.set_ylim(bottom=0)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.15), frameon=False)
    line = "" if p0.axis == (1.0, 0.0) and p0.height_axis == (0.0, 1.0) else f" (s along {_dir(p0.axis)}, height along {_dir(p0.height_axis)})"
    sub = (f"stroke s = {p0.x0:g}..{p0.x1:g} m{line} at {p0.speed:g} m/s, period {p0.period:g} s, "
           f"chip every {p0.chip_interval * 1e3:.3g} ms, {material_label(p0.workpiece_mass)}, policy {p0.policy.name}")
    ax.set_title(title + "\n" + "\n".join(textwrap.wrap(sub, 100)), fontsize=9)
    return save_figure(fig, path)


def _dir(d) -> str:
    d = np.asarray(d, float)
    if d.size == 2 and abs(d[1]) < 1e-12:
        return "+x" if d[0] > 0 else "-x"
    return "[" + ", ".join(f"{v:g}" for v in d) + "]"



def plot_dual_comparison(maps: dict, path, title: str) -> Path:
    """Rows: materials; columns: single arm, dual arm, their ratio.

    Parameters
    ----------
    maps : dict of (str, str) to ImpulseMap
        Maps keyed (material, ``"single"`` or ``"dual"``), material ``"soft"`` or ``"hard"``.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.
    title : str
        The figure title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    mats = [m for m in ("soft", "hard") if (m, "single") in maps]
    fig = Figure(figsize=(12.5, 4.6 * len(mats)))
    axes = fig.subplots(len(mats), 3, squeeze=False)
    for r, mat in enumerate(mats):
        s, d = maps[(mat, "single")], maps[(mat, "dual")]
        vmax = np.nanmax(d.impulse)
        vmin = np.nanmin(s.impulse)
        for c, (label, Z, cmap, lo, hi, unit) in enumerate((
            ("single arm", s.impulse, "viridis", vmin, vmax, "F_imp [N s]"),
            ("dual arm", d.impulse, "viridis", vmin, vmax, "F_imp [N s]"),
            ("dual / single", d.impulse / s.impulse, "magma", None, None, "ratio [-]"),
        )):
            ax = axes[r, c]
            ax.set_facecolor(UNREACHABLE)
            pc = ax.pcolormesh(s.x, s.y, np.ma.masked_invalid(Z), shading="nearest", cmap=cmap, vmin=lo, vmax=hi)
            fig.colorbar(pc, ax=ax).set_label(unit)
            ax.set_aspect("equal")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.axhline(0, color="w", lw=0.6, ls="--")
            ax.set_title(f"{label}, {material_label(mat)}", fontsize=9)
    fig.suptitle(title + "\n(grey: not reached by both)", fontsize=10)
    return save_figure(fig, path)
