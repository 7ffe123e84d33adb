"""A parametric model's parameters in casadi: the base parameters, the derived ones, the total mass and budget constraints.

Everything is read from the model's manifest (``parameters`` and the spec's ``parameters`` and
``expressions``) with the grammar of :mod:`impulsekit.core.expressions`, evaluated on casadi
symbols: nothing runs Python code from the folder, and sympy is not needed.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca

from impulsekit.core.errors import InputError, ModelNotParametricError
from impulsekit.core.expressions import ExpressionError, evaluate, parse_expression
from impulsekit.model import Model

CASADI_OPS = {"number": float, "sqrt": ca.sqrt, "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "exp": ca.exp, "log": ca.log, "abs": ca.fabs}
"""The expression grammar's arithmetic on casadi symbols."""

TOTAL_MASS = "total_mass"
"""The name a budget uses for the sum of every link's mass, kg."""

_BUDGET = re.compile(r"^\s*(?P<expr>.+?)\s*(?P<op><=|>=)\s*(?P<value>[-+0-9.eE]+)\s*$")


def require_parameters(model: Model) -> None:
    """Raise :class:`ModelNotParametricError` unless ``model`` has parameters.

    Parameters
    ----------
    model : Model
        The loaded model.
    """
    if not len(model.parameters):
        raise ModelNotParametricError(f"{model.name}: the model has no parameters (derive it from a spec with a [parameters] table)")


class ParameterSymbols:
    """The base parameters as one casadi vector ``p``, every derived parameter and the total mass as expressions of it.

    Parameters
    ----------
    model : Model
        A parametric model.
    p : casadi.SX, optional
        The vector to express things in (default a new symbol ``p``).
    """

    def __init__(self, model: Model, p: ca.SX | None = None):
        require_parameters(model)
        self.model = model
        t = model.parameters
        self.p = p if p is not None else ca.SX.sym("p", len(t))
        self.values: dict[str, ca.SX] = {name: self.p[k] for k, name in enumerate(t.names)}
        spec = model.spec
        for row in spec.get("parameters", []):
            if row.get("expression"):
                self.values[row["name"]] = self.expression(row["expression"])
        self._spec = spec

    def expression(self, text: str) -> ca.SX:
        """An expression over the parameters (the spec's grammar) as a casadi expression of ``p``.

        Parameters
        ----------
        text : str
            The expression (parameter names, ``total_mass``, numbers).

        Returns
        -------
        casadi.SX
            Its value.

        Raises
        ------
        InputError
            Outside the grammar, or a name that is not a parameter (nor ``total_mass``).
        """
        names = tuple(self.values) + ((TOTAL_MASS,) if TOTAL_MASS not in self.values else ())
        try:
            tree = parse_expression(text, names)
        except ExpressionError as exc:
            raise InputError(f"{self.model.name}: {text!r}: expected an expression over the parameters ({', '.join(self.values)}) "
                             f"and {TOTAL_MASS}, got {exc}") from None
        return evaluate(tree, lambda n: math.pi if n == "pi" else self.total_mass() if n == TOTAL_MASS else self.values[n], CASADI_OPS)

    def link_masses(self) -> list[ca.SX | float]:
        """Every link's mass: an expression of ``p`` where the spec gives it by parameters.

        Returns
        -------
        list of casadi.SX or float
            kg, links in the spec's order.
        """
        expr = self._spec.get("expressions", {})
        out = []
        for c, chain in enumerate(self._spec.get("chains", [])):
            for k, link in enumerate(chain["links"]):
                text = expr.get(f"chains[{c}].links[{k}].mass")
                out.append(self.expression(text) if text else float(link["mass"]))
        return out

    def validity_rows(self) -> list[tuple[str, ca.SX]]:
        """The physical validity of every link the parameters shape, as rows that must stay >= 0.

        A link's mass, and for an inertia without products of inertia its three principal moments
        and the three triangle inequalities (each moment at most the sum of the other two): the
        spec's checks made at the defaults only, kept over the whole design. Rows that do not
        depend on ``p`` are left out; a parametric inertia with products of inertia is not
        covered (its principal moments are not entries of the matrix).

        Returns
        -------
        list of (str, casadi.SX)
            ``(what, expression)``, the expression >= 0 for a valid link.
        """
        expr = self._spec.get("expressions", {})
        rows = []
        for c, chain in enumerate(self._spec.get("chains", [])):
            for k, link in enumerate(chain["links"]):
                where = f"{chain['name']}/{link['name']}"
                path = f"chains[{c}].links[{k}]"
                value = lambda key, num: self.expression(expr[key]) if key in expr else ca.SX(float(num))  # noqa: E731
                m = value(f"{path}.mass", link["mass"])
                inertia = [[value(f"{path}.inertia[{i}][{j}]", link["inertia"][i][j]) for j in range(3)] for i in range(3)]
                cand = [(f"mass of {where} > 0", m)]
                if all(f"{path}.inertia[{i}][{j}]" not in expr and float(link["inertia"][i][j]) == 0.0 for i in range(3) for j in range(3) if i != j):
                    d = [inertia[i][i] for i in range(3)]
                    axes = "xyz"
                    cand += [(f"I{axes[i]}{axes[i]} of {where} >= 0", d[i]) for i in range(3)]
                    cand += [(f"triangle inequality I{axes[i]}{axes[i]} <= I{axes[(i + 1) % 3]}{axes[(i + 1) % 3]} + "
                              f"I{axes[(i + 2) % 3]}{axes[(i + 2) % 3]} of {where}", d[(i + 1) % 3] + d[(i + 2) % 3] - d[i]) for i in range(3)]
                rows += [(what, e) for what, e in cand if ca.depends_on(e, self.p)]
        return rows

    def total_mass(self) -> ca.SX:
        """The sum of every link's mass as an expression of ``p``.

        Returns
        -------
        casadi.SX
            kg.
        """
        return sum(self.link_masses(), ca.SX(0))


@dataclass(frozen=True)
class Budget:
    """A budget ``expression <= value`` (or ``>=``) over the parameters and ``total_mass``.

    Parameters
    ----------
    text : str
        As given (``"upper + fore <= 0.59"``, ``"total_mass <= 5"``).
    expression : str
        The left side.
    upper : bool
        ``<=`` (True) or ``>=`` (False).
    value : float
        The right side.
    """

    text: str
    expression: str
    upper: bool
    value: float

    @classmethod
    def parse(cls, text: str) -> Budget:
        """Read ``"EXPR <= VALUE"`` or ``"EXPR >= VALUE"``.

        Parameters
        ----------
        text : str
            The budget.

        Returns
        -------
        Budget
            It, parsed.

        Raises
        ------
        InputError
            Not of that form.
        """
        m = _BUDGET.match(text) if isinstance(text, str) else None
        try:
            value = float(m["value"]) if m else math.nan
        except ValueError:
            value = math.nan
        if not m or not math.isfinite(value):
            raise InputError(f"budget {text!r}: expected EXPRESSION <= NUMBER or EXPRESSION >= NUMBER (e.g. \"upper + fore <= 0.59\", "
                             f"\"{TOTAL_MASS} <= 5\")")
        return cls(text.strip(), m["expr"], m["op"] == "<=", value)
