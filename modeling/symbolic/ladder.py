"""An ordered list of named sympy definitions: the derivation's own common subexpressions.

Kinematic influence coefficients are built from a few shared vectors (joint axes, lever
arms, body rotations). Naming each as it is made keeps every expression small, so nothing
swells and nothing needs ``simplify``; the translator and ``explicit`` follow the names back.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import sympy as sp

Vec = list  # a list of sympy expressions


class Ladder:
    """Definitions ``symbol = expr``, each expr in the inputs and earlier symbols only."""

    def __init__(self) -> None:
        self.defs: dict[sp.Symbol, sp.Expr] = {}

    def define(self, name: str, expr: sp.Expr) -> sp.Expr:
        """Name ``expr`` unless it is already an atom (number or symbol) or a number times one.

        Parameters
        ----------
        name : str
            The new symbol's name (real).
        expr : sympy.Expr
            Its definition, in the inputs and earlier symbols only.

        Returns
        -------
        sympy.Expr
            The new symbol, or ``expr`` itself when trivial.

        Raises
        ------
        KeyError
            ``name`` is already defined.
        """
        expr = sp.sympify(expr)
        if _trivial(expr):
            return expr
        sym = sp.Symbol(name, real=True)
        if sym in self.defs:
            raise KeyError(f"duplicate definition {name}")
        self.defs[sym] = expr
        return sym

    def vec(self, name: str, exprs: Iterable[sp.Expr]) -> Vec:
        """Name each component of a vector: ``{name}_0``, ``{name}_1``, ...

        Parameters
        ----------
        name : str
            The components' name prefix.
        exprs : iterable of sympy.Expr
            The components.

        Returns
        -------
        Vec
            The named (or trivial) components (:meth:`define`).
        """
        return [self.define(f"{name}_{i}", e) for i, e in enumerate(exprs)]

    def explicit(self, expr: sp.Expr | sp.MatrixBase) -> sp.Expr:
        """The expression with every named definition substituted (small models and tests only).

        Parameters
        ----------
        expr : sympy.Expr or sympy.MatrixBase
            An expression in the inputs and named symbols.

        Returns
        -------
        sympy.Expr or sympy.MatrixBase
            The same, in the inputs alone.
        """
        full: dict[sp.Symbol, sp.Expr] = {}
        needed = needed_definitions(self.defs, expr.free_symbols)
        for s, e in self.defs.items():
            if s in needed:
                full[s] = e.xreplace(full)
        return expr.xreplace(full)


def _trivial(e: sp.Expr) -> bool:
    if e.is_Atom:
        return True
    if e.is_Mul and len(e.args) == 2 and e.args[0].is_Number and e.args[1].is_Atom:
        return True
    return False


def needed_definitions(defs: dict, roots: Iterable[sp.Symbol]) -> set[sp.Symbol]:
    """The named symbols that ``roots`` depend on, directly or through other definitions.

    Parameters
    ----------
    defs : dict of sympy.Symbol to sympy.Expr
        A ladder's definitions (:attr:`Ladder.defs`).
    roots : iterable of sympy.Symbol
        The symbols an expression uses.

    Returns
    -------
    set of sympy.Symbol
        Every defined symbol needed to evaluate them (inputs excluded).
    """
    seen: set[sp.Symbol] = set()
    stack = [s for s in roots if s in defs]
    while stack:
        s = stack.pop()
        if s in seen:
            continue
        seen.add(s)
        stack.extend(t for t in defs[s].free_symbols if t in defs and t not in seen)
    return seen


# ----------------------------------------------------------------------------- small vector algebra


def cross(a: Sequence, b: Sequence) -> Vec:
    """The cross product a x b of two 3-vectors.

    Parameters
    ----------
    a, b : sequence of sympy.Expr
        Vectors of equal length.

    Returns
    -------
    Vec
        a x b.
    """
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a: Sequence, b: Sequence) -> sp.Expr:
    """The dot product of two vectors.

    Parameters
    ----------
    a, b : sequence of sympy.Expr
        Vectors of equal length.

    Returns
    -------
    sympy.Expr
        sum_i a_i b_i.
    """
    return sp.Add(*[x * y for x, y in zip(a, b)])


def add(a: Sequence, b: Sequence) -> Vec:
    """The sum a + b, component by component.

    Parameters
    ----------
    a, b : sequence of sympy.Expr
        Vectors of equal length.

    Returns
    -------
    Vec
        a + b.
    """
    return [x + y for x, y in zip(a, b)]


def sub(a: Sequence, b: Sequence) -> Vec:
    """The difference a - b, component by component.

    Parameters
    ----------
    a, b : sequence of sympy.Expr
        Vectors of equal length.

    Returns
    -------
    Vec
        a - b.
    """
    return [x - y for x, y in zip(a, b)]


def scale(k: sp.Expr, a: Sequence) -> Vec:
    """The vector k a.

    Parameters
    ----------
    k : sympy.Expr
        The factor.
    a : sequence of sympy.Expr
        The vector.

    Returns
    -------
    Vec
        k a.
    """
    return [k * x for x in a]


def matvec(m: Sequence[Sequence], v: Sequence) -> Vec:
    """The product m v of a matrix and a vector.

    Parameters
    ----------
    m : sequence of sequence of sympy.Expr
        The matrix, row by row.
    v : sequence of sympy.Expr
        The vector.

    Returns
    -------
    Vec
        m v.
    """
    return [dot(row, v) for row in m]


def matmul(a: Sequence[Sequence], b: Sequence[Sequence]) -> list[Vec]:
    """The product a b of two 3x3 matrices.

    Parameters
    ----------
    a, b : sequence of sequence of sympy.Expr
        3x3 matrices, row by row.

    Returns
    -------
    list of Vec
        a b, row by row.
    """
    return [[sp.Add(*[a[i][k] * b[k][j] for k in range(3)]) for j in range(3)] for i in range(3)]


def transpose(m: Sequence[Sequence]) -> list[Vec]:
    """The transpose of a 3x3 matrix.

    Parameters
    ----------
    m : sequence of sequence of sympy.Expr
        A 3x3 matrix, row by row.

    Returns
    -------
    list of Vec
        m^T, row by row.
    """
    return [[m[j][i] for j in range(3)] for i in range(3)]


def is_zero(v: Sequence) -> bool:
    """Whether every component of a vector is (structurally) zero.

    Parameters
    ----------
    v : sequence of sympy.Expr
        The vector.

    Returns
    -------
    bool
        True when every component equals 0.
    """
    return all(x == 0 for x in v)


ZERO3: Vec = [sp.Integer(0)] * 3
