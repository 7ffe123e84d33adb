"""Design parameters of a spec: the ``[parameters]`` table and the expressions that reference it.

A TOML spec may name numbers::

    [parameters]
    upper = { value = 0.33, bounds = [0.25, 0.45], unit = "m" }
    upper_mass = "2.10 * upper / 0.33"          # a derived quantity: an expression, no bounds

and write a parameter name or an expression over parameter names where a number stands in the
fields of :data:`PARAMETRIC_FIELDS` (``xyz = ["upper", 0, 0]``, ``mass = "upper_mass"``,
``inertia = [0, 0, "upper_mass * upper**2 / 12"]``). Derive then keeps those numbers symbolic
and every generated function takes the parameters as an extra input ``p``.

An expression is read by the grammar of :mod:`impulsekit.core.expressions` (numbers, the declared
parameter names, ``pi``, ``+ - * / **`` with a small literal exponent, a few math functions;
length and nesting bounded; nothing is evaluated by Python). Anything else is one spec problem
naming the field.

A field given by an expression holds a :class:`Param`: a ``float`` (its value at the defaults,
so every check of the spec sees a number) that also carries the expression's text and the
derived parameters it may use (:attr:`Param.env`), which
:mod:`impulsekit.modeling.symbolic.parameters` turns into sympy. The physical checks (positive
mass, the inertia triangle inequality) are made at the defaults only; this module proves nothing
over the bounds.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from impulsekit.core.expressions import (
    CONSTANTS,
    FLOAT_OPS,
    FUNCTIONS,
    MAX_EXPONENT,
    ExpressionError,
    evaluate,
    is_number,
    parse_expression,
)
from impulsekit.modeling.spec.types import Param, Parameter  # noqa: F401  (Param: re-exported, defined with the spec's types)

if TYPE_CHECKING:  # checks imports this module's callers only
    from impulsekit.modeling.spec.checks import Collector

MAX_PARAMETERS = 64
"""Most entries of a ``[parameters]`` table."""

PARAMETRIC_FIELDS = ("chain[i].base.xyz", "chain[i].base.rpy", "chain[i].link[k].mass", "chain[i].link[k].com",
                     "chain[i].link[k].inertia", "chain[i].link[k].joint.xyz", "chain[i].link[k].joint.rpy", "contact.xyz",
                     "closure[i].a.xyz", "closure[i].b.xyz")
"""Where a parameter name or an expression may stand for a number (component by component for vectors)."""

_ALLOWED = "numbers, the parameters ({names}), pi, + - * / ** (a literal exponent up to {e}) and " + ", ".join(FUNCTIONS) + "(x)"


def as_number(v: Any) -> float:
    """``v`` as a float, a :class:`Param` kept as it is (so its expression survives parsing).

    Parameters
    ----------
    v : float or Param
        A spec number.

    Returns
    -------
    float
        ``float(v)``, or ``v`` itself when it is a :class:`Param`.
    """
    return v if isinstance(v, Param) else float(v)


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
    """``v / 2``, a :class:`Param` staying one (a planar ``[izz]`` inertia's in-plane entries).

    Parameters
    ----------
    v : float or Param
        A spec number.

    Returns
    -------
    float
        Half of it (a :class:`Param` over the same parameters when ``v`` is one).
    """
    return Param(float(v) / 2, f"({v.text}) / 2", v.env) if isinstance(v, Param) else v / 2


def uses_parameters(value: Any) -> bool:
    """Whether a spec value depends on parameters.

    Parameters
    ----------
    value : float or sequence
        A number, or nested tuples or lists of them.

    Returns
    -------
    bool
        True when it holds a :class:`Param`.
    """
    if isinstance(value, (tuple, list)):
        return any(uses_parameters(v) for v in value)
    return isinstance(value, Param)
