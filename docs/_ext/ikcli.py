"""The command reference, generated from the argparse parser of ``impulsekit``.

``.. ik-cli::`` renders :func:`impulsekit.cli.build_parser`: the
program's usage and options, then one section per subcommand in the order ``impulsekit
--help`` lists them, each with its usage line, description and every argument as an
``option`` (so ``:option:`impulsekit map --step``` links to it). Nothing is written by hand,
so the reference cannot fall behind the parser.

The directive emits reStructuredText (``option`` and ``program`` are reST directives of
Sphinx's standard domain). On a MyST page it must sit inside ``{eval-rst}``; placed directly
in Markdown, MyST would parse that text as Markdown (``.. option::`` paragraphs, re-flowed
usage, ``<model>`` read as an HTML tag), so the directive refuses to run there and says so.
"""

from __future__ import annotations

import argparse
import re

from docutils import nodes
from docutils.parsers.rst.states import RSTState
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

_SPECIAL = re.compile(r"([\\*`|_\[\]])")


def _esc(text: str) -> str:
    """Plain help text as reST text (argparse help is not markup)."""
    return _SPECIAL.sub(r"\\\1", " ".join(text.split()))


def _subparsers(parser: argparse.ArgumentParser) -> list[tuple[str, argparse.ArgumentParser, str]]:
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            seen = set()
            for name, sub in action.choices.items():
                if id(sub) in seen:  # an alias
                    continue
                seen.add(id(sub))
                out.append((name, sub, helps.get(name, "")))
    return out


def _option_lines(parser: argparse.ArgumentParser) -> list[str]:
    fmt = parser._get_formatter()
    lines: list[str] = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction | argparse._HelpAction) or action.help == argparse.SUPPRESS:
            continue
        if action.option_strings:
            metavar = "" if action.nargs == 0 else " " + fmt._format_args(action, action.dest.upper())
            sig = ", ".join(s + metavar for s in action.option_strings)
        else:
            sig = fmt._metavar_formatter(action, action.dest)(1)[0]
        help_text = fmt._expand_help(action) if action.help else ""
        if action.choices and not isinstance(action.choices, dict) and "{" not in sig:
            help_text += f" (one of: {', '.join(map(str, action.choices))})"
        lines += [f".. option:: {sig}", "", f"   {_esc(help_text) or '(no help text)'}", ""]
    return lines


def _usage(parser: argparse.ArgumentParser) -> list[str]:
    usage = parser.format_usage().strip()
    return [".. code-block:: text", ""] + ["   " + ln for ln in usage.splitlines()] + [""]


def render(parser: argparse.ArgumentParser) -> list[str]:
    prog = parser.prog
    lines = _usage(parser)
    if parser.description:
        lines += [_esc(parser.description), ""]
    lines += [f".. program:: {prog}", ""] + _option_lines(parser)
    for name, sub, help_text in _subparsers(parser):
        title = f"{prog} {name}"
        lines += [title, "-" * len(title), ""]
        if help_text:
            lines += [f"*{_esc(help_text)}*", ""]
        lines += _usage(sub)
        if sub.description and sub.description != help_text:
            lines += [_esc(sub.description), ""]
        if sub.epilog:
            lines += [".. code-block:: text", ""] + ["   " + ln for ln in sub.epilog.splitlines()] + [""]
        lines += [f".. program:: {title}", ""] + _option_lines(sub)
    return lines


class CommandReference(SphinxDirective):
    has_content = False

    def run(self):
        from impulsekit.cli import build_parser

        if not isinstance(self.state, RSTState):  # a MyST page: its nested parse reads Markdown
            raise self.error("ik-cli emits reStructuredText: on a MyST page put it inside an {eval-rst} block")
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, StringList(render(build_parser()), source="impulsekit.cli.build_parser"), node)
        return node.children


def setup(app):
    app.add_directive("ik-cli", CommandReference)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
