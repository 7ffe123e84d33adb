"""Shared docstring fragments: one text for parameters that many functions take alike.

:func:`fill_doc` replaces a line holding only ``{name}`` in a docstring by the fragment
``name``, indented as that line, so that the rendered ``__doc__`` (what ``help()``, numpydoc
and sphinx read) is a complete numpydoc docstring while the source keeps one copy.
"""

from __future__ import annotations

import textwrap


def fill_doc(**fragments: str):
    """A decorator substituting docstring fragments for ``{name}`` placeholder lines.

    Parameters
    ----------
    **fragments : str
        Each fragment's text by placeholder name (dedented here; lines are indented as the
        placeholder's line).

    Returns
    -------
    callable
        The decorator: it rewrites the object's ``__doc__`` in place and returns the object.

    Raises
    ------
    ValueError
        A docstring with no placeholder of these fragments, or a ``{name}`` line naming none
        of them (a typo would otherwise be rendered as it is).

    Examples
    --------
    >>> from impulsekit.core.docs import fill_doc
    >>> @fill_doc(xy="x : float\\n    The abscissa.\\ny : float\\n    The ordinate.")
    ... def f(x, y):
    ...     '''Add.
    ...
    ...     Parameters
    ...     ----------
    ...     {xy}
    ...     '''
    >>> print(f.__doc__.splitlines()[4])
        x : float
    """
    texts = {name: textwrap.dedent(text).strip("\n").splitlines() for name, text in fragments.items()}

    def decorate(obj):
        doc = obj.__doc__
        if doc is None:  # python -OO strips docstrings
            return obj
        out, used = [], 0
        for line in doc.splitlines():
            key = line.strip()
            if key.startswith("{") and key.endswith("}") and key[1:-1].isidentifier():
                if key[1:-1] not in texts:
                    raise ValueError(f"{obj.__qualname__}: docstring placeholder {key} names no fragment (have {', '.join(sorted(texts))})")
                indent = line[: len(line) - len(line.lstrip())]
                out += [indent + t if t else "" for t in texts[key[1:-1]]]
                used += 1
            else:
                out.append(line)
        if not used:
            raise ValueError(f"{obj.__qualname__}: docstring has no placeholder of {', '.join(sorted(texts))}")
        obj.__doc__ = "\n".join(out) + ("\n" if doc.endswith("\n") else "")
        return obj

    return decorate
