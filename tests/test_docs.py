"""The documentation builds with no warning, and every example on its pages runs (docs/_ext/ikexec.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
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
    _math_renders_offline(out)


CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]


def _math_renders_offline(out: Path) -> None:
    """MathJax is part of the built site: no page loads a script from elsewhere, and in headless
    Chromium with every request off the build's own files refused, the math page typesets its
    equations (MathJax's output elements, no raw TeX left in the text)."""
    assert (out / "_static" / "mathjax" / "tex-chtml.js").is_file()
    for html in out.rglob("*.html"):
        text = html.read_text()
        assert "cdn.jsdelivr" not in text and "mathjax@" not in text, f"{html.relative_to(out)} loads MathJax from a CDN"
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} missing (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    outside: list[str] = []
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True, args=FLAGS)
        try:
            def route(r):
                if r.request.url.startswith("file://"):
                    r.continue_()
                else:  # the network, as behind a firewall
                    outside.append(r.request.url)
                    r.abort()

            ctx.route("**/*", route)
            page = ctx.new_page()
            page.goto((out / "math.html").as_uri())
            page.wait_for_function("document.querySelectorAll('mjx-container').length >= 20", timeout=30000)
            rendered = page.evaluate("document.querySelectorAll('mjx-container').length")
            raw = page.evaluate(r"(document.querySelector('main') || document.body).innerText.includes('\\[')")
        finally:
            ctx.close()
    assert rendered >= 20 and not raw, (rendered, raw)
    assert not [u for u in outside if "mathjax" in u.lower()], outside
