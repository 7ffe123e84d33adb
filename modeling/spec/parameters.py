"""Design parameters of a spec: the ``[parameters]`` table and the expressions that reference it.

A TOML spec may name numbers::

    [parameters]
    upper = { value = 0.33, bounds = [0.25, 0.45], unit = "m" }
    upper_mass = "2.10 * upper / 0.33"          # a derived quantity: an expression, no bounds

and write a parameter name or an expression over parameter names where a number stands in the
fields of :data:`PARAMETRIC_FIELDS` (``xyz = ["upper", 0, 0]``, ``mass = "upper_mass"``,
``inertia = [0, 0, "upper_mass * upper**2 / 12"]``). Derive then keeps those numbers symbolic
and every generated function takes the parameters as an extra input ``p``.

An expression is read by Python's :mod:`ast` and accepted only if every node is a number, a
declared parameter name, ``pi``, one of ``+ - * / **`` (a small literal exponent) or a call of
:data:`FUNCTIONS` with plain arguments, within :data:`MAX_LENGTH` characters and
:data:`MAX_DEPTH` levels of nesting: no attribute access, no other calls, no lambda, nothing is
evaluated by Python. Anything else is one spec problem naming the field.

A field given by an expression holds a :class:`Param`: a ``float`` (its value at the defaults,
so every check of the spec sees a number) that also carries the expression's text and the
derived parameters it may use (:attr:`Param.env`), which
:mod:`impulsekit.modeling.symbolic.parameters` turns into sympy. The physical checks (positive
mass, the inertia triangle inequality) are made at the defaults only; this module proves nothing
over the bounds.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # checks imports types, which imports this module
    from impulsekit.modeling.spec.checks import Collector


def is_number(x: Any) -> bool:
    """An int or float, not a bool (as :func:`impulsekit.modeling.spec.checks.is_number`)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and (not isinstance(x, int) or abs(x) < 2 ** 1000)

MAX_LENGTH = 400
"""Longest expression accepted, characters."""
MAX_DEPTH = 16
"""Deepest nesting of an expression's operations accepted."""
MAX_EXPONENT = 8
"""Largest |literal exponent| of ``**``."""
MAX_PARAMETERS = 64
"""Most entries of a ``[parameters]`` table."""

FUNCTIONS = ("sqrt", "sin", "cos", "tan", "exp", "log", "abs")
"""The functions an expression may call (one argument each)."""
CONSTANTS = ("pi",)
"""The names an expression may use besides the parameters."""

PARAMETRIC_FIELDS = ("chain[i].base.xyz", "chain[i].base.rpy", "chain[i].link[k].mass", "chain[i].link[k].com",
                     "chain[i].link[k].inertia", "chain[i].link[k].joint.xyz", "chain[i].link[k].joint.rpy", "contact.xyz",
                     "closure[i].a.xyz", "closure[i].b.xyz")
"""Where a parameter name or an expression may stand for a number (component by component for vectors)."""

_ALLOWED = "numbers, the parameters ({names}), pi, + - * / ** (a literal exponent up to {e}) and " + ", ".join(FUNCTIONS) + "(x)"


class Param(float):
    """A spec number given by an expression over parameters: its value at the defaults, and its text.

    Behaves as the float it equals everywhere a number is read (the spec's checks, the numeric
    closure at the defaults); :func:`impulsekit.modeling.symbolic.parameters.to_sympy` reads
    :attr:`text` and :attr:`env` where derive needs the expression.

    Parameters
    ----------
    value : float
        The expression's value at the parameters' defaults.
    text : str
        The expression, as written in the spec (validated).
    env : tuple of (str, str)
        The derived parameters, ``(name, expression)`` in declaration order, that ``text`` may use.
    """

    __slots__ = ("text", "env")

    def __new__(cls, value: float, text: str, env: tuple[tuple[str, str], ...] = ()):
        obj = float.__new__(cls, value)
        obj.text = text
        obj.env = env
        return obj

    def __reduce__(self):
        return (Param, (float(self), self.text, self.env))


def as_number(v: Any) -> float:
    """``v`` as a float, a :class:`Param` kept as it is (so its expression survives parsing)."""
    return v if isinstance(v, Param) else float(v)


@dataclass(frozen=True)
class Parameter:
    """One entry of the ``[parameters]`` table.

    Parameters
    ----------
    name : str
        The name expressions use.
    value : float
        The default (a base parameter) or the value at the defaults (a derived one).
    lower, upper : float
        Bounds of a base parameter (``-inf``/``inf`` when not given); those of a derived one are
        ``-inf``/``inf``.
    unit : str
        The unit, free text (``""`` when not given).
    expression : str
        A derived parameter's expression over earlier entries; ``""`` for a base parameter
        (an entry of the generated functions' input ``p``).
    """

    name: str
    value: float
    lower: float = -math.inf
    upper: float = math.inf
    unit: str = ""
    expression: str = ""

    @property
    def base(self) -> bool:
        """True for an entry of ``p`` (not derived)."""
        return not self.expression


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


def parse_parameters(col: Collector, raw: Any) -> tuple[Parameter, ...]:
    """The ``[parameters]`` table, every entry validated (problems go to ``col``).

    Parameters
    ----------
    col : Collector
        Where problems are reported.
    raw : object
        The table as read from TOML.

    Returns
    -------
    tuple of Parameter
        In declaration order; entries with problems left out.
    """
    if not isinstance(raw, dict):
        col.add("parameters", "a table of name = { value, bounds, unit } or name = \"expression\"", raw)
        return ()
    if len(raw) > MAX_PARAMETERS:
        col.add_text("parameters", f"at most {MAX_PARAMETERS} parameters", f"{len(raw)}")
        return ()
    out: list[Parameter] = []
    values: dict[str, float] = {}
    for name, entry in raw.items():
        fld = f"parameters.{name}"
        if not (name.isidentifier() and name.isascii() and name == name.lower() and not name.startswith("__")) or name in FUNCTIONS + CONSTANTS:
            col.add(fld, "a parameter name: lower-case letters, digits and _, not " + ", ".join(FUNCTIONS + CONSTANTS), name)
            continue
        if isinstance(entry, str):
            try:
                v = _value(entry, values)
            except ExpressionError as exc:
                col.add_text(fld, "an expression over earlier parameters: " + _ALLOWED.format(names=", ".join(values) or "none",
                                                                                                e=MAX_EXPONENT), str(exc))
                continue
            out.append(Parameter(name, v, expression=entry.strip()))
            values[name] = v
            continue
        p = _base(col, fld, name, entry)
        if p is not None:
            out.append(p)
            values[name] = p.value
    return tuple(out)


def _base(col: Collector, fld: str, name: str, entry: Any) -> Parameter | None:
    if not isinstance(entry, dict):
        col.add(fld, "{ value = number, bounds = [lower, upper], unit = \"...\" } or an expression string", entry)
        return None
    for k in sorted(set(entry) - {"value", "bounds", "unit"}):
        col.add_text(f"{fld}.{k}", "one of bounds, unit, value", "an unknown key")
    v = entry.get("value")
    if not is_number(v) or not math.isfinite(v):
        col.add(f"{fld}.value", "a finite number (the default)", v)
        return None
    lo, hi = -math.inf, math.inf
    if "bounds" in entry:
        b = entry["bounds"]
        if not (isinstance(b, list) and len(b) == 2 and all(is_number(x) and math.isfinite(x) for x in b) and b[0] < b[1]):
            col.add(f"{fld}.bounds", "[lower, upper], finite, lower < upper", b)
            return None
        lo, hi = float(b[0]), float(b[1])
        if not lo <= v <= hi:
            col.add(f"{fld}.value", f"a default within the bounds [{lo}, {hi}]", v)
            return None
    unit = entry.get("unit", "")
    if not isinstance(unit, str) or len(unit) > 40 or not unit.isprintable():
        col.add(f"{fld}.unit", "a short unit text (\"m\", \"kg\")", unit)
        return None
    return Parameter(name, float(v), lo, hi, unit)


def _value(text: str, values: dict[str, float]) -> float:
    """An expression's value at the defaults; a non-finite or failing evaluation is an :class:`ExpressionError`."""
    tree = parse_expression(text, tuple(values))
    try:
        v = evaluate(tree, lambda n: math.pi if n == "pi" else values[n], FLOAT_OPS)
    except (ValueError, ZeroDivisionError, OverflowError) as exc:
        raise ExpressionError(f"{text!r}, which cannot be evaluated at the defaults ({exc})") from None
    if isinstance(v, complex) or not math.isfinite(v):
        raise ExpressionError(f"{text!r}, which is not a finite real number at the defaults")
    return float(v)


def bind(col: Collector, data: dict) -> dict:
    """The parsed TOML with each parameter reference of :data:`PARAMETRIC_FIELDS` replaced by a :class:`Param`.

    ``data["parameters"]`` becomes the tuple of :class:`Parameter` (empty when the table is absent).
    An expression outside the grammar, or a string where a number stands in a field without
    parameters, is a problem naming the field; that component is left as it was (the field's own
    check reports it no further than as a non-number).

    Parameters
    ----------
    col : Collector
        Where problems are reported.
    data : dict
        The parsed TOML (not changed).

    Returns
    -------
    dict
        A copy with the references bound.
    """
    if "parameters" not in data:  # no table: strings stay strings, for the fields' own checks to report
        return dict(data, parameters=())
    params = parse_parameters(col, data["parameters"])
    values = {p.name: p.value for p in params}
    env = tuple((p.name, p.expression) for p in params if not p.base)

    def number(fld: str, v: Any) -> Any:
        if not isinstance(v, str):
            return v
        try:
            return Param(_value(v, values), v.strip(), env)
        except ExpressionError as exc:
            col.add_text(fld, "a number, or an expression over the parameters: " + _ALLOWED.format(names=", ".join(values) or "none",
                                                                                                e=MAX_EXPONENT), str(exc))
            return v

    def vector(fld: str, v: Any) -> Any:
        if isinstance(v, list):
            return [vector(f"{fld}[{i}]", x) if isinstance(x, list) else number(f"{fld}[{i}]", x) for i, x in enumerate(v)]
        return v

    def frame(fld: str, t: Any) -> Any:
        if not isinstance(t, dict):
            return t
        t = dict(t)
        for key in ("xyz", "rpy"):
            if key in t:
                t[key] = vector(f"{fld}.{key}", t[key])
        return t

    out = dict(data)
    out["parameters"] = params
    if isinstance(data.get("chain"), list):
        chains = []
        for i, ct in enumerate(data["chain"]):
            if isinstance(ct, dict):
                ct = dict(ct)
                if isinstance(ct.get("base"), dict):
                    ct["base"] = frame(f"chain[{i}].base", ct["base"])
                if isinstance(ct.get("link"), list):
                    links = []
                    for k, lt in enumerate(ct["link"]):
                        if isinstance(lt, dict):
                            fld = f"chain[{i}].link[{k}]"
                            lt = dict(lt)
                            if "mass" in lt:
                                lt["mass"] = number(f"{fld}.mass", lt["mass"])
                            for key in ("com", "inertia"):
                                if key in lt:
                                    lt[key] = vector(f"{fld}.{key}", lt[key])
                            if isinstance(lt.get("joint"), dict):
                                lt["joint"] = frame(f"{fld}.joint", lt["joint"])
                        links.append(lt)
                    ct["link"] = links
            chains.append(ct)
        out["chain"] = chains
    if "contact" in data:
        out["contact"] = frame("contact", data["contact"])
    if isinstance(data.get("closure"), list):
        out["closure"] = [dict(cl, **{e: frame(f"closure[{i}].{e}", cl[e]) for e in ("a", "b") if e in cl}) if isinstance(cl, dict) else cl
                          for i, cl in enumerate(data["closure"])]
    return out


def halved(v: float) -> float:
    """``v / 2``, a :class:`Param` staying one (a planar ``[izz]`` inertia's in-plane entries)."""
    return Param(float(v) / 2, f"({v.text}) / 2", v.env) if isinstance(v, Param) else v / 2


def uses_parameters(value: Any) -> bool:
    """True when ``value`` (a number, or nested tuples of them) holds a :class:`Param`."""
    if isinstance(value, (tuple, list)):
        return any(uses_parameters(v) for v in value)
    return isinstance(value, Param)
