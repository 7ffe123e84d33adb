"""Figures of maps, impulse geometry and stroke profiles. Imported only by what draws.

Every figure is a ``matplotlib.figure.Figure`` written with ``savefig``: no pyplot, no global
figure state, and the backend a user selected stays as it was.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from impulsekit.analysis import ImpulseGeometry, ImpulseMap, StrokeProfile, material_label
from matplotlib.figure import Figure

UNREACHABLE = "#d9d9d9"


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # fixed metadata keeps the PNG bytes reproducible
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": "impulsekit", "Creation Time": None} if str(path).endswith(".png") else None)
    return path


def draw_arm(ax, model, q, color="k", label=None, alpha=1.0) -> None:
    """Each chain as a polyline base -> joints (-> contact point on the contact chain), x-y.

    ``q`` is the posture (independent joints); for a closed chain every joint is also
    accepted (an assembled posture of ``model.n_joints`` values).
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


def plot_map(mp: ImpulseMap, path, region: str = "all", title: str | None = None, model=None, mark=None) -> Path:
    """Heat map of F_imp over the grid; unreachable points grey. ``mark``: (x, y, label) points."""
    sel = mp.region(region)
    rows = np.any(sel, axis=1)
    y = mp.y[rows]
    Z = np.where(sel & mp.reachable, mp.impulse, np.nan)[rows]
    fig = Figure(figsize=(5.2, 5.2 * max(0.45, (y[-1] - y[0]) / (mp.x[-1] - mp.x[0]) * 0.55)))
    ax = fig.subplots()
    ax.set_facecolor(UNREACHABLE)
    pc = ax.pcolormesh(mp.x, y, np.ma.masked_invalid(Z), shading="nearest", cmap="viridis")
    if np.isfinite(Z).any():
        cb = fig.colorbar(pc, ax=ax)
        cb.set_label("external impulse F_imp [N s]")
    else:
        ax.text(0.5, 0.5, "no point of this region is reachable\nunder the policy", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    for (px, py, lab) in mark or []:
        ax.plot(px, py, "r*", ms=12, mec="w")
        ax.annotate(lab, (px, py), textcoords="offset points", xytext=(6, 6), color="w", fontsize=8, weight="bold")
    reg = {"upper": "upper workspace (y > 0)", "lower": "lower workspace (y < 0)", "all": "test workspace"}[region]
    ax.set_title(title or f"{mp.model}: {material_label(mp.workpiece_mass)}, {reg}\n"
                 f"saw at {mp.speed:g} m/s along {_dir(mp.direction)}, posture policy: {mp.policy.name}", fontsize=9)
    ax.text(1.0, 1.0, "grey: unreachable", transform=ax.transAxes, fontsize=7, color="0.35", ha="right", va="bottom")
    return _save(fig, path)


def plot_map_surface(maps: list[tuple[str, ImpulseMap, str]], path, title: str) -> Path:
    """3-D surfaces of F_imp (the paper's style for Figs. 5, 6): one panel per (label, map, region)."""
    fig = Figure(figsize=(5.0 * len(maps), 4.4))
    vals = np.concatenate([m.impulse[m.region(r) & m.reachable] for _, m, r in maps])
    zmax = float(np.max(vals)) if vals.size else 1.0
    for k, (label, mp, region) in enumerate(maps):
        ax = fig.add_subplot(1, len(maps), k + 1, projection="3d")
        sel = mp.region(region)
        rows = np.any(sel, axis=1)
        X, Y = np.meshgrid(mp.x, mp.y[rows])
        Z = np.where((sel & mp.reachable)[rows], mp.impulse[rows], np.nan)
        if np.isfinite(Z).any():
            ax.plot_surface(X, Y, np.ma.masked_invalid(Z), cmap="viridis", vmin=0, vmax=zmax, linewidth=0, antialiased=True)
        else:
            ax.text2D(0.2, 0.5, "unreachable under the policy", transform=ax.transAxes)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("F_imp [N s]")
        ax.set_zlim(0, zmax * 1.05)
        ax.set_title(label, fontsize=9)
        ax.view_init(elev=28, azim=-125)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def plot_geometry(model, geoms: list[tuple[str, ImpulseGeometry]], path, title: str, saw_direction=(1.0, 0.0)) -> Path:
    """Normalised impact geometry (eq. 17/18), with the workpiece, and Walker's ellipsoid (eq. 15)."""
    if model.task_dim == 3:
        return _plot_geometry_3d(geoms, path, title)
    k = len(geoms)
    fig = Figure(figsize=(4.6 * k, 8.0))
    axes = fig.subplots(2, k, gridspec_kw={"height_ratios": [1.3, 0.7]})
    axes = np.atleast_2d(axes).reshape(2, k)
    # the belted ellipse of eq. (17) is unbounded towards singular directions: the view is
    # scaled to the bounded curves and the belt runs off it
    rmax = 2.2 * max(np.nanmax(g.normalized_workpiece) for _, g in geoms)
    wmax = max(np.nanmax(g.walker[np.isfinite(g.walker)]) for _, g in geoms)
    scale = 0.9 * rmax / wmax
    n = np.asarray(saw_direction, float) / np.linalg.norm(saw_direction)
    close = lambda r: np.r_[r, r[:1]]  # noqa: E731
    for c, (label, g) in enumerate(geoms):
        ax = axes[0, c]
        d = g.directions
        ax.plot(close(d[:, 0] * g.normalized), close(d[:, 1] * g.normalized), "-", color="C0", lw=2,
                label="normalised impact geometry, eq. (17): (1+e) / (n^T G I*^-1 G^T n)")
        ax.plot(close(d[:, 0] * g.normalized_workpiece), close(d[:, 1] * g.normalized_workpiece), "--", color="C3", lw=2,
                label=f"external impulse with the chip, eq. (18) + 1/M_c, {material_label(g.workpiece_mass)}")
        ax.plot(close(d[:, 0] * g.walker * scale), close(d[:, 1] * g.walker * scale), ":", color="C2", lw=1.5,
                label=f"Walker's dynamic impulse ellipsoid, eq. (15), scaled x{scale:.3g}")
        r = g.radius_along(n)
        ax.annotate("", xy=(n[0] * r["normalized_workpiece"], n[1] * r["normalized_workpiece"]), xytext=(0, 0),
                    arrowprops=dict(arrowstyle="->", color="k"))
        ax.text(0.02, 0.02, f"along the saw: {r['normalized_workpiece']:.3g} kg with the chip,\n{r['normalized']:.3g} kg without",
                transform=ax.transAxes, fontsize=8, bbox=dict(fc="w", ec="none", alpha=0.8))
        ax.set_xlim(-rmax, rmax)
        ax.set_ylim(-rmax, rmax)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.8", lw=0.5)
        ax.axvline(0, color="0.8", lw=0.5)
        ax.set_xlabel("n_x F_imp / |v| [N s per m/s]")
        ax.set_ylabel("n_y F_imp / |v| [N s per m/s]")
        ax.set_title(f"{label}\ncontact at ({g.contact_point[0]:.2f}, {g.contact_point[1]:.2f}) m", fontsize=9)
        axa = axes[1, c]
        draw_arm(axa, model, g.q)
        axa.set_aspect("equal")
        axa.set_xlabel("x [m]")
        axa.set_ylabel("y [m]")
        axa.grid(True, lw=0.3)
        axa.set_title(f"posture q = [{', '.join(f'{v:.2f}' for v in g.q)}] rad", fontsize=9)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", fontsize=8, ncol=1, frameon=False, bbox_to_anchor=(0.5, -0.06))
    lims = [(min(a.get_xlim()[0] for a in axes[1]), max(a.get_xlim()[1] for a in axes[1])),
            (min(a.get_ylim()[0] for a in axes[1]), max(a.get_ylim()[1] for a in axes[1]))]
    for a in axes[1]:
        a.set_xlim(*lims[0])
        a.set_ylim(*lims[1])
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def _plot_geometry_3d(geoms, path, title) -> Path:
    fig = Figure(figsize=(5 * len(geoms), 4.6))
    for k, (label, g) in enumerate(geoms):
        ax = fig.add_subplot(1, len(geoms), k + 1, projection="3d")
        for r, style, lab in ((g.normalized, "C0", "eq. (17)"), (g.normalized_workpiece, "C3", "with the chip")):
            p = g.directions * np.where(np.isfinite(r), r, np.nan)[:, None]
            ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=3, c=style, label=lab)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        ax.set_title(f"{label} [N s per m/s]", fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def plot_profiles(profiles: list[tuple[str, StrokeProfile, str]], path, title: str) -> Path:
    """Impulse of each chip over one sawing period (Fig. 9a): (label, profile, line style)."""
    fig = Figure(figsize=(7.5, 3.8))
    ax = fig.subplots()
    for label, p, style in profiles:
        ax.plot(p.time, p.impulse, style, lw=1.4, label=f"{label}: y = {p.height:g} m, mean {p.mean():.4g} N s")
    p0 = profiles[0][1]
    ax.set_xlabel("time [s]")
    ax.set_ylabel("impulse per chip F_imp [N s]")
    ax.set_xlim(0, p0.period * p0.cycles)
    ax.set_ylim(bottom=0)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(f"{title}\nstroke x {p0.x0:g}..{p0.x1:g} m at {p0.speed:g} m/s, period {p0.period:g} s, "
                 f"chip every {p0.chip_interval * 1e3:.3g} ms, {material_label(p0.workpiece_mass)}, policy {p0.policy.name}", fontsize=9)
    return _save(fig, path)


def _dir(d) -> str:
    d = np.asarray(d, float)
    if d.size == 2 and abs(d[1]) < 1e-12:
        return "+x" if d[0] > 0 else "-x"
    return "[" + ", ".join(f"{v:g}" for v in d) + "]"



def plot_dual_comparison(maps: dict, path, title: str) -> Path:
    """Rows: materials; columns: single arm, dual arm, their ratio (maps keyed (material, "single"|"dual"))."""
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
    return _save(fig, path)
