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
        """Name ``expr`` unless it is already an atom (number or symbol) or a number times one."""
        expr = sp.sympify(expr)
        if _trivial(expr):
            return expr
        sym = sp.Symbol(name, real=True)
        if sym in self.defs:
            raise KeyError(f"duplicate definition {name}")
        self.defs[sym] = expr
        return sym

    def vec(self, name: str, exprs: Iterable[sp.Expr]) -> Vec:
        return [self.define(f"{name}_{i}", e) for i, e in enumerate(exprs)]

    def explicit(self, expr: sp.Expr | sp.MatrixBase) -> sp.Expr:
        """The expression with every named definition substituted (small models and tests only)."""
        full: dict[sp.Symbol, sp.Expr] = {}
        needed = _needed(self.defs, expr.free_symbols)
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


def _needed(defs: dict, roots: Iterable[sp.Symbol]) -> set[sp.Symbol]:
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
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a: Sequence, b: Sequence) -> sp.Expr:
    return sp.Add(*[x * y for x, y in zip(a, b)])


def add(a: Sequence, b: Sequence) -> Vec:
    return [x + y for x, y in zip(a, b)]


def sub(a: Sequence, b: Sequence) -> Vec:
    return [x - y for x, y in zip(a, b)]


def scale(k: sp.Expr, a: Sequence) -> Vec:
    return [k * x for x in a]


def matvec(m: Sequence[Sequence], v: Sequence) -> Vec:
    return [dot(row, v) for row in m]


def matmul(a: Sequence[Sequence], b: Sequence[Sequence]) -> list[Vec]:
    return [[sp.Add(*[a[i][k] * b[k][j] for k in range(3)]) for j in range(3)] for i in range(3)]


def transpose(m: Sequence[Sequence]) -> list[Vec]:
    return [[m[j][i] for j in range(3)] for i in range(3)]


def is_zero(v: Sequence) -> bool:
    return all(x == 0 for x in v)


ZERO3: Vec = [sp.Integer(0)] * 3
