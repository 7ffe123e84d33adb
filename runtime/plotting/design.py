"""The tornado chart of a sensitivity: each parameter's relative sensitivity (p/F) dF/dp as a horizontal bar."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from impulsekit.design.sensitivity import Sensitivity
from impulsekit.plotting.base import check_figure_name, save_figure


def plot_tornado(s: Sensitivity, path, title: str) -> Path:
    """Horizontal bars of (p/F) dF/dp, largest |value| on top; with the fixed-posture values beside a re-optimised one.

    Parameters
    ----------
    s : Sensitivity
        The sensitivity.
    path : str or path-like
        The PNG to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import matplotlib.pyplot as plt

    path = check_figure_name(path, "--figure")
    order = np.argsort(np.abs(s.relative))
    y = np.arange(len(order))
    fig, ax = plt.subplots(figsize=(6.4, 1.2 + 0.5 * len(order)))
    h = 0.38 if s.fixed_gradient is not None else 0.7
    ax.barh(y + (h / 2 if s.fixed_gradient is not None else 0), s.relative[order], height=h, color="tab:blue",
            label="posture re-optimised" if s.fixed_gradient is not None else s.mode)
    if s.fixed_gradient is not None:
        ax.barh(y - h / 2, (s.fixed_gradient * s.params / s.impulse)[order], height=h, color="tab:gray", label="posture fixed")
    ax.axvline(0, color="k", lw=0.8)
    ax.set_yticks(y, [f"{s.names[k]} = {s.params[k]:.4g} {s.units[k]}" for k in order])
    ax.set_xlabel("relative sensitivity (p / F) dF/dp  (1 % change of p gives this many % of F_imp)")
    ax.set_title(f"{title}\nF_imp = {s.impulse:.4g} N s", fontsize=10)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)
