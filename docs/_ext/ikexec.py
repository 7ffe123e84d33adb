"""Executed examples for the impulsekit docs: the pages' code runs in every build.

Four directives, usable from MyST (```` ```{ik-python} ````) and reStructuredText:

``ik-python``
    A doctest (``>>>`` prompts and expected output) run with :mod:`doctest` (ELLIPSIS and
    NORMALIZE_WHITESPACE). The blocks of one page share one namespace, in page order.
``ik-shell``
    Shell lines (``$ impulsekit ...``), each run with ``bash -c`` in the page's scratch
    folder with the build's own ``impulsekit`` first on ``PATH``. Lines that follow a command
    are its expected output (ELLIPSIS allowed), checked; the page shows the actual output
    (``:lines: N`` keeps the first N lines). ``:returncode: N`` expects a status other than 0.
``ik-file``
    Writes its content to a file in the page's scratch folder (``{ik-file} name``) and shows
    it; ``:source: path`` copies a file (relative to the docs folder) instead, ``:hide:`` writes
    without showing.
``ik-image``
    Shows a PNG an example wrote (``{ik-image} maps/map.png``, or ``{ik-image} guide/paper:maps/map.png``
    from another page's scratch folder), copied into the site when the pages are written.

A failure (an exception, a wrong output, an unexpected status) is a Sphinx warning that names
the page, the block ("guide/sweeps.md, ik-python block 2 (line 50)") and, for a block after
one that failed, that first failure (whose names it may be missing), so ``-W`` fails the build. The scratch folder of a page is
``<outdir>/../_exec/<page>/``; the Python blocks run with it as the current directory.
"""

from __future__ import annotations

import doctest
import io
import os
import shutil
import subprocess
import sys
from contextlib import chdir
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive, directives
from sphinx.util import logging

logger = logging.getLogger(__name__)
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
TIMEOUT = 120  # s for one shell line


def _workdir(env) -> Path:
    """The page's scratch folder, emptied the first time the page uses it in a build."""
    done = env.temp_data.setdefault("ikexec_dirs", set())
    root = Path(env.app.outdir).parent / "_exec"
    d = root / env.docname.replace("/", "__")
    if env.docname not in done:
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        done.add(env.docname)
    return d


def _block(text: str, language: str, caption: str | None = None) -> nodes.Node:
    lit = nodes.literal_block(text, text)
    lit["language"] = language
    if not caption:
        return lit
    box = nodes.container("", literal_block=True, classes=["literal-block-wrapper"])
    box += nodes.caption(caption, "", nodes.Text(caption))
    box += lit
    return box


class _Base(Directive):
    has_content = True

    @property
    def env(self):
        return self.state.document.settings.env

    def block(self) -> str:
        """This block as a reader finds it: "guide/sweeps.md, ik-python block 2 (line 50)"."""
        env = self.env
        counts = env.temp_data.setdefault("ikexec_blocks", {})
        key = (env.docname, self.name)
        if getattr(self, "_number", None) is None:
            counts[key] = self._number = counts.get(key, 0) + 1
        return f"{env.doc2path(env.docname, False)}, {self.name} block {self._number} (line {self.lineno})"

    def fail(self, message: str) -> None:
        env = self.env
        failed = env.temp_data.setdefault("ikexec_failed", {})
        earlier = failed.get(env.docname)
        if earlier:  # the names this block reads may be missing because of that one
            message += f"\n(an earlier block of this page failed first: {earlier})"
        else:
            failed[env.docname] = self.block()
        logger.warning(f"{self.block()}: {message}", location=(env.docname, self.lineno), type="ikexec")


class PythonExample(_Base):
    """``ik-python``: a doctest run in the page's namespace."""

    def run(self):
        env = self.env
        self.block()  # numbered in page order
        text = "\n".join(self.content)
        names = env.temp_data.setdefault("ikexec_globs", {})
        globs = names.setdefault(env.docname, {"__name__": "__docs__"})
        try:
            test = doctest.DocTestParser().get_doctest(text, globs, env.docname, env.docname, self.lineno)
        except ValueError as exc:  # a malformed doctest
            self.fail(f"ik-python: {exc}")
            return [_block(text, "pycon")]
        out = io.StringIO()
        runner = doctest.DocTestRunner(optionflags=FLAGS, verbose=False)
        with chdir(_workdir(env)):
            runner.run(test, out=out.write, clear_globs=False)
        globs.update(test.globs)  # DocTest copies its globals: carry the names to the next block
        if runner.failures:
            self.fail("ik-python example failed:\n" + out.getvalue())
        return [_block(text, "pycon")]


class ShellExample(_Base):
    """``ik-shell``: command lines run in the page's scratch folder."""

    option_spec = {"returncode": directives.nonnegative_int, "lines": directives.nonnegative_int}

    def _commands(self) -> list[tuple[str, list[str]]]:
        cmds: list[tuple[str, list[str]]] = []
        for line in self.content:
            if line.startswith("$ "):
                cmds.append((line[2:], []))
            elif cmds:
                cmds[-1][1].append(line)
            elif line.strip():
                self.fail(f"ik-shell: output before the first '$ ' line: {line!r}")
        return cmds

    def run(self):
        env = self.env
        self.block()
        bindir = str(Path(sys.executable).parent)
        envvars = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""), MPLBACKEND="Agg", COLUMNS="100")
        want_rc = self.options.get("returncode", 0)
        shown: list[str] = []
        for cmd, expected in self._commands():
            try:
                p = subprocess.run(["bash", "-c", cmd], cwd=_workdir(env), env=envvars, capture_output=True, text=True, timeout=TIMEOUT)
            except subprocess.TimeoutExpired:
                self.fail(f"ik-shell: {cmd!r} did not finish within {TIMEOUT} s")
                continue
            got = (p.stdout + p.stderr).rstrip("\n")
            if p.returncode != want_rc:
                self.fail(f"ik-shell: {cmd!r} exited with {p.returncode}, expected {want_rc}:\n{got}")
            shown.append(f"$ {cmd}")
            if expected:
                want = "\n".join(expected).rstrip("\n") + "\n"
                if not doctest.OutputChecker().check_output(want, got + "\n", FLAGS):
                    self.fail(f"ik-shell: {cmd!r} printed\n{got}\nexpected\n{want}")
            if got:  # what the command printed, never the pattern it was checked against
                lines = got.splitlines()
                keep = self.options.get("lines")
                if keep is not None and len(lines) > keep:
                    lines = lines[:keep] + ["..."]
                shown.extend(lines)
        return [_block("\n".join(shown), "console")]


class FileExample(_Base):
    """``ik-file NAME``: a file written into the page's scratch folder and shown."""

    required_arguments = 1
    option_spec = {"source": directives.unchanged, "language": directives.unchanged, "hide": directives.flag}

    def run(self):
        env = self.env
        name = self.arguments[0]
        if "source" in self.options:
            src = Path(env.srcdir) / self.options["source"]
            env.note_dependency(str(src))
            text = src.read_text()
        else:
            text = "\n".join(self.content) + "\n"
        target = _workdir(env) / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)
        if "hide" in self.options:
            return []
        lang = self.options.get("language") or {".toml": "toml", ".c": "c", ".urdf": "xml", ".csv": "text"}.get(Path(name).suffix, "text")
        return [_block(text.rstrip("\n"), lang, caption=name)]


class ik_image(nodes.General, nodes.Element):
    """A figure drawn by a page's example, filled in once every page has run (``_place_images``)."""


class ImageExample(_Base):
    """``ik-image PATH``: a PNG that an example wrote, shown on the page.

    ``PATH`` is in this page's scratch folder, or ``page:PATH`` in another page's (the gallery
    shows the figures the guide's commands draw). The image is copied into the site's
    ``_images/`` when the pages are written, after every page's examples have run; a missing
    file is a warning naming the page and block. ``:alt:`` is required: what the figure shows.
    """

    required_arguments = 1
    option_spec = {"alt": directives.unchanged_required, "caption": directives.unchanged, "width": directives.unchanged}

    def run(self):
        env = self.env
        self.block()
        ref = self.arguments[0]
        page, _, rel = ref.rpartition(":")
        node = ik_image(page=page or env.docname, path=rel, alt=self.options.get("alt", ""), caption=self.options.get("caption", ""),
                        width=self.options.get("width", "100%"), where=self.block(), lineno=self.lineno)
        if not node["alt"]:
            self.fail("ik-image: an :alt: text saying what the figure shows is required")
        return [node]


def _place_images(app, doctree, docname):
    """Each ``ik-image`` becomes an ``<img>`` of a copy in ``_images/`` (or a warning, if the example drew nothing)."""
    import html

    root = Path(app.outdir).parent / "_exec"
    for node in list(doctree.findall(ik_image)):
        src = root / node["page"].replace("/", "__") / node["path"]
        if not src.is_file():
            logger.warning(f"{node['where']}: ik-image: {node['page']}'s examples wrote no {node['path']}",
                           location=(docname, node["lineno"]), type="ikexec")
            node.replace_self([])
            continue
        name = f"ik_{node['page'].replace('/', '__')}__{node['path'].replace('/', '__')}"
        if app.builder.format == "html":
            dest = Path(app.outdir) / "_images" / name
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dest)
        uri = "../" * docname.count("/") + "_images/" + name
        img = f'<img src="{html.escape(uri)}" alt="{html.escape(node["alt"])}" style="width: {html.escape(node["width"])}" />'
        out = [nodes.raw("", img, format="html")]
        if node["caption"]:
            para = nodes.paragraph(classes=["caption"])
            para += nodes.emphasis(node["caption"], node["caption"])
            out.append(para)
        box = nodes.container("", *out, classes=["ik-figure"])
        node.replace_self(box)


def setup(app):
    app.add_node(ik_image)
    app.add_directive("ik-image", ImageExample)
    app.connect("doctree-resolved", _place_images)
    app.add_directive("ik-python", PythonExample)
    app.add_directive("ik-shell", ShellExample)
    app.add_directive("ik-file", FileExample)
    return {"version": "1", "parallel_read_safe": False, "parallel_write_safe": True}
