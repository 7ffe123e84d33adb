"""The figure of an optimised stroke (:class:`impulsekit.optimize.trajectory_result.TrajectoryResult`).

Four panels: the arm drawn along the stroke (planar models), joint angles, torques against
their effort limits, and contact speed and F_imp per chip against the constant-speed stroke.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from impulsekit.plotting.figures import draw_arm, save_figure


def plot_trajectory(model, res, path) -> Path:
    """Draw ``res`` into ``path`` (PNG); the PNG bytes are reproducible.

    Four panels: the arm along the stroke (planar models), the joint angles, the joint torques
    with their effort limits, and the contact speed with the chips' impulses.

    Parameters
    ----------
    model : Model
        The loaded model.
    res : TrajectoryResult
        The optimised stroke trajectory.
    path : str or os.PathLike
        The figure file (PNG); its folder is made.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig = Figure(figsize=(11, 8))
    axs = fig.subplots(2, 2)
    ax = axs[0, 0]
    if model.planar:
        K = res.x.size
        for i, k in enumerate(np.unique(np.linspace(0, K - 1, 6).round().astype(int))):
            draw_arm(ax, model, res.joints[k], color=f"C{i}", alpha=0.8, label=f"t = {res.time[k] * 1e3:.0f} ms")
        pts = model.contact_position(None if model.closed else res.joints[:, list(model.independent_index)],
                                     **({"joints": res.joints} if model.closed else {}))
        ax.plot(pts[:, 0], pts[:, 1], "k.", ms=3, label="contact at the knots")
        ax.set_aspect("equal")
        ax.set_xlabel("x, m")
        ax.set_ylabel("y, m")
        ax.legend(fontsize=7, loc="best")
    ax.set_title(f"{model.name}: stroke at y = {res.height:.3g} m ({res.objective} objective)")
    t = res.time * 1e3
    ax = axs[0, 1]
    for i, j in enumerate(model.independent):
        ax.plot(t, res.joints[:, model.independent_index[i]], label=j)
    ax.set_xlabel("time, ms")
    ax.set_ylabel("joint angle, rad")
    ax.set_title("joint angles")
    ax.legend(fontsize=8)
    ax = axs[1, 0]
    eff = np.asarray(res.limits["effort"], dtype=float)
    for i, j in enumerate(model.independent):
        ax.plot(t, res.tau[:, i], color=f"C{i}", label=j)
        if np.isfinite(eff[i]):
            ax.axhline(eff[i], color=f"C{i}", ls="--", lw=0.8)
            ax.axhline(-eff[i], color=f"C{i}", ls="--", lw=0.8)
    ax.set_xlabel("time, ms")
    ax.set_ylabel("torque, N m")
    ax.set_title("joint torques (dashed: effort limits)")
    ax.legend(fontsize=8)
    ax = axs[1, 1]
    ax.plot(res.x, res.speed, "C0-", label="contact speed (optimised)")
    cs = res.constant_speed
    if cs is not None and np.isfinite(cs.get("max_speed", np.nan)):
        ax.axhline(cs["max_speed"], color="C0", ls=":", label=f"constant-speed stroke, y = {cs['height']:.3g} m")
    ax.set_xlabel("x along the stroke, m")
    ax.set_ylabel("contact speed, m/s", color="C0")
    ax2 = ax.twinx()
    ax2.plot(res.chip_x, res.chip_impulse, "C3-", lw=1, label="F_imp per chip (optimised)")
    if cs is not None and np.isfinite(cs.get("impulse_per_chip_mean", np.nan)):
        ax2.axhline(cs["impulse_per_chip_mean"], color="C3", ls=":", label="F_imp per chip, constant speed (mean)")
    ax2.set_ylabel("F_imp per chip, N s", color="C3")
    ax2.set_ylim(bottom=0)
    ax.set_ylim(bottom=0)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="lower center")
    ax.set_title("contact speed and impulse per chip")
    fig.tight_layout()
    return save_figure(fig, path)
