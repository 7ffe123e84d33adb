"""The documentation builds with no warning, and every example on its pages runs (docs/_ext/ikexec.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
pytest.importorskip("pydata_sphinx_theme")
pytest.importorskip("numpydoc")
pytest.importorskip("myst_parser")

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_docs_build_without_warnings(tmp_path):
    out = tmp_path / "html"
    p = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html", "-d", str(tmp_path / "doctrees"), str(DOCS), str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert p.returncode == 0, p.stderr[-6000:]
    assert p.stderr.strip() == "", p.stderr[-6000:]
    # the pages the issue asks for are there, with their executed output
    for page in ("index", "math", "cli", "api/index", "guide/paper", "guide/c_controller", "guide/security"):
        assert (out / f"{page}.html").is_file(), page
    c_page = (out / "guide" / "c_controller.html").read_text()
    assert "ticks 500, peak impulse" in c_page
    cli = (out / "cli.html").read_text()
    assert "impulsekit trajectory" in cli and "--knots" in cli
