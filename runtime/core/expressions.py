"""A small expression language for numbers given by names: parsed by :mod:`ast`, checked node by node, never evaluated by Python.

An expression is accepted only if every node is a number, a known name, ``pi``, one of
``+ - * / **`` (a small literal exponent) or a call of :data:`FUNCTIONS` with one plain argument,
within :data:`MAX_LENGTH` characters and :data:`MAX_DEPTH` levels of nesting: no attribute access,
no other calls, no lambda, no subscripts. :func:`evaluate` walks the checked tree with the
arithmetic it is given (floats here, sympy in :mod:`impulsekit.modeling.symbolic.parameters`,
casadi in :mod:`impulsekit.design`), so a spec's parameter expressions and a design problem's
budgets are read by one grammar on both sides of the pipeline.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from typing import Any


def is_number(x: Any) -> bool:
    """An int or float, not a bool (and no int too large for a float).

    Parameters
    ----------
    x : object
        The value.

    Returns
    -------
    bool
        True for a number.
    """
    return isinstance(x, (int, float)) and not isinstance(x, bool) and (not isinstance(x, int) or abs(x) < 2 ** 1000)


MAX_LENGTH = 400
"""Longest expression accepted, characters."""
MAX_DEPTH = 16
"""Deepest nesting of an expression's operations accepted."""
MAX_EXPONENT = 8
"""Largest |literal exponent| of ``**``."""
FUNCTIONS = ("sqrt", "sin", "cos", "tan", "exp", "log", "abs")
"""The functions an expression may call (one argument each)."""
CONSTANTS = ("pi",)
"""The names an expression may use besides the parameters."""

class ExpressionError(ValueError):
    """An expression outside the accepted grammar; the message says what was found."""


def parse_expression(text: str, names: tuple[str, ...]) -> ast.expr:
    """Validate ``text`` as an expression over ``names`` and return its syntax tree.

    Parameters
    ----------
    text : str
        The expression.
    names : tuple of str
        The parameter names it may use.

    Returns
    -------
    ast.expr
        The validated tree (only the node types this module evaluates).

    Raises
    ------
    ExpressionError
        Too long, too deep, not an expression, or any node outside the grammar.
    """
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"an expression of {len(text)} characters (at most {MAX_LENGTH})")
    depth = 0
    for ch in text:  # before the parser sees it: its own recursion is not what refuses deep input
        depth += ch in "([{"
        depth -= ch in ")]}"
        if depth > MAX_DEPTH:
            raise ExpressionError(f"brackets nested more than {MAX_DEPTH} deep")
    if not text.strip():
        raise ExpressionError("an empty expression")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise ExpressionError(f"{text!r}, which is not an expression") from None
    _check(tree.body, set(names), 0)
    return tree.body


def _check(node: ast.AST, names: set[str], depth: int) -> None:
    if depth > MAX_DEPTH:
        raise ExpressionError(f"operations nested more than {MAX_DEPTH} deep")
    if isinstance(node, ast.Constant):
        if not is_number(node.value) or not math.isfinite(node.value):
            raise ExpressionError(f"the constant {node.value!r} (only finite numbers)")
        return
    if isinstance(node, ast.Name):
        if node.id not in names and node.id not in CONSTANTS:
            raise ExpressionError(f"the name {node.id!r}, which is not a parameter" + (f" (declared: {', '.join(sorted(names))})" if names else
                                                                                       " (no [parameters] table declares it)"))
        return
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
        _check(node.operand, names, depth + 1)
        return
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)):
        if isinstance(node.op, ast.Pow):
            e = node.right.operand if isinstance(node.right, ast.UnaryOp) and isinstance(node.right.op, (ast.USub, ast.UAdd)) else node.right
            if not (isinstance(e, ast.Constant) and is_number(e.value) and abs(e.value) <= MAX_EXPONENT):
                raise ExpressionError(f"an exponent that is not a number up to {MAX_EXPONENT} (** takes a literal exponent)")
        _check(node.left, names, depth + 1)
        _check(node.right, names, depth + 1)
        return
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):  # a lambda, an attribute, a call's result: named as such
            _check(node.func, set(), depth + 1)
            raise ExpressionError("a call of an expression (only " + ", ".join(FUNCTIONS) + ")")
        if node.func.id not in FUNCTIONS:
            raise ExpressionError(f"a call of {node.func.id[:40]} (only " + ", ".join(FUNCTIONS) + ")")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise ExpressionError(f"{node.func.id} with other than one plain argument")
        _check(node.args[0], names, depth + 1)
        return
    kinds = {ast.Attribute: "attribute access", ast.Lambda: "a lambda", ast.Subscript: "subscripting", ast.Compare: "a comparison",
             ast.BoolOp: "a boolean operation", ast.IfExp: "a conditional", ast.NamedExpr: "an assignment"}
    what = next((v for k, v in kinds.items() if isinstance(node, k)), f"a {type(node).__name__} node")
    raise ExpressionError(what)


Ops = dict[str, Callable]


def evaluate(node: ast.expr, lookup: Callable[[str], Any], ops: Ops) -> Any:
    """Evaluate a validated tree with the arithmetic ``ops`` (floats or sympy alike).

    Parameters
    ----------
    node : ast.expr
        A tree from :func:`parse_expression`.
    lookup : callable
        ``lookup(name)``: a parameter's (or ``pi``'s) value.
    ops : dict of str to callable
        ``number(x)``, and each of :data:`FUNCTIONS` by name.

    Returns
    -------
    object
        The value, in ``ops``' number system.
    """
    if isinstance(node, ast.Constant):
        return ops["number"](node.value)
    if isinstance(node, ast.Name):
        return lookup(node.id)
    if isinstance(node, ast.UnaryOp):
        v = evaluate(node.operand, lookup, ops)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp):
        a, b = evaluate(node.left, lookup, ops), evaluate(node.right, lookup, ops)
        op = node.op
        return a + b if isinstance(op, ast.Add) else a - b if isinstance(op, ast.Sub) else a * b if isinstance(op, ast.Mult) else \
            a / b if isinstance(op, ast.Div) else a ** b
    assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
    return ops[node.func.id](evaluate(node.args[0], lookup, ops))


FLOAT_OPS: Ops = {"number": float, "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan, "exp": math.exp,
                  "log": math.log, "abs": abs}
""":func:`evaluate` in floats."""
