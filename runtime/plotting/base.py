"""What every figure module shares: the grey of unreachable points, the reproducible PNG writer and
round scale factors. Imports nothing else of the package."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from impulsekit.core.errors import InputError

UNREACHABLE = "#d9d9d9"


DPI = 110


def check_figure_name(path, what: str) -> Path:
    """Refuse a figure file name matplotlib cannot write (it picks the format by the suffix).

    Parameters
    ----------
    path : str or pathlib.Path
        The figure's file.
    what : str
        Where the name came from, for the message (``"--plot"``).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        The suffix is not one of matplotlib's formats (e.g. ``.txt``), or there is none.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    p = Path(path)
    formats = sorted(FigureCanvasAgg.get_supported_filetypes())
    if p.suffix.lstrip(".").lower() not in formats:
        raise InputError(f"{what} {p}: expected a figure file ending in one of .{', .'.join(formats)}, got {p.suffix or 'no suffix'!r}")
    return p


def save_figure(fig, path) -> Path:
    """Write ``fig`` to ``path`` (its folder made if needed): a PNG with reproducible bytes, or any other matplotlib format.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or pathlib.Path
        The file; ``.png`` gets fixed metadata and one draw at :data:`DPI`.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # mplot3d pads ragged polygon arrays with NaN and projects them with np.dot; on some
    # OpenBLAS kernels that raises the overflow or invalid flag for the padding, which numpy turns
    # into a RuntimeWarning (seen on one CPU kernel, not another). The drawn pixels are the same.
    with np.errstate(over="ignore", invalid="ignore"):
        return _draw(fig, path)


def _draw(fig, path: Path) -> Path:
    if not str(path).endswith(".png"):
        fig.savefig(path, dpi=DPI, bbox_inches="tight")
        return path
    # bbox_inches="tight" would lay the whole figure out once (a draw with rendering disabled)
    # before the real draw; the tight box measured on an Agg renderer at the output dpi is the
    # same box, and the PNG then costs one draw
    from matplotlib import rcParams
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(DPI)
    bbox = fig.get_tightbbox(canvas.get_renderer()).padded(rcParams["savefig.pad_inches"])
    # fixed metadata keeps the PNG bytes reproducible
    fig.savefig(path, dpi=DPI, bbox_inches=bbox, metadata={"Software": "impulsekit", "Creation Time": None})
    return path


def nice_scale(value: float, target: float) -> float:
    """The largest of 1, 2, 5 x 10^k (at most 1) that brings ``value`` within ``target``.

    Parameters
    ----------
    value : float
        The size to scale (a curve's largest radius, say).
    target : float
        The size it must not exceed once scaled.

    Returns
    -------
    float
        The factor; 1.0 when ``value`` is already within ``target`` (or not finite, or ``target <= 0``).
    """
    if not (np.isfinite(value) and value > target > 0):
        return 1.0
    k = np.floor(np.log10(target / value))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k * value <= target:
            return float(m * 10**k)
    return float(10 ** (k - 1))
