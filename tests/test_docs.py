"""The documentation builds with no warning, every example on its pages runs (docs/_ext/ikexec.py),
and the built site works offline: in headless Chromium with every request off the build's own
files refused, the equations typeset, the command reference is a reference (not raw reST) with
one entry per option of the parser, and every image loads."""

from __future__ import annotations

import argparse
import json
import os
import re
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
    for page in ("index", "math", "cli", "api/index", "guide/paper", "guide/c_controller", "guide/security", "guide/index", "quickstart",
                 "spec", "guide/viewer", "glossary", "validation", "changelog", "cite", "gallery", "reference", "about"):
        assert (out / f"{page}.html").is_file(), page
    # internal modules (conf.py's INTERNAL_MODULES) are not in the public API reference, nor in its search
    internal = ("impulsekit.core.atomic", "impulsekit.sweep.lifeline")
    for mod in internal:
        assert not (out / "api" / "generated" / f"{mod}.html").exists(), mod
    search = (out / "searchindex.js").read_text()
    assert not [m for m in internal if f'"{m}"' in search], "an internal module is in the search index"
    assert (out / "api" / "generated" / "impulsekit.sweep.run.html").is_file()  # ... their public siblings are
    # a re-exported name is documented once, on the page of the module that defines it: the package
    # page links there (conf.py's REEXPORTS) instead of documenting it again under its own name
    python = _python_objects(search)
    assert "impulsekit.optimize.posture_optimizer.PostureOptimizer.solve" in python
    assert "impulsekit.optimize.PostureOptimizer" not in python and "impulsekit.optimize.InputError" not in python
    assert not _documented_twice(python), _documented_twice(python)[:20]
    optimize_page = (out / "api" / "generated" / "impulsekit.optimize.html").read_text()
    assert 'href="impulsekit.optimize.posture_optimizer.html#impulsekit.optimize.posture_optimizer.PostureOptimizer"' in optimize_page
    maps_page = (out / "api" / "generated" / "impulsekit.studies.paper_maps.html").read_text()  # :class:`~impulsekit.analysis.ImpulseMap`
    assert 'href="impulsekit.analysis.maps.html#impulsekit.analysis.maps.ImpulseMap"' in maps_page  # a package path resolves at the home
    # the header: five short section titles, none hidden under a "More" dropdown
    index = (out / "index.html").read_text()
    header = index.split('class="bd-navbar-elements')[1].split("</ul>")[0]
    titles = [t.strip() for t in re.findall(r'class="nav-link[^"]*"[^>]*>\s*([^<]+?)\s*</a>', header)]
    assert titles[:5] == ["Quickstart", "Guide", "Gallery", "Reference", "About"], titles
    assert not re.search(r">\s*More\s*<", header)
    # guide pages have a sidebar listing the guide
    paper = (out / "guide" / "paper.html").read_text()
    sidebar = paper.split('class="bd-sidebar-primary')[1].split('class="bd-main')[0]
    assert all(f'href="{p}.html"' in sidebar for p in ("install", "own_arm", "sweeps", "viewer", "security")), sidebar[:3000]
    c_page = (out / "guide" / "c_controller.html").read_text()
    assert "ticks 500, peak impulse" in c_page
    assert (out / "_static" / "mathjax" / "tex-chtml.js").is_file()
    for html in out.rglob("*.html"):
        text = html.read_text()
        assert "cdn.jsdelivr" not in text and "mathjax@" not in text, f"{html.relative_to(out)} loads MathJax from a CDN"


def _python_objects(search: str) -> set[str]:
    """The full names of the Python objects in a built search index (searchindex.js)."""
    index = json.loads(search[search.index("(") + 1:search.rindex(")")])
    kinds = index["objtypes"]
    return {f"{prefix}.{e[4]}" if prefix else e[4] for prefix, entries in index["objects"].items() for e in entries
            if kinds[str(e[1])].startswith("py:") and kinds[str(e[1])] != "py:module"}


def _documented_twice(names: set[str]) -> list[tuple[str, str]]:
    """Pairs (package.X, package.sub.X): one object under a package's name and a submodule's (a re-export documented twice)."""
    by_tail: dict[str, list[str]] = {}
    for name in names:
        parts = name.split(".")
        for k in range(1, len(parts)):
            by_tail.setdefault(".".join(parts[k:]), []).append(".".join(parts[:k]))
    return sorted((f"{a}.{t}", f"{b}.{t}") for t, heads in by_tail.items() for a in heads for b in heads if b.startswith(a + "."))


def test_documented_twice_finds_a_re_export():
    names = {"impulsekit.optimize.Box", "impulsekit.optimize.regions.Box", "impulsekit.optimize.regions.Box.rows", "impulsekit.model.Model.evaluate",
             "impulsekit.backends.Backend.evaluate"}
    assert _documented_twice(names) == [("impulsekit.optimize.Box", "impulsekit.optimize.regions.Box")]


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
    assert "usage: impulsekit derive [-h] [--name NAME] [--out DIR]" in cli_text  # usage blocks kept verbatim
    by_title = {s["title"]: s["options"] for s in sections}
    by_title["impulsekit"] = next(s["options"] for s in sections if s["id"] == "command-reference")
    for prog, args in _expected_options().items():
        shown = by_title.get(prog)
        assert shown is not None, f"cli.html has no section for {prog!r}"
        assert len(shown) == len(args), (prog, shown, args)
        for strings, entry in zip(args, shown):
            assert all(s in entry for s in strings), (prog, strings, entry)

    assert "gallery.html" in images and len(images["gallery.html"]) >= 6, images.keys()
    broken = {page: [i["src"] for i in imgs if not i["ok"]] for page, imgs in images.items()}
    assert not any(broken.values()), broken
    assert not outside, f"requests left the machine: {outside}"


_FENCE = "```"
# two pages built together with the docs' own ikexec extension (no theme, no API: a second or two):
# index.md whose examples fail in every way (line numbers below count from its first line), and
# good.md whose blocks share names
_FAILING_PAGE = (
    f"# p\n\n{_FENCE}{{ik-python}}\n>>> 1 + 1\n2\n{_FENCE}\n\n{_FENCE}{{ik-python}}\n>>> from no_such_module import x\n{_FENCE}\n\n"
    f"{_FENCE}{{ik-python}}\n>>> x\n1\n{_FENCE}\n\n{_FENCE}{{ik-shell}}\n$ exit 3\n{_FENCE}\n\n"
    f"{_FENCE}{{ik-shell}}\n$ printf 'PNG' > drawn.png\n{_FENCE}\n\n{_FENCE}{{ik-image}} drawn.png\n:alt: a figure\n{_FENCE}\n\n"
    f"{_FENCE}{{ik-image}} never.png\n:alt: none\n{_FENCE}\n\n{_FENCE}{{toctree}}\ngood\n{_FENCE}\n")
_SHARING_PAGE = (f"# g\n\n{_FENCE}{{ik-python}}\n>>> base = 2\n{_FENCE}\n\n{_FENCE}{{ik-python}}\n"
                 f">>> best = {{k: base * k for k in range(3)}}\n>>> all(best[k] == 2 * k for k in best)\nTrue\n{_FENCE}\n")


@pytest.fixture(scope="module")
def tiny_site(tmp_path_factory) -> tuple[Path, list[str]]:
    """The two pages built once: (output folder, sphinx's warnings)."""
    tmp = tmp_path_factory.mktemp("tiny_site")
    src = tmp / "src"
    src.mkdir()
    (src / "conf.py").write_text(f"import sys\nsys.path.insert(0, {str(DOCS / '_ext')!r})\n"
                                 "extensions = ['myst_parser', 'ikexec']\nexclude_patterns = ['_build']\n")
    (src / "index.md").write_text(_FAILING_PAGE)
    (src / "good.md").write_text(_SHARING_PAGE)
    p = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html", str(src), str(tmp / "out")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode != 0  # index.md's examples fail
    return tmp / "out", p.stderr.split("WARNING: ")[1:]


def test_a_pages_examples_share_one_namespace(tiny_site):
    """Names of earlier blocks, and of the block itself, are seen inside a generator expression
    (doctest's one namespace per page), as the sweeps page's ``all(best[...] for reg in ...)`` needs."""
    _, warnings = tiny_site
    assert not [w for w in warnings if w.startswith("good.md")], warnings


def test_a_failing_example_names_its_page_and_block(tiny_site):
    """Each failure names the page and the block; a block after a failed one points at it; an
    ik-image shows the file an example wrote (copied into _images/) and warns when there is none."""
    out, warnings = tiny_site
    assert len(warnings) == 4, warnings
    first, second, shell, image = warnings
    assert first.startswith("index.md, ik-python block 2 (line 8): ik-python example failed") and "no_such_module" in first, first
    assert second.startswith("index.md, ik-python block 3 (line 12):") and "NameError" in second, second
    assert "an earlier block of this page failed first: index.md, ik-python block 2 (line 8)" in second, second
    assert shell.startswith("index.md, ik-shell block 1 (line 17): ik-shell: 'exit 3' exited with 3"), shell
    assert image.startswith("index.md, ik-image block 2 (line 29): ik-image: index's examples wrote no never.png"), image
    html = (out / "index.html").read_text()
    assert '<img src="_images/ik_index__drawn.png" alt="a figure"' in html
    assert (out / "_images" / "ik_index__drawn.png").read_bytes() == b"PNG"


def _requirement_closure(requirements: list[str]) -> set[str]:
    """Every distribution (normalised name) that installing ``requirements`` brings in, read from
    the installed metadata (markers evaluated, extras followed)."""
    import importlib.metadata as md

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    seen: set[tuple[str, str]] = set()
    todo = [(Requirement(r), "") for r in requirements]
    names: set[str] = set()
    while todo:
        req, via_extra = todo.pop()
        if req.marker is not None and not req.marker.evaluate({"extra": via_extra}):
            continue
        name = canonicalize_name(req.name)
        names.add(name)
        for extra in [""] + sorted(req.extras):
            if (name, extra) in seen:
                continue
            seen.add((name, extra))
            try:
                requires = md.distribution(req.name).requires or []
            except md.PackageNotFoundError:
                continue  # reported by the caller: its modules map to no distribution
            todo += [(Requirement(r), extra) for r in requires]
    return names


def test_the_docs_extra_provides_every_module_the_build_imports():
    """``pip install -e '.[docs]'`` builds the docs: every module the pages' examples, the
    extensions (docs/_ext, conf.py's ``extensions`` and theme) import comes from a distribution
    that the project's requirements plus its ``docs`` extra install. (Checked once against a venv
    made with only that extra, which then built with -W; this is the cheap guard that keeps it so.)"""
    import importlib.metadata as md
    import re
    import runpy
    import tomllib

    from packaging.utils import canonicalize_name

    project = tomllib.loads((DOCS.parent / "pyproject.toml").read_text())["project"]
    closure = _requirement_closure(project["dependencies"] + project["optional-dependencies"]["docs"]) | {"impulsekit"}
    conf = runpy.run_path(str(DOCS / "conf.py"))
    modules = {e.split(".")[0] for e in conf["extensions"]} | {conf["html_theme"]}
    statement = r"(?:from\s+([A-Za-z_]\w*)[\w.]*\s+import\b|import\s+([A-Za-z_]\w*))"
    in_python = re.compile(r"^\s*" + statement, re.M)  # docs/_ext, conf.py
    in_pages = re.compile(r"^\s*(?:>>>|\.\.\.)\s*" + statement, re.M)  # the pages' examples
    for f in DOCS.rglob("*"):
        if f.suffix in (".md", ".rst", ".py") and "_build" not in f.parts:
            found = (in_python if f.suffix == ".py" else in_pages).findall(f.read_text())
            modules |= {a or b for a, b in found}
    local = {p.stem for p in (DOCS / "_ext").glob("*.py")}
    owners = md.packages_distributions()
    missing = {}
    for mod in sorted(modules - local - set(sys.stdlib_module_names)):
        dists = {canonicalize_name(d) for d in owners.get(mod, [])}
        if not dists & closure:
            missing[mod] = sorted(dists) or "no installed distribution"
    assert not missing, f"the docs import these, which the docs extra does not install: {missing}"
