"""The one way text from a spec or a manifest enters generated C (and the file names derived from it).

A model folder is input: its ``manifest.json`` is not signed, so every string of it that the C
package shows (a function's description, an argument's unit, joint names and types, tool
versions) is free text that must not become code. Every such string goes through one of three
functions here, and nothing else formats manifest text into C:

- :func:`c_comment_text`: any text, escaped to printable ASCII that cannot end, nest or splice
  a block comment (nor a Makefile ``#`` comment);
- :func:`c_string_literal`: any text without NUL, as a complete C string literal whose value is
  the text's UTF-8 bytes;
- :func:`c_identifier`: names that become C symbols, macros or file names (the prefix, function
  and argument names, the model's name) are never escaped: anything but a C identifier is
  refused with an :class:`~impulsekit.core.errors.ExportError` naming the field.

Each is tested against comment terminators, newlines, backslashes, trigraphs (``??/``), NULs and
non-ASCII text, compiled by a C compiler (``tests/runtime/codegen/test_escape.py``).
"""

from __future__ import annotations

import re

from impulsekit.core.errors import ExportError

C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary bool true false NULL".split()
)
"""Words a generated identifier must not be: C99's keywords and the macros of ``<stdbool.h>``/``<stddef.h>``."""

IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
"""A generated C identifier: an ASCII letter, then ASCII letters, digits or ``_`` (no leading ``_``: reserved in C)."""

MAX_STRING_BYTES = 4095
"""The longest string literal (its value, in bytes) every C99 compiler must accept (C99 5.2.4.1)."""

_PAIRS = ("*/", "/*", "??")  # end a comment, open one (gcc -Wcomment), start a trigraph
_EDGE = "*/?"  # a first or last character that could pair with the text around the escaped one


def shown(text, limit: int = 60) -> str:
    """``repr(text)`` on one line, cut to ``limit`` characters: how a refused value is named in a message.

    Parameters
    ----------
    text : object
        The refused value.
    limit : int, optional
        The longest result.

    Returns
    -------
    str
        The value's ``repr``, shortened with ``...`` when longer than ``limit``.
    """
    r = repr(text)
    return r if len(r) <= limit else r[: limit - 3] + "..."


def c_comment_text(text: str) -> str:
    """Any text as printable ASCII that is safe anywhere inside a C block comment or a Makefile comment.

    Printable ASCII stays as it is except the backslash; every other character (newline, carriage
    return, tab, NUL, other controls, non-ASCII) and the backslash are written as ``\\xNN``,
    ``\\uNNNN`` or ``\\UNNNNNNNN`` (their code point in hex), so the result has no line break, and
    no backslash at the end of a word that could splice two lines. A space is put between the two
    characters of every ``*/``, ``/*`` and ``??`` (trigraphs such as ``??/``), and before a
    leading or after a trailing ``*``, ``/`` or ``?``, so that the text cannot form one of them
    with what is around it either.

    Parameters
    ----------
    text : str
        The text (a description, a unit, a joint name, a tool version, ...).

    Returns
    -------
    str
        The escaped text: characters 0x20 to 0x7E only; the same as ``text`` when ``text`` is
        printable ASCII without backslash, ``*/``, ``/*``, ``??`` or those characters at its ends.

    Examples
    --------
    >>> from impulsekit.codegen.escape import c_comment_text
    >>> c_comment_text("arm/shoulder")
    'arm/shoulder'
    >>> c_comment_text("*/ system(); /*\\n??/")
    ' * / system(); / *\\\\x0a? ?/ '
    """
    out: list[str] = []
    prev = ""
    for ch in str(text):
        o = ord(ch)
        if 0x20 <= o < 0x7F and ch != "\\":
            piece = ch
        elif o <= 0xFF:
            piece = f"\\x{o:02x}"
        elif o <= 0xFFFF:
            piece = f"\\u{o:04x}"
        else:
            piece = f"\\U{o:08x}"
        if prev + piece[0] in _PAIRS:
            out.append(" ")
        out.append(piece)
        prev = piece[-1]
    s = "".join(out)
    if s[:1] and s[0] in _EDGE:
        s = " " + s
    if s[-1:] and s[-1] in _EDGE:
        s += " "
    return s


def c_string_literal(text: str, field: str = "text") -> str:
    """Text as a complete C string literal (quotes included) whose value is the text's UTF-8 bytes.

    Printable ASCII stays as it is, except ``\\``, ``"`` and ``?`` (of trigraphs), which are
    escaped with a backslash; every other byte of the UTF-8 encoding (newline, controls,
    non-ASCII) is a three-digit octal escape, so the literal is one line of printable ASCII.

    Parameters
    ----------
    text : str
        The text (a joint name, a unit, ...).
    field : str, optional
        Where the text comes from (``"model.json: joints[2]"``), named when it is refused.

    Returns
    -------
    str
        The literal, starting and ending with ``"``.

    Raises
    ------
    ExportError
        ``text`` is not a str, holds a NUL (a C string ends at the first), is not valid Unicode
        (a lone surrogate) or is longer than :data:`MAX_STRING_BYTES` bytes in UTF-8.

    Examples
    --------
    >>> from impulsekit.codegen.escape import c_string_literal
    >>> print(c_string_literal('say "hi"??/\\n'))
    "say \\"hi\\"\\?\\?/\\012"
    """
    if not isinstance(text, str):
        raise ExportError(f"{field}: expected text, got {shown(text)}")
    if "\0" in text:
        raise ExportError(f"{field}: expected text without NUL characters (a C string ends at the first), got {shown(text)}")
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError:
        raise ExportError(f"{field}: expected valid Unicode text (no lone surrogates), got {shown(text)}") from None
    if len(data) > MAX_STRING_BYTES:
        raise ExportError(f"{field}: expected at most {MAX_STRING_BYTES} bytes (the longest C99 string literal), got {len(data)}")
    body = []
    for b in data:
        c = chr(b)
        if c in '\\"?':
            body.append("\\" + c)
        elif 0x20 <= b < 0x7F:
            body.append(c)
        else:
            body.append(f"\\{b:03o}")
    return '"' + "".join(body) + '"'


def c_identifier(text: str, field: str = "name") -> str:
    """``text`` unchanged when it is a usable C identifier (:data:`IDENTIFIER`, not in :data:`C_KEYWORDS`); else refused.

    Names that become C symbols, macros or file names are checked, never escaped.

    Parameters
    ----------
    text : str
        The name.
    field : str, optional
        Where the name comes from (``"--prefix"``, ``"model.json: functions.impulse"``), named when
        it is refused.

    Returns
    -------
    str
        ``text``.

    Raises
    ------
    ExportError
        ``text`` is not a str, not an ASCII letter followed by ASCII letters, digits or ``_``,
        or a C keyword.

    Examples
    --------
    >>> from impulsekit.codegen.escape import c_identifier
    >>> c_identifier("human_arm", "model")
    'human_arm'
    """
    if not isinstance(text, str) or not IDENTIFIER.fullmatch(text):
        raise ExportError(f"{field}: expected a C identifier (a letter, then letters, digits or _), got {shown(text)}")
    if text in C_KEYWORDS:
        raise ExportError(f"{field}: expected a C identifier that is not a C keyword, got {shown(text)}")
    return text
