"""The two ways a loaded model evaluates its generated functions, behind the same methods.

:class:`impulsekit.model.Model` validates every input (:mod:`impulsekit.inputs`) and then hands
the function's name and its checked inputs to one backend:

- :class:`CasadiBackend`: casadi's virtual machine, one case through the function's zero-copy
  buffer (:class:`impulsekit.core.buffers.BufferedFunction`: the numbers of an ordinary call,
  without its DM conversions), a batch through mapped functions fed in chunks over threads
  (:class:`impulsekit.batch.MappedBatches`), or through the function's compiled library when a
  ``compiled=True`` load has left it fresh in the cache;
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

from impulsekit.batch import CHUNK, MappedBatches
from impulsekit.core.buffers import BufferedFunction

IMPULSE_INPUTS = ["q", "direction", "speed", "restitution", "workpiece_inverse_mass"]
"""The inputs, in order, of the impulse function :meth:`Backend.impulse_point` calls (a closed
chain's impulse takes every joint, and is left to the general path)."""


def has_point_impulse(functions: dict[str, ca.Function]) -> bool:
    """True when the model's impulse takes :data:`IMPULSE_INPUTS` (q, not every joint): the fast path's signature.

    Parameters
    ----------
    functions : Mapping of str to casadi.Function
        The model's generated functions by name (a :class:`impulsekit.core.artifact.LazyFunctions`
        answers from the record's head, reading no graph).

    Returns
    -------
    bool
        The ``impulse`` function exists with exactly those inputs, in order.
    """
    if "impulse" not in functions:
        return False
    if hasattr(functions, "input_names"):  # a model folder's LazyFunctions: from the record's head, nothing read
        return list(functions.input_names("impulse")) == IMPULSE_INPUTS
    f = functions["impulse"]
    return [f.name_in(i) for i in range(f.n_in())] == IMPULSE_INPUTS


class Backend:
    """What both backends answer: the interface :class:`impulsekit.model.Model` calls.

    A base class: each backend overrides :meth:`evaluate`, and :meth:`impulse_point` where it
    has that fast path. It takes no parameters itself.
    """

    compiled = False
    """True when evaluation runs through compiled C."""

    last_engine = ""
    """What evaluated the last call (the provenance of its numbers): ``"casadi VM"`` (one case),
    ``"casadi map, T threads"``, ``"compiled C, T threads"`` (a batch, or ``"compiled C"`` for one
    case), or ``"compiled C (cached library), T threads"`` (a batch of the virtual machine's model
    through a library a ``compiled=True`` load built)."""

    fast_impulse = False
    """True when :meth:`impulse_point` evaluates (the model's impulse takes q); False sends one
    posture's impulse down the general path (a closed chain's takes every joint)."""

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
            One posture, validated (:func:`impulsekit.inputs.one_posture`).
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
    """Evaluation in casadi's virtual machine, a batch through a fresh compiled library when there is one.

    One case runs through the function's zero-copy buffer (made on first use, one per
    function): the same evaluation as an ordinary call, bit for bit, without converting its
    inputs and outputs to DM. A batch runs through the function's compiled library when
    ``kernels`` finds one fresh in the cache (the C agrees with the virtual machine to
    rounding), else through casadi's map over ``threads`` threads.

    Parameters
    ----------
    functions : dict of str to casadi.Function
        The model's generated functions by name.
    threads : int, default 1
        Threads of a batch (casadi's ``"thread"`` map, or the compiled loop).
    kernels : callable, optional
        ``kernels(name)``: the function's compiled library (:class:`impulsekit.compiled.CompiledLibrary`)
        when the cache holds it fresh, else None; asked once per function.
    """

    def __init__(self, functions: dict[str, ca.Function], threads: int = 1, kernels=None):
        self._functions = functions
        self._batches = MappedBatches(threads)
        self._points: dict[str, BufferedFunction] = {}
        self._find_kernel = kernels
        self._kernels: dict = {}
        self.fast_impulse: bool = has_point_impulse(functions)

    def _kernel(self, name: str):
        if self._find_kernel is None:
            return None
        if name not in self._kernels:
            self._kernels[name] = self._find_kernel(name)
        return self._kernels[name]

    def _point(self, name: str) -> BufferedFunction:
        p = self._points.get(name)
        if p is None:  # two threads may both make one: either is correct, and the dict keeps one
            p = self._points.setdefault(name, BufferedFunction(self._functions[name]))
        return p

    def evaluate(self, name: str, inputs: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        f = self._functions[name]
        if rows == 1:
            self.last_engine = "casadi VM"
            return {k: v[None] for k, v in self._point(name).arrays(inputs).items()}
        kernel = self._kernel(name)
        if kernel is not None:
            self.last_engine = f"compiled C (cached library), {kernel.threads_for(rows)} threads"
            return kernel.evaluate(name, inputs, rows)
        self.last_engine = f"casadi map, {self._batches.threads_for(min(rows, CHUNK))} threads"
        args = {k: a.T for k, a in inputs.items()}  # casadi: one column per case
        return self._batches.evaluate(name, f, args, rows)

    def impulse_point(self, q: list[float], direction: list[float], speed: float, restitution: float,
                      inverse_mass: float) -> tuple[float, float] | None:
        if not self.fast_impulse:
            return None
        self.last_engine = "casadi VM"
        return self._point("impulse").floats(*q, *direction, speed, restitution, inverse_mass)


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
        self._impulse = engine.point("impulse").floats if has_point_impulse(functions) else None
        self.fast_impulse: bool = self._impulse is not None  # the model's impulse takes q, not every joint

    def evaluate(self, name: str, inputs: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        self.last_engine = "compiled C" if rows == 1 else f"compiled C, {self.engine.threads_for(rows)} threads"
        return self.engine.evaluate(name, inputs, rows)

    def impulse_point(self, q: list[float], direction: list[float], speed: float, restitution: float,
                      inverse_mass: float) -> tuple[float, float] | None:
        if self._impulse is None:
            return None
        self.last_engine = "compiled C"
        return self._impulse(*q, *direction, speed, restitution, inverse_mass)


for _cls in (CasadiBackend, CompiledBackend):  # one documented interface: the overrides carry Backend's docstrings
    for _name in ("evaluate", "impulse_point"):
        if _name in vars(_cls):
            vars(_cls)[_name].__doc__ = getattr(Backend, _name).__doc__
