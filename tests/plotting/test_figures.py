"""Plotting leaves the user's matplotlib backend alone: importing the figure modules and
drawing a figure never select one (only the command line does)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODULES = "import impulsekit.plotting.figures, impulsekit.plotting.optimize, impulsekit.plotting.experiment\n"


def _run(code: str, env_backend: str | None = None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    if env_backend:
        env["MPLBACKEND"] = env_backend
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env)


@pytest.mark.parametrize("how", ["use", "env"])
def test_importing_the_figure_modules_keeps_the_backend(how):
    select = "import matplotlib\nmatplotlib.use('svg')\n" if how == "use" else "import matplotlib\n"
    proc = _run(select + MODULES + "print(matplotlib.get_backend())", env_backend="svg" if how == "env" else None)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "svg"


def test_a_figure_is_written_under_the_users_backend(tmp_path):
    png = tmp_path / "map.png"
    code = ("import sys\nimport matplotlib\nmatplotlib.use('svg')\n" + MODULES +
            "import impulsekit as ik\nfrom impulsekit.analysis import grid, impulse_map\n"
            "mp = impulse_map(ik.load('human_arm'), grid(0.35, 0.65, 0.1), grid(-0.4, 0.4, 0.1), 'straight_wrist')\n"
            f"impulsekit.plotting.figures.plot_map(mp, {str(png)!r})\n"
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)")
    proc = _run(code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["svg", "False"]  # no pyplot: no global figure state either
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _figure_reaching_outside(kind: str):
    """A figure whose content extends past its canvas: a colour bar and a legend outside the axes (a
    map), or 3-D axes (the surfaces); the tight box must grow the canvas to hold them."""
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.0, 3.0))
    z = np.add.outer(np.linspace(0, 1, 7), np.linspace(0, 2, 9))
    if kind == "3d":
        ax = fig.add_subplot(1, 1, 1, projection="3d")
        X, Y = np.meshgrid(np.arange(9), np.arange(7))
        ax.plot_surface(X, Y, z, cmap="viridis", linewidth=0)
        ax.set_title("a surface")
    else:
        ax = fig.subplots()
        pc = ax.pcolormesh(np.arange(9), np.arange(7), z, shading="nearest")
        fig.colorbar(pc, cax=ax.inset_axes([1.04, 0.0, 0.05, 1.0])).set_label("F_imp [N s]")
        ax.plot([0, 8], [3, 3], "r-", label="a stroke drawn under the axes")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), frameon=False)
        ax.set_title("a map\nof two lines")
    return fig


@pytest.mark.parametrize("kind", ["map", "3d"])
def test_save_draws_a_figure_once_and_writes_the_tight_png(tmp_path, kind):
    """The one-draw save crops exactly as ``bbox_inches="tight"`` (the same PNG bytes) without its
    extra layout draw."""
    from impulsekit.plotting.base import DPI, save_figure

    ref = _figure_reaching_outside(kind)
    ref.savefig(tmp_path / "ref.png", dpi=DPI, bbox_inches="tight", metadata={"Software": "impulsekit", "Creation Time": None})
    fig = _figure_reaching_outside(kind)
    draws = []
    real = fig.draw
    fig.draw = lambda renderer: (draws.append(1), real(renderer))[1]
    save_figure(fig, tmp_path / "new.png")
    assert len(draws) == 1
    assert (tmp_path / "new.png").read_bytes() == (tmp_path / "ref.png").read_bytes()
