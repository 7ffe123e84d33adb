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
