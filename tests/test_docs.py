"""The documentation builds with no warning, every example on its pages runs (docs/_ext/ikexec.py),
and the built site works offline: in headless Chromium with every request off the build's own
files refused, the equations typeset, the command reference is a reference (not raw reST) with
one entry per option of the parser, and every image loads."""

from __future__ import annotations

import argparse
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
CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built once, warnings as errors: (html folder, sphinx's stderr, return code)."""
    tmp = tmp_path_factory.mktemp("docs")
    out = tmp / "html"
    p = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html", "-d", str(tmp / "doctrees"), str(DOCS), str(out)],
        capture_output=True, text=True, timeout=600,
    )
    return out, p.stderr, p.returncode


def test_docs_build_without_warnings(site):
    out, stderr, rc = site
    assert rc == 0, stderr[-6000:]
    assert stderr.strip() == "", stderr[-6000:]
    # the pages the issue asks for are there, with their executed output
    for page in ("index", "math", "cli", "api/index", "guide/paper", "guide/c_controller", "guide/security"):
        assert (out / f"{page}.html").is_file(), page
    c_page = (out / "guide" / "c_controller.html").read_text()
    assert "ticks 500, peak impulse" in c_page
    assert (out / "_static" / "mathjax" / "tex-chtml.js").is_file()
    for html in out.rglob("*.html"):
        text = html.read_text()
        assert "cdn.jsdelivr" not in text and "mathjax@" not in text, f"{html.relative_to(out)} loads MathJax from a CDN"


def _expected_options() -> dict[str, list[list[str]]]:
    """Per program ("impulsekit", "impulsekit map", ...), the parser's documented arguments, each
    as the strings its entry must show (option strings, or the positional's name)."""
    from impulsekit.cli import build_parser

    def args(parser):
        out = []
        for a in parser._actions:
            if isinstance(a, argparse._SubParsersAction | argparse._HelpAction) or a.help == argparse.SUPPRESS:
                continue
            out.append(list(a.option_strings) or [a.metavar or a.dest])
        return out

    parser = build_parser()
    want = {parser.prog: args(parser)}
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    seen = set()
    for name, p in sub.choices.items():
        if id(p) not in seen:
            seen.add(id(p))
            want[f"{parser.prog} {name}"] = args(p)
    return want


# the command reference as the reader sees it: per section (the top-level one is the page's), its
# heading and the text of each option entry's signature
_CLI_JS = """() => [...document.querySelectorAll('main section')].map(s => ({
  id: s.id, title: s.querySelector('h1, h2').innerText.replace(/#$/, '').trim(),
  options: [...s.querySelectorAll(':scope > dl.std.option > dt')].map(dt => dt.innerText.replace(/#$/, '').trim())}))"""
_IMAGES_JS = """() => [...document.images].map(i => ({src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0}))"""


def test_site_works_offline_in_chromium(site):
    """Math, the command reference and every image, read in headless Chromium with the network refused."""
    out, stderr, rc = site
    if rc != 0:
        pytest.skip("the build failed (test_docs_build_without_warnings says why)")
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} missing (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    with_images = [p for p in sorted(out.rglob("*.html")) if "<img" in p.read_text()]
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

            page.goto((out / "cli.html").as_uri())
            cli_text = page.evaluate("document.querySelector('main').innerText")
            sections = page.evaluate(_CLI_JS)

            images = {}
            for html in with_images:
                page.goto(html.as_uri(), wait_until="load")
                images[str(html.relative_to(out))] = page.evaluate(_IMAGES_JS)
        finally:
            ctx.close()

    assert rendered >= 20 and not raw, (rendered, raw)

    assert ".. option::" not in cli_text and ".. program::" not in cli_text and ".. code-block::" not in cli_text
    assert "generated/<model>/" in cli_text  # argparse's <model> is text, not swallowed as an HTML tag
    assert "usage: impulsekit derive [-h] [--out DIR]" in cli_text  # usage blocks kept verbatim
    by_title = {s["title"]: s["options"] for s in sections}
    by_title["impulsekit"] = next(s["options"] for s in sections if s["id"] == "command-reference")
    for prog, args in _expected_options().items():
        shown = by_title.get(prog)
        assert shown is not None, f"cli.html has no section for {prog!r}"
        assert len(shown) == len(args), (prog, shown, args)
        for strings, entry in zip(args, shown):
            assert all(s in entry for s in strings), (prog, strings, entry)

    broken = {page: [i["src"] for i in imgs if not i["ok"]] for page, imgs in images.items()}
    assert not any(broken.values()), broken
    assert not outside, f"requests left the machine: {outside}"
