"""A spec's parameters in sympy: one real symbol per entry of ``p``, and the expressions over them.

:func:`to_sympy` turns a :class:`~impulsekit.modeling.spec.parameters.Param` (a spec number given
by an expression) into a sympy expression over the base parameters' symbols (:func:`symbol`),
derived parameters substituted; :func:`~impulsekit.modeling.symbolic.kinematics.num` calls it,
so every place the derivation reads a spec number carries the parameters. A spec without
parameters never reaches this module, so its model stays exactly as before.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from impulsekit.core.expressions import FUNCTIONS, evaluate, parse_expression
from impulsekit.modeling.spec.parameters import Param
from impulsekit.modeling.spec.types import ArmSpec

PREFIX = "param__"
"""The symbols' name prefix (no ladder definition starts with it)."""

_OPS = {"number": lambda v: sp.Integer(v) if isinstance(v, int) else sp.Float(float(v)),
        "sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp, "log": sp.log, "abs": sp.Abs}
assert set(_OPS) == set(FUNCTIONS) | {"number"}


def symbol(name: str) -> sp.Symbol:
    """The real symbol of a base parameter.

    Parameters
    ----------
    name : str
        The parameter's name.

    Returns
    -------
    sympy.Symbol
        ``param__<name>``, real.
    """
    return sp.Symbol(PREFIX + name, real=True)


def symbols(spec: ArmSpec) -> list[sp.Symbol]:
    """The symbols of a spec's base parameters.

    Parameters
    ----------
    spec : ArmSpec
        The spec.

    Returns
    -------
    list of sympy.Symbol
        In the order of the input ``p`` (empty without parameters).
    """
    return [symbol(p.name) for p in spec.parameters if p.base]


@lru_cache(maxsize=4096)
def _expression(text: str, env: tuple[tuple[str, str], ...]) -> sp.Expr:
    derived = dict(env)

    def lookup(name: str) -> sp.Expr:
        if name == "pi":
            return sp.pi
        if name in derived:
            return _expression(derived[name], env)
        return symbol(name)

    return sp.sympify(evaluate(parse_expression(text, tuple(derived) + _free(text)), lookup, _OPS))


def _free(text: str) -> tuple[str, ...]:
    """Every identifier of ``text`` (already validated at parse time against the declared names)."""
    import ast

    return tuple(n.id for n in ast.walk(ast.parse(text, mode="eval")) if isinstance(n, ast.Name))


def to_sympy(v: Param) -> sp.Expr:
    """The sympy expression of a spec number given by parameters.

    Parameters
    ----------
    v : Param
        The number (its text and derived parameters).

    Returns
    -------
    sympy.Expr
        Over the base parameters' symbols (:func:`symbol`).
    """
    return _expression(v.text, v.env)


def defaults(spec: ArmSpec) -> dict[sp.Symbol, float]:
    """Each base parameter's symbol and default.

    Parameters
    ----------
    spec : ArmSpec
        The spec.

    Returns
    -------
    dict of sympy.Symbol to float
        In the order of ``p``.
    """
    return {symbol(p.name): p.value for p in spec.parameters if p.base}
