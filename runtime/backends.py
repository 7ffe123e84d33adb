"""The two ways a loaded model evaluates its generated functions, behind the same methods.

:class:`impulsekit.model.Model` validates every input (:mod:`impulsekit.inputs`) and then hands
the function's name and its checked inputs to one backend:

- :class:`CasadiBackend`: casadi's virtual machine, one case through an ordinary call, a batch
  through mapped functions fed in chunks (:class:`impulsekit.batch.MappedBatches`);
- :class:`CompiledBackend`: the model's exported C, compiled and cached
  (:mod:`impulsekit.compiled`), one case through casadi's zero-copy buffer, a batch in a C
  loop over threads.

Both keep :class:`Backend`'s methods: :meth:`~Backend.evaluate` (one named function for one
case or a batch) and :meth:`~Backend.impulse_point` (the impulse and mobility at one posture
from plain floats, when :attr:`~Backend.fast_impulse` says the backend has that path).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from impulsekit.batch import MappedBatches

IMPULSE_INPUTS = ["q", "direction", "speed", "restitution", "workpiece_inverse_mass"]
"""The inputs, in order, of the impulse function :meth:`CompiledBackend.impulse_point` calls
(a closed chain's impulse takes every joint, and is left to the general path)."""


class Backend:
    """What both backends answer: the interface :class:`impulsekit.model.Model` calls.

    A base class: each backend overrides :meth:`evaluate`, and :meth:`impulse_point` where it
    has that fast path. It takes no parameters itself.
    """

    compiled = False
    """True when evaluation runs through compiled C."""

    fast_impulse = False
    """True when :meth:`impulse_point` evaluates; False sends one posture's impulse down the
    general path, whose numbers (the direction normalised row by row with numpy) every caller
    of the virtual machine relies on."""

    def evaluate(self, name: str, inputs: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        """Evaluate function ``name`` for one case or a batch.

        Parameters
        ----------
        name : str
            The function's name.
        inputs : dict of str to ndarray
            Every input as a (1 or rows, size) array, by name, checked by the model.
        rows : int
            Number of cases N.

        Returns
        -------
        dict of str to ndarray
            Every output as an (N, rows, cols) array.
        """
        raise NotImplementedError

    def impulse_point(self, q: list[float], direction: list[float], speed: float, restitution: float, inverse_mass: float) -> tuple[float, float] | None:
        """The impulse function at one posture in plain floats, or None without the fast path.

        Parameters
        ----------
        q : list of float
            One posture, validated (:func:`impulsekit.inputs.joint_floats`).
        direction : list of float
            The unit contact normal (:func:`impulsekit.inputs.direction_floats`).
        speed : float
            The contact speed, m/s.
        restitution : float
            The coefficient of restitution.
        inverse_mass : float
            1 / M_c, 1/kg.

        Returns
        -------
        tuple of float or None
            ``(impulse, mobility)``; None without the fast path (see :attr:`fast_impulse`).
        """
        return None


class CasadiBackend(Backend):
    """Evaluation in casadi's virtual machine (no fast impulse path).

    Parameters
    ----------
    functions : dict of str to casadi.Function
        The model's generated functions by name.
    """

    def __init__(self, functions: dict[str, ca.Function]):
        self._functions = functions
        self._batches = MappedBatches()

    def evaluate(self, name: str, inputs: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        f = self._functions[name]
        args = {k: a.T for k, a in inputs.items()}  # casadi: one column per case
        if rows == 1:
            res = f(**{k: ca.DM(v) for k, v in args.items()})
            return {k: np.array(v.full())[None] for k, v in res.items()}
        return self._batches.evaluate(name, f, args, rows)


class CompiledBackend(Backend):
    """Evaluation through the model's compiled C.

    Parameters
    ----------
    engine : impulsekit.compiled.CompiledModel
        The loaded library.
    functions : dict of str to casadi.Function
        The model's generated functions by name (their signatures pick the fast path).
    """

    compiled = True

    def __init__(self, engine, functions: dict[str, ca.Function]):
        self.engine = engine
        f = functions.get("impulse")
        self._impulse = None
        if f is not None and [f.name_in(i) for i in range(f.n_in())] == IMPULSE_INPUTS:
            self._impulse = engine.point("impulse").floats
        self.fast_impulse: bool = self._impulse is not None  # the model's impulse takes q, not every joint

    def evaluate(self, name: str, inputs: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        return self.engine.evaluate(name, inputs, rows)

    def impulse_point(self, q: list[float], direction: list[float], speed: float, restitution: float,
                      inverse_mass: float) -> tuple[float, float] | None:
        if self._impulse is None:
            return None
        return self._impulse(*q, *direction, speed, restitution, inverse_mass)


for _cls in (CasadiBackend, CompiledBackend):  # one documented interface: the overrides carry Backend's docstrings
    for _name in ("evaluate", "impulse_point"):
        if _name in vars(_cls):
            vars(_cls)[_name].__doc__ = getattr(Backend, _name).__doc__
