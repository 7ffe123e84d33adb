"""sympy -> casadi SX, table driven.

Every sympy node type the derivation may produce has one rule in :data:`RULES`; any other
node raises :class:`impulsekit.core.errors.UnsupportedExpressionError` naming it. Named definitions
of a :class:`~impulsekit.modeling.symbolic.ladder.Ladder` are translated once, on first use, so a function only
carries what its outputs need. Traversal is iterative (no recursion limit) and follows
sympy's canonical argument order, so the SX graph, and the serialized function, are
deterministic.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import reduce

import casadi as ca
import sympy as sp

from impulsekit.core.errors import UnsupportedExpressionError


def _negative(node: sp.Basic) -> bool:
    """A product with a negative numeric coefficient: translated as -(positive product).

    casadi would otherwise store -c beside c as a second constant, and a sum of such terms
    becomes a subtraction instead of an addition of a negated term. The sign is read from the
    number's value (``is_negative`` would run sympy's assumption system on every new Float).
    """
    if not isinstance(node, sp.Mul):
        return False
    c = node.args[0]
    if not c.is_Number:
        return False
    try:
        return float(c) < 0
    except TypeError:  # zoo and the like: no real value
        return False


def _positive(node: sp.Mul) -> sp.Basic:
    """``-node`` for a product with a negative numeric coefficient, without sympy's flattening.

    ``Mul._from_args`` rebuilds the canonical product (coefficient first): the same node,
    hash and cache entry as ``-node``, at a fraction of the cost (no assumptions queried).
    """
    c, rest = node.args[0], node.args[1:]
    if c == -1:
        return rest[0] if len(rest) == 1 else sp.Mul._from_args(rest)
    return sp.Mul._from_args((-c,) + rest)


def _add(args):
    return reduce(lambda a, b: a + b, args)


def _mul(args):
    return reduce(lambda a, b: a * b, args)


def _pow(args, node):
    base, _ = args
    e = node.exp
    if e.is_Number:
        if e == 2:
            return base * base
        if e == -1:
            return 1 / base
        if e == sp.Rational(1, 2):
            return ca.sqrt(base)
        if e == sp.Rational(-1, 2):
            return 1 / ca.sqrt(base)
        if e == -2:
            return 1 / (base * base)
        if e.is_Integer:
            return ca.constpow(base, float(e))
    return ca.power(base, args[1])


RULES: dict[type, Callable] = {
    sp.Add: _add,
    sp.Mul: _mul,
    sp.sin: lambda a: ca.sin(a[0]),
    sp.cos: lambda a: ca.cos(a[0]),
    sp.tan: lambda a: ca.tan(a[0]),
    sp.asin: lambda a: ca.asin(a[0]),
    sp.acos: lambda a: ca.acos(a[0]),
    sp.atan: lambda a: ca.atan(a[0]),
    sp.atan2: lambda a: ca.atan2(a[0], a[1]),
    sp.sinh: lambda a: ca.sinh(a[0]),
    sp.cosh: lambda a: ca.cosh(a[0]),
    sp.tanh: lambda a: ca.tanh(a[0]),
    sp.exp: lambda a: ca.exp(a[0]),
    sp.log: lambda a: ca.log(a[0]),
    sp.Abs: lambda a: ca.fabs(a[0]),
    sp.sign: lambda a: ca.sign(a[0]),
    sp.Max: lambda a: reduce(ca.fmax, a),
    sp.Min: lambda a: reduce(ca.fmin, a),
    sp.floor: lambda a: ca.floor(a[0]),
    sp.ceiling: lambda a: ca.ceil(a[0]),
}
"""Function-like nodes; ``Pow`` and numbers are handled separately below."""

SUPPORTED = tuple(RULES) + (sp.Pow, sp.Symbol, sp.Integer, sp.Rational, sp.Float, sp.NumberSymbol)


class Translator:
    """Translate sympy expressions over ``inputs`` (and ladder definitions) to casadi SX.

    Call it on an expression (``tr(expr)``); each sub-expression is translated once and cached.

    Parameters
    ----------
    inputs : Mapping of sympy.Symbol to casadi.SX
        The free symbols and what they become.
    definitions : Mapping of sympy.Symbol to sympy.Expr, optional
        Ladder definitions (intermediate symbols); kept live, so later definitions are seen.

    Raises
    ------
    UnsupportedExpressionError
        On call: a node without a rule, or a free symbol that is neither an input nor a definition.
    """

    def __init__(self, inputs: Mapping[sp.Symbol, ca.SX], definitions: Mapping[sp.Symbol, sp.Expr] | None = None):
        self.defs = definitions if definitions is not None else {}  # live: later definitions are seen
        self.cache: dict[sp.Basic, ca.SX | float] = dict(inputs)

    def __call__(self, expr: sp.Basic) -> ca.SX | float:
        expr = sp.sympify(expr)
        stack: list[tuple[sp.Basic, bool]] = [(expr, False)]
        cache = self.cache
        while stack:
            node, expanded = stack.pop()
            if node in cache:
                continue
            if not expanded:
                kids = self._children(node)
                stack.append((node, True))
                stack.extend((k, False) for k in reversed(kids) if k not in cache)
                continue
            cache[node] = self._apply(node)
        return cache[expr]

    def matrix(self, m: sp.MatrixBase | list) -> ca.SX:
        """A sympy matrix translated entry by entry.

        Parameters
        ----------
        m : sympy.MatrixBase or list
            The matrix (or nested list), shape (r, c).

        Returns
        -------
        casadi.SX, shape (r, c)
            The translated matrix.

        Raises
        ------
        UnsupportedExpressionError
            An entry holds a node without a rule.
        """
        m = sp.Matrix(m)
        out = ca.SX(m.rows, m.cols)
        for i in range(m.rows):
            for j in range(m.cols):
                out[i, j] = self(m[i, j])
        return out

    def _children(self, node: sp.Basic) -> tuple:
        if isinstance(node, sp.Symbol):
            if node in self.defs:
                return (self.defs[node],)
            raise UnsupportedExpressionError(f"free symbol {node} is neither an input nor a definition")
        if isinstance(node, (sp.Number, sp.NumberSymbol)):
            return ()
        if isinstance(node, sp.Pow):
            return node.args
        if _negative(node):
            return (_positive(node),)
        if isinstance(node, sp.Add):
            return tuple(_positive(a) if _negative(a) else a for a in node.args)
        if type(node) in RULES:
            return node.args
        raise UnsupportedExpressionError(
            f"no casadi rule for sympy node {type(node).__name__} in {str(node)[:80]}"
        )

    def _apply(self, node: sp.Basic):
        if isinstance(node, sp.Symbol):
            return self.cache[self.defs[node]]
        if isinstance(node, (sp.Number, sp.NumberSymbol)):
            if not node.is_real or not node.is_finite:
                raise UnsupportedExpressionError(f"no casadi rule for the number {node}")
            return float(node)
        if _negative(node):
            return -self.cache[_positive(node)]
        if isinstance(node, sp.Add):
            out = None
            for a in node.args:
                neg = _negative(a)
                v = self.cache[_positive(a) if neg else a]
                out = (-v if neg else v) if out is None else (out - v if neg else out + v)
            return out
        args = [self.cache[a] for a in node.args]
        if isinstance(node, sp.Pow):
            return _pow(args, node)
        return RULES[type(node)](args)
