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


def plot_pareto(front, path, title: str, xlabel: str = "total mass, kg") -> Path:
    """Mean impulse at the optimum against the swept budget's value there: the Pareto front, each point labelled with its design.

    Parameters
    ----------
    front : list of ParetoPoint
        :func:`impulsekit.design.pareto.pareto_front`'s points.
    path : str or path-like
        The PNG to write.
    title : str
        The figure's title.
    xlabel : str, optional
        The swept quantity's axis label.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import matplotlib.pyplot as plt

    path = check_figure_name(path, "--figure")
    ok = [p for p in front if p.result is not None]
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    x = [p.result.total_mass if xlabel.startswith("total mass") else p.bound for p in ok]
    y = [p.result.objective for p in ok]
    ax.plot(x, y, "o-", color="tab:blue", label="optimum under the budget")
    last = None
    for xi, yi, p in zip(x, y, ok):
        label = ", ".join(f"{n} {v:.3g}" for n, v in zip(p.result.names, p.result.params))
        if label != last:  # a budget no longer active repeats the previous optimum: labelled once
            ax.annotate(label, (xi, yi), textcoords="offset points", xytext=(4, -10), fontsize=7)
        last = label
    bad = [p.bound for p in front if p.result is None]
    for k, b in enumerate(bad):
        ax.axvline(b, color="tab:red", lw=0.8, ls=":", label="no design meets this budget" if k == 0 else None)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("best mean F_imp over the task points, N s")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
