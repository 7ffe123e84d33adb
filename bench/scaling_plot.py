"""The scaling benchmark's figure: one log-log panel per measured quantity against joints.

Drawn from the rows of bench/bench_scaling.py (see bench/scaling_report.py for their shape), with
the targets of issue 14 drawn where the issue sets one: the derive's slope 2.5 from the 6-joint
point and its 60 s at 30 joints, `make`'s 10 s at 7 and 60 s at 12 joints (and the slope between
them), the direct CasADi build as the bound on instructions and C time (x1.1), and Pinocchio's C++
time divided by the required speed-up (4x at 6-7, 1.5x at 12-20 joints). A stage that ran out of
time is an upward triangle at its time limit.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scaling_report import ratio, value

TARGET = dict(color="tab:red", lw=1.2, ls="--", alpha=0.8)


def _series(rows: list[dict], key: str) -> tuple[list[int], list[float]]:
    pts = [(r["n"], value(r, key)) for r in sorted(rows, key=lambda r: r["n"])]
    pts = [(n, v) for n, v in pts if v is not None and v > 0]
    return [n for n, _ in pts], [v for _, v in pts]


def _timeouts(ax, rows: list[dict], stage: str, color: str) -> None:
    """Stages past their time limit: an upward triangle at the limit, labelled."""
    for r in rows:
        st = r.get(stage) or {}
        if st.get("status") == "timeout":
            ax.plot([r["n"]], [st["limit_s"]], marker="^", color=color, ls="none", ms=8)
            ax.annotate(f"> {st['limit_s']:g} s", (r["n"], st["limit_s"]), textcoords="offset points", xytext=(-10, 6), fontsize=7)


def _slope(ax, n0: float, y0: float, p: float, n1: float, label: str) -> None:
    ns = np.array([n0, n1])
    ax.plot(ns, y0 * (ns / n0) ** p, label=label, **TARGET)


def _line(ax, rows, key, label, style="o-", **kw) -> tuple[list[int], list[float]]:
    ns, ys = _series(rows, key)
    if ns:
        ax.plot(ns, ys, style, label=label, ms=4, **kw)
    return ns, ys


def _derive(ax, rows, nmax) -> None:
    ns, ys = _line(ax, rows, "derive_s", "derive (in process)")
    if 6 in ns:
        _slope(ax, 6, ys[ns.index(6)], 2.5, max(nmax, 30), "target slope 2.5 from 6 joints")
    ax.plot([30], [60], "x", color="tab:red", ms=9, mew=2, label="target: <= 60 s at 30")
    _timeouts(ax, rows, "derive", "tab:blue")
    ax.set_ylabel("s")


def _make(ax, rows, nmax) -> None:
    _line(ax, rows, "make_s", "make -j2")
    p = np.log(60 / 10) / np.log(12 / 7)
    _slope(ax, 7, 10.0, p, 12, f"targets 10 s at 7, 60 s at 12 (slope {p:.1f})")
    ax.plot([7, 12], [10, 60], "x", color="tab:red", ms=9, mew=2)
    _timeouts(ax, rows, "make", "tab:blue")
    ax.set_ylabel("s")


def _instructions(ax, rows, nmax) -> None:
    _line(ax, rows, "ours_instr", "ours")
    _line(ax, rows, "direct_instr", "target: <= direct SX (CRBA + LDL^T)", "s--", color="tab:red")
    _line(ax, rows, "direct_sum_instr", "direct SX, sum over bodies", "d:", color="grey")
    ns, ys = _series(rows, "ours_instr")
    if ns:
        _slope(ax, ns[0], ys[0], 1.0, nmax, None)
        ax.lines[-1].set(color="grey", ls=":", label="slope 1 (O(n)), guide")


def _c_time(ax, rows, nmax) -> None:
    _line(ax, rows, "ours_ns", "ours")
    ns, ys = _line(ax, rows, "direct_ns", "direct SX (CRBA)", "s-")
    _line(ax, rows, "direct_sum_ns", "direct SX, sum over bodies", "d:", color="grey")
    _line(ax, rows, "pin_ns", "Pinocchio C++", "^-")
    if ns:
        ax.plot(ns, [1.1 * y for y in ys], label="target: <= 1.1 x direct", **TARGET)
    for lo, hi, k in ((6, 7, 4.0), (12, 20, 1.5)):
        pn, py = _series([r for r in rows if lo <= r["n"] <= hi], "pin_ns")
        if pn:
            ax.plot(pn, [y / k for y in py], color="tab:purple", lw=2, ls=":", label=f"target: <= Pinocchio / {k:g} ({lo}-{hi})")
    ax.set_ylabel("ns per impulse")


def _ratios(ax, rows, nmax) -> None:
    srt = sorted(rows, key=lambda r: r["n"])
    for num, den, label, style in (("ours_ns", "direct_ns", "C time ours / direct", "o-"), ("pin_ns", "ours_ns", "Pinocchio / ours", "^-")):
        pts = [(r["n"], ratio(r, num, den)) for r in srt]
        pts = [(n, x) for n, x in pts if x is not None]
        if pts:
            ax.plot(*zip(*pts, strict=True), style, ms=4, label=label)
    ax.plot([3, 20], [1.1, 1.1], label="target: ours / direct <= 1.1 (3-20)", **TARGET)
    ax.plot([6, 7], [4, 4], color="tab:purple", lw=2, ls=":", label="target: Pinocchio / ours >= 4 (6-7)")
    ax.plot([12, 20], [1.5, 1.5], color="tab:purple", lw=2, ls="-.", label=">= 1.5 (12-20)")
    ys = [y for line in ax.get_lines() for y in line.get_ydata() if y > 0]
    ax.set_ylim(min([0.1, *ys]) / 1.5, max([30.0, *ys]) * 1.5)  # positive (log axis), room for the legend above the curves
    ax.set_ylabel("ratio")


def _plain(key: str, ylabel: str):
    def draw(ax, rows, nmax) -> None:
        _line(ax, rows, key, None)
        ax.set_ylabel(ylabel)

    return draw


PANELS = [
    ("derive wall time", _derive),
    ("derive peak RSS (no target below 60 joints)", _plain("rss_mb", "MB")),
    ("model folder size (no target)", _plain("model_mb", "MB")),
    ("C package lines (no target)", _plain("c_lines", "lines")),
    ("make of the C package", _make),
    ("impulse instructions", _instructions),
    ("C time per impulse", _c_time),
    ("ratios", _ratios),
]


def plot(rows: list[dict], path: Path, title: str) -> Path:
    """Write the scaling figure (PNG, 2 x 4 log-log panels against joints).

    Parameters
    ----------
    rows : list of dict
        The measured rows (bench/scaling_rows.json's ``rows``).
    path : pathlib.Path
        The PNG to write.
    title : str
        The figure's title (what was run, when).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, NullFormatter

    nmax = max([r["n"] for r in rows] + [12])
    ticks = sorted({r["n"] for r in rows} | {3, 6, 7, 9, 12, 15, 20, 30})
    plain = FuncFormatter(lambda v, _: f"{v:g}" if v < 1e5 else f"{v / 1e6:g}M")
    # minor ticks labelled at 2 and 5 times a power of ten only (all eight crowd a decade)
    some = FuncFormatter(lambda v, _: plain(v) if v > 0 and round(v / 10 ** math.floor(math.log10(v))) in (2, 5) else "")
    fig, axes = plt.subplots(2, 4, figsize=(18, 8.5))
    for ax, (name, draw) in zip(axes.flat, PANELS, strict=True):
        draw(ax, rows, nmax)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(ticks, [str(t) for t in ticks])
        ax.set_xlim(ticks[0] * 0.9, ticks[-1] * 1.1)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(some)
        ax.tick_params(axis="y", which="minor", labelsize=6)
        ax.set_xlabel("joints")
        ax.set_title(name, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper left", framealpha=0.6)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
