"""A parametric model's parameters at run time: the manifest's table, the values chosen, the functions bound to them.

A model derived from a spec with a ``[parameters]`` table has an input ``p`` on every generated
function (the base parameters, in the manifest's ``parameters`` order).
:func:`bind_functions` gives each function with ``p`` fixed to chosen values, with the same
name and the other inputs, so everything built on :class:`~impulsekit.model.Model` evaluates the
chosen design unchanged; the unbound functions stay available for sensitivities and design
problems (:attr:`impulsekit.model.Model.parametric_function`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from impulsekit.core.errors import InputError

PARAMETER_INPUT = "p"
"""The name of the generated functions' parameter input."""


@dataclass(frozen=True)
class ParameterTable:
    """The base parameters of a model (the entries of ``p``): names, defaults, bounds and units.

    Parameters
    ----------
    names : tuple of str
        In the order of ``p``.
    defaults : tuple of float
        The spec's values.
    lower, upper : tuple of float
        Bounds (``-inf``/``inf``: none).
    units : tuple of str
        Free text ("m", "kg"; "" when the spec gives none).
    """

    names: tuple[str, ...]
    defaults: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    units: tuple[str, ...]

    @classmethod
    def from_manifest(cls, manifest: dict) -> ParameterTable:
        """The table of a manifest's ``parameters``.

        Parameters
        ----------
        manifest : dict
            The model's manifest (checked).

        Returns
        -------
        ParameterTable
            Empty when the model has none.
        """
        rows = manifest.get("parameters") or []
        num = lambda v: float(v) if not isinstance(v, str) else float(v)  # noqa: E731  ("inf" strings of strict JSON)
        return cls(tuple(r["name"] for r in rows), tuple(num(r["value"]) for r in rows), tuple(num(r["lower"]) for r in rows),
                   tuple(num(r["upper"]) for r in rows), tuple(r.get("unit", "") for r in rows))

    def __len__(self) -> int:
        return len(self.names)

    def values(self, params: Mapping[str, float] | None, model: str = "model") -> np.ndarray:
        """The vector ``p``: the defaults, with ``params`` replacing some by name.

        Parameters
        ----------
        params : mapping of str to float, or None
            Values by parameter name, each within its bounds.
        model : str, optional
            The model's name, for messages.

        Returns
        -------
        ndarray, shape (len(self),)

        Raises
        ------
        InputError
            An unknown name, a model without parameters given some, a non-finite value, or a value
            outside its bounds.
        """
        p = np.array(self.defaults, dtype=float)
        if not params:
            return p
        if not isinstance(params, Mapping):
            raise InputError(f"{model}: params: expected a mapping of parameter names to numbers, got {type(params).__name__}")
        if not self.names:
            raise InputError(f"{model}: params: the model has no parameters (its spec has no [parameters] table)")
        for name, v in params.items():
            if name not in self.names:
                raise InputError(f"{model}: params: unknown parameter {name!r}; the model's are {', '.join(self.names)}")
            k = self.names.index(name)
            try:
                x = float(v)
            except (TypeError, ValueError):
                raise InputError(f"{model}: params: {name}: expected a number, got {v!r}") from None
            if not math.isfinite(x):
                raise InputError(f"{model}: params: {name}: expected a finite number, got {v!r}")
            if not self.lower[k] <= x <= self.upper[k]:
                raise InputError(f"{model}: params: {name} = {x:g} outside its bounds [{self.lower[k]:g}, {self.upper[k]:g}] "
                                 "(the spec's checks of mass and inertia hold there)")
            p[k] = x
        return p


def bind_functions(functions: Mapping[str, ca.Function], p: np.ndarray) -> dict[str, ca.Function]:
    """Every function with its input ``p`` fixed to ``p`` (same name, the other inputs and outputs unchanged).

    Parameters
    ----------
    functions : mapping of str to casadi.Function
        The model's functions, each with ``p`` as an input.
    p : ndarray
        The parameter values.

    Returns
    -------
    dict of str to casadi.Function
        By name.
    """
    out = {}
    pv = ca.DM(np.asarray(p, dtype=float).reshape(-1, 1))
    for name, f in functions.items():
        names = [f.name_in(i) for i in range(f.n_in())]
        if PARAMETER_INPUT not in names:
            out[name] = f
            continue
        ins = [ca.SX.sym(nm, f.sparsity_in(i)) for i, nm in enumerate(names) if nm != PARAMETER_INPUT]
        it = iter(ins)
        args = [pv if nm == PARAMETER_INPUT else next(it) for nm in names]
        out[name] = ca.Function(name, ins, f.call(args), [nm for nm in names if nm != PARAMETER_INPUT],
                                [f.name_out(i) for i in range(f.n_out())], {"cse": True})
    return out
