"""Figure of an experiment: measured and modelled impulse profiles (paper Figs. 9b/9c, 10b/10c).

Imported only by what draws; like :mod:`impulsekit.plotting.figures` it draws on ``Figure`` objects
and never touches pyplot or the backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from impulsekit.experiment import ExperimentResult, title
from impulsekit.plotting.figures import save_figure


def _steps(edges: np.ndarray, values: np.ndarray):
    """x, y of a step curve holding values[k] over [edges[k], edges[k+1]] (NaN breaks it)."""
    x = np.repeat(edges, 2)[1:-1]
    y = np.repeat(values, 2)
    return x, y


def plot_experiment(res: ExperimentResult, path, title_text: str | None = None) -> Path:
    """The measured impulse profile of an experiment against the model's, in two panels.

    (a) the measured windowed impulse over the record with the model at the identified (and
    nominal) effective mass; (b) every analysed stroke over one period, measured against model.

    Parameters
    ----------
    res : ExperimentResult
        The analysed experiment (:func:`~impulsekit.experiment.analyse.analyse_experiment`).
    path : str or os.PathLike
        The figure file (PNG, reproducible bytes); its folder is made.
    title_text : str, optional
        The title's first lines; default the result's title and the record's kind.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    w_ms = res.window * 1e3
    ls = res.least_squares
    fig = Figure(figsize=(9.0, 7.4))
    ax, bx = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1.0, 1.0]})
    e, m = res.edges, res.measured
    # (a) the whole record
    ax.plot(*_steps(e, m), "-", color="0.35", lw=0.8, label=f"{res.record.kind}, {w_ms:g} ms windows")
    mod = np.where(res.analysed, res.model_windows, np.nan)
    ax.plot(*_steps(e, mod), "-", color="C3", lw=1.4, label=f"model, identified M_c = {ls.mass:.4g} kg")
    if res.model_nominal is not None:
        nom = np.where(res.analysed, res.model_nominal, np.nan)
        ax.plot(*_steps(e, nom), "--", color="C0", lw=1.2, label=f"model, nominal M_c = {res.comparison['nominal']['mass']:.3g} kg")
    if res.bias is not None:
        ax.axvspan(*res.bias.interval, color="C2", alpha=0.12, lw=0, label="quiet interval (sensor offset)")
    for g0, g1 in res.gaps:
        ax.axvspan(g0, g1, color="k", alpha=0.25, lw=0)
    s = res.stroke
    for c in range(s.cycles):
        t0 = s.start + c * s.period
        ax.axvspan(t0, t0 + s.cut_duration, color="C1", alpha=0.08, lw=0, label="cutting stroke" if c == 0 else None)
    ax.set_xlim(e[0], e[-1])
    top = float(np.nanmax(np.r_[m[np.isfinite(m)], mod[np.isfinite(mod)]])) if np.isfinite(m).any() else 1.0
    ax.set_ylim(top=1.45 * top)  # room for the legend above the profile
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"impulse per {w_ms:g} ms window [N s]")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7.5, loc="upper center", ncol=3)
    ax.set_title("(a) impulse profile over the record", fontsize=9)
    # (b) one period: every analysed stroke on top of each other
    phase = res.centres - s.start - s.period * res.stroke_index
    sel = res.analysed & np.isfinite(m)
    for c in range(s.cycles):
        rows = sel & (res.stroke_index == c)
        bx.plot(phase[rows], m[rows], ".", ms=3, alpha=0.6, label=f"{res.record.kind}, stroke {c + 1}")
    one = res.analysed & (res.stroke_index == 0)
    pe = np.r_[res.edges[:-1][one], res.edges[1:][one][-1:]] - s.start
    bx.plot(*_steps(pe, res.model_windows[one]), "-", color="C3", lw=1.6, label=f"model, identified M_c = {ls.mass:.4g} +- {ls.std:.2g} kg")
    if res.model_nominal is not None:
        bx.plot(*_steps(pe, res.model_nominal[one]), "--", color="C0", lw=1.3,
                label=f"model, nominal M_c = {res.comparison['nominal']['mass']:.3g} kg")
    c = res.comparison["identified"]
    txt = [f"rms model - {res.record.kind}: {c['rms_error']:.2g} N s ({c['relative_rms_error']:.1%})"]
    if res.direct is not None:
        txt.append(f"eqs. (8)-(9): {res.direct.mass:.4g} kg; corrected for the arm: {res.direct_corrected.mass:.4g} kg")
    bx.text(0.99, 0.5, "\n".join(txt), transform=bx.transAxes, ha="right", va="center", fontsize=8, bbox=dict(fc="w", ec="0.8", alpha=0.9))
    bx.set_xlim(0, s.period)
    bx.set_ylim(bottom=min(0.0, float(np.nanmin(m[sel])) * 1.1) if sel.any() else 0.0)
    bx.set_xlabel("time since the start of the stroke [s]")
    bx.set_ylabel(f"impulse per {w_ms:g} ms window [N s]")
    bx.grid(True, lw=0.3)
    bx.legend(fontsize=7.5, loc="upper right")
    bx.set_title(f"(b) one period: cut {s.x0:g} -> {s.x1:g} m in {s.cut_duration:g} s, return without cutting", fontsize=9)
    fig.suptitle((title_text or f"{title(res)}\n{res.record.kind} vs model impulse profile") +
                 f"\n{s.speed:g} m/s, period {s.period:g} s, chip every {res.chip_interval * 1e3:.3g} ms "
                 f"({res.chips_per_window:.3g} per window), file {Path(res.record.source).name}", fontsize=9.5)
    fig.tight_layout()
    return save_figure(fig, path)
