"""The sympy -> casadi translator: every rule of the table, and loud failure on anything else."""

from __future__ import annotations

import math

import casadi as ca
import pytest
import sympy as sp

from impulsekit.core.errors import UnsupportedExpressionError
from impulsekit.modeling.sx.translate import RULES, Translator

x, y = sp.symbols("x y", real=True)
X, Y = ca.SX.sym("x"), ca.SX.sym("y")
POINT = {x: 0.37, y: -1.3}

# one expression per rule (and per Pow / number branch), evaluated at POINT by mpmath
CASES = {
    sp.Add: x + y + 2,
    sp.Mul: -x * y * 3,
    sp.sin: sp.sin(x),
    sp.cos: sp.cos(y),
    sp.tan: sp.tan(x),
    sp.asin: sp.asin(x),
    sp.acos: sp.acos(x),
    sp.atan: sp.atan(y),
    sp.atan2: sp.atan2(y, x),
    sp.sinh: sp.sinh(y),
    sp.cosh: sp.cosh(y),
    sp.tanh: sp.tanh(x),
    sp.exp: sp.exp(y),
    sp.log: sp.log(x),
    sp.Abs: sp.Abs(y),
    sp.sign: sp.sign(y),
    sp.Max: sp.Max(x, y, 0.1),
    sp.Min: sp.Min(x, y),
    sp.floor: sp.floor(y),
    sp.ceiling: sp.ceiling(y),
}
POWERS = [x**2, x**-1, sp.sqrt(x), 1 / sp.sqrt(x), x**-2, x**5, x**y, x ** sp.Rational(1, 3), sp.pi * x, sp.Float(0.1) * x + sp.Rational(2, 7)]


def _eval(expr: sp.Expr) -> float:
    tr = Translator({x: X, y: Y})
    f = ca.Function("f", [X, Y], [ca.SX(tr(expr))])
    return float(f(POINT[x], POINT[y]))


def test_every_rule_has_a_case():
    assert set(CASES) == set(RULES)


@pytest.mark.parametrize("func", list(CASES), ids=lambda f: f.__name__)
def test_rule_matches_sympy(func):
    expr = CASES[func]
    assert type(expr) is func or func in (sp.Add, sp.Mul)
    assert _eval(expr) == pytest.approx(float(expr.subs(POINT).evalf(30)), rel=1e-14, abs=1e-15)


@pytest.mark.parametrize("expr", POWERS, ids=str)
def test_powers_and_numbers(expr):
    assert _eval(expr) == pytest.approx(float(expr.subs(POINT).evalf(30)), rel=1e-14)


def test_named_definitions_are_followed_and_translated_once():
    a = sp.Symbol("a", real=True)
    tr = Translator({x: X}, {a: sp.sin(x) + 1})
    e1, e2 = tr(a * a), tr(a + 3)
    f = ca.Function("f", [X], [ca.vertcat(e1, e2)], {"cse": True})
    assert f(0.3).full().ravel() == pytest.approx([(math.sin(0.3) + 1) ** 2, math.sin(0.3) + 4])
    sines = [i for i in range(f.n_instructions()) if f.instruction_id(i) == ca.OP_SIN]
    assert len(sines) == 1


@pytest.mark.parametrize(
    "expr",
    [sp.gamma(x), sp.Piecewise((x, x > 0), (y, True)), sp.besselj(0, x), sp.I * x, sp.zoo * x],
    ids=["gamma", "piecewise", "besselj", "imaginary", "complex_infinity"],
)
def test_unknown_nodes_raise(expr):
    with pytest.raises(UnsupportedExpressionError):
        Translator({x: X, y: Y})(expr)


def test_free_symbol_raises():
    z = sp.Symbol("z")
    with pytest.raises(UnsupportedExpressionError, match="free symbol z"):
        Translator({x: X})(x + z)


def test_long_definition_chain_does_not_hit_recursion_limit():
    defs, prev = {}, x
    for i in range(5000):
        s = sp.Symbol(f"a{i}", real=True)
        defs[s] = sp.sin(prev) + sp.Float(0.5)
        prev = s
    tr = Translator({x: X}, defs)
    f = ca.Function("f", [X], [tr(prev)])
    val = 0.2
    for _ in range(5000):
        val = math.sin(val) + 0.5
    assert float(f(0.2)) == pytest.approx(val, rel=1e-13)
