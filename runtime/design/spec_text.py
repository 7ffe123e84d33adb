"""Writing a design back into its spec: the same TOML text with the ``[parameters]`` defaults replaced by the optimum.

Only the numbers after ``value =`` of the base parameters' lines change (comments, order and every
other byte stay), and the result is read back with :mod:`tomllib` to check that each default is now
the optimum's value, so the written spec derives the optimised arm.
"""

from __future__ import annotations

import re
import tomllib

from impulsekit.core.errors import InputError


def with_values(text: str, values: dict[str, float], source: str = "spec") -> str:
    """``text`` with each parameter's ``value = ...`` in the ``[parameters]`` table set to ``values[name]``.

    Parameters
    ----------
    text : str
        The TOML spec.
    values : dict of str to float
        New defaults by base parameter.
    source : str, optional
        The spec's name, for messages.

    Returns
    -------
    str
        The new text.

    Raises
    ------
    InputError
        A parameter is not written as ``name = { value = NUMBER, ... }`` on one line of the table.
    """
    lines = text.splitlines(keepends=True)
    table = None
    done = set()
    for i, line in enumerate(lines):
        head = re.match(r"^\s*\[\s*([A-Za-z0-9_.\-\"]+)\s*\]\s*(#.*)?$", line)
        if head:
            table = head.group(1)
            continue
        if table != "parameters":
            continue
        m = re.match(r"^(\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*\{[^}#]*?\bvalue\s*=\s*)([-+0-9.eE_]+)", line)
        if m and m.group(2) in values:
            lines[i] = m.group(1) + repr(float(values[m.group(2)])) + line[m.end():]
            done.add(m.group(2))
    new = "".join(lines)
    missing = sorted(set(values) - done)
    try:
        read = tomllib.loads(new).get("parameters", {})
    except tomllib.TOMLDecodeError:
        read = {}
    wrong = [k for k in values if not isinstance(read.get(k), dict) or read[k].get("value") != float(values[k])]
    if missing or wrong:
        raise InputError(f"{source}: cannot write the design back: parameter {(missing or wrong)[0]!r} is not written as "
                         "name = { value = NUMBER, ... } on one line of its [parameters] table")
    return new
