"""Executed examples for the impulsekit docs: the pages' code runs in every build.

Three directives, usable from MyST (```` ```{ik-python} ````) and reStructuredText:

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


def setup(app):
    app.add_directive("ik-python", PythonExample)
    app.add_directive("ik-shell", ShellExample)
    app.add_directive("ik-file", FileExample)
    return {"version": "1", "parallel_read_safe": False, "parallel_write_safe": True}
