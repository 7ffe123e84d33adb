"""A loaded model: the generated casadi functions behind a numpy API (no sympy here).

Every method takes one posture ``q`` of shape ``(n,)`` or a batch of shape ``(N, n)``. One
posture goes through the function's zero-copy buffer; a batch is evaluated in bulk by casadi's
``map`` over threads (fixed-size chunks, mapped functions cached), or by the function's
compiled library when a ``compiled=True`` load left it fresh in the cache, never by a Python
loop over postures (:attr:`Model.last_engine` says which). With ``load(..., compiled=True)``
the same functions run as compiled C (:mod:`impulsekit.compiled`): one posture through
casadi's zero-copy buffers, a batch in a C loop over threads; the numpy API and the numbers
stay the same (to rounding).

The parts live beside this module: the input checks in :mod:`impulsekit.inputs`, a closed
chain's assembly in :mod:`impulsekit.assembly`, the two evaluation backends in
:mod:`impulsekit.backends`, and the quantities ``Model`` answers by concept: the dynamics in
:mod:`impulsekit.dynamics` and the impulse in :mod:`impulsekit.impulse` (its two base
classes). This module reads the manifest, validates, assembles and hands the checked inputs
to the backend.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import casadi as ca
import numpy as np

from impulsekit import inputs as valid
from impulsekit.backends import CasadiBackend, CompiledBackend
from impulsekit.batch import MappedBatches  # noqa: F401  (re-exported)
from impulsekit.catalog import bundled_models, resolve  # noqa: F401  (bundled_models: public API)
from impulsekit.core.artifact import load_functions, read_manifest, tool_versions
from impulsekit.core.errors import (
    ArtifactError,
    FunctionNotDerivedError,
    InputError,
    JointLimitError,  # noqa: F401  (JointLimitError: documented here)
)
from impulsekit.dynamics import DynamicsQuantities
from impulsekit.impulse import SINGULAR_RATIO, ImpulseQuantities, ImpulseReport  # noqa: F401  (re-exported)
from impulsekit.inputs import (  # noqa: F401  (MATERIALS, DEFAULT_WORKPIECE, workpiece, workpiece_inverse_mass and the bounds: public here too)
    DEFAULT_WORKPIECE,
    MATERIALS,
    MAX_JOINT_LOAD,
    MAX_JOINT_VALUE,
    MAX_SPEED,
    MIN_WORKPIECE_MASS,
    check_bounded,
    real_array,
    scalar,
    short,
    workpiece,
    workpiece_inverse_mass,
)
from impulsekit.limits import LIMIT_TOLERANCE, binding_limits, check, within  # noqa: F401  (LIMIT_TOLERANCE, within: re-exported)
from impulsekit.parameters import ParameterTable, bind_functions

log = logging.getLogger(__name__)

def load(name_or_path: str | os.PathLike, compiled: bool = False, params: dict[str, float] | None = None) -> Model:
    """Load a generated model, verifying its manifest against its files.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A bundled model name (``"human_arm"``, ``"testbed"``) or a ``generated/<model>/`` path.
    compiled : bool, default False
        Evaluate through the model's exported C, compiled once and cached, one library per
        function: the impulse's at the load, any other function's at its first call (see
        :mod:`impulsekit.compiled`; the cache is ``$IMPULSEKIT_CACHE``, else
        ``$XDG_CACHE_HOME/impulsekit``, else ``~/.cache/impulsekit``). A failing compiler
        raises :class:`impulsekit.compiled.CompileError` with its stderr; without a compiler the
        model stays on casadi's virtual machine and a warning is logged (``Model.compiled``
        tells which).
    params : dict of str to float, optional
        A parametric model (a spec with ``[parameters]``): values by parameter name, each within
        its bounds; the others keep their defaults (default: every default). See
        :mod:`impulsekit.parameters`.

    Returns
    -------
    Model
        The loaded model; loading never runs code from the folder. Every file is checked at the
        load (its sha256, its record's head and operations); each function is built from the
        bytes checked when it is first used (:func:`impulsekit.core.artifact.load_functions`).

    Raises
    ------
    ArtifactError
        The folder is not a model, or its files do not match the manifest's hashes.

    Examples
    --------
    >>> import impulsekit as ik
    >>> m = ik.load("human_arm")
    >>> m.name, m.n, m.planar
    ('human_arm', 3, True)
    >>> m.independent
    ('arm/shoulder', 'arm/elbow', 'arm/wrist')
    """
    path = resolve(name_or_path)
    before = _identity(path)
    try:
        return Model(path, compiled=compiled, params=params)
    except ArtifactError:
        # a derive swapped a new model into the folder while it was read (its manifest from one,
        # a function from the other): read the folder now in place, once
        if _identity(path) == before:
            raise
        return Model(path, compiled=compiled, params=params)


def _identity(path: Path) -> tuple[int, int] | None:
    """The folder's (device, inode): a derive's swap puts another folder at the same path."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino


class Model(DynamicsQuantities, ImpulseQuantities):
    """A generated model loaded for evaluation (see :func:`load`).

    Every method takes one posture ``q`` of shape ``(n,)`` (independent joints, rad or m) or a
    batch ``(N, n)``; vectors in the task space have m = 2 (planar) or 3 (spatial) components in
    the base frame.

    Parameters
    ----------
    path : pathlib.Path
        The model folder (``manifest.json`` and its ``.casadi`` files).
    compiled : bool, default False
        Evaluate through compiled C (see :func:`load`).
    params : dict of str to float, optional
        A parametric model's parameter values (see :func:`load`).
    """

    def __init__(self, path: Path, compiled: bool = False, params: dict[str, float] | None = None):
        self.path = Path(path)
        self.manifest = read_manifest(self.path)
        mf = self.manifest
        self.name: str = mf["model"]
        # every joint of every chain; the posture q of the API is the independent set (all joints
        # of a serial arm); a closed chain's dependent joints are assembled from it
        self.joints: tuple[str, ...] = tuple(mf["joints"])
        self.n_joints = len(self.joints)
        self.all_joint_types: tuple[str, ...] = tuple(mf["joint_types"])
        self.joint_limits = np.array([[float(lo), float(hi)] for lo, hi in mf["limits"]], dtype=float).reshape(self.n_joints, 2)
        self.closed: bool = bool(mf.get("closed", False))
        closure = mf.get("closure") or {}
        self.independent_index: list[int] = list(closure.get("independent_index", range(self.n_joints)))
        self.independent: tuple[str, ...] = tuple(self.joints[i] for i in self.independent_index)
        self.joint_types: tuple[str, ...] = tuple(self.all_joint_types[i] for i in self.independent_index)
        self.n = len(self.independent)
        self.limits = self.joint_limits[self.independent_index]
        self.posture_input = "joints" if self.closed else "q"
        self.task_dim: int = int(mf["task_dim"])
        self.planar: bool = bool(mf["planar"])
        self.spec: dict = mf.get("spec", {})
        self.total_mass = sum(lk["mass"] for ch in self.spec.get("chains", []) for lk in ch["links"]) or 1.0
        tools = tool_versions()
        if mf["tools"].get("casadi") != tools["casadi"]:
            log.warning("%s was generated with casadi %s, running %s", self.path, mf["tools"].get("casadi"), tools["casadi"])
        self.parameters = ParameterTable.from_manifest(mf)
        self.params = self.parameters.values(params, self.name)  # the defaults unless params says otherwise
        if compiled and len(self.parameters):
            log.warning("%s: the compiled C takes p at run time, which this loader does not pass yet: evaluating on casadi", self.name)
            compiled = False
        self._compiled = None  # the compiled library (impulsekit.compiled.CompiledModel), when there is one
        # every file verified against the manifest and each record's head (name, arguments, shapes) checked
        # now; each function's graph is read on its first use (core.artifact.LazyFunctions)
        self._functions = load_functions(self.path, mf)
        if compiled:
            from impulsekit.compiled import compile_model

            self._compiled = compile_model(self)  # builds the eager functions' libraries (the impulse's) now
        self._parametric = self._functions
        if len(self.parameters):  # every function at these values, so the rest of the API is unchanged
            self._functions = bind_functions(self._functions, self.params)
        self._chain = self._assembler = None
        if self.closed:
            from impulsekit.assembly import ClosedChain

            # mimic joints are linear rows of the closure (q_m = k q_j + offset): never wrapped by 2 pi
            mimic = {self.joints.index(m["joint"]) for m in mf.get("mimic", []) if m.get("joint") in self.joints}
            self._chain = ClosedChain(self.name, self._functions["closure"], closure, self.all_joint_types, self.joint_limits, mimic)
            self._assembler = self._chain.assembler
        self.last_assembly = None
        if self._compiled is None:
            from impulsekit.compiled import default_threads

            # a parametric model's functions are bound to its p; a cached library takes p as an input: never used for them
            kernels = None if len(self.parameters) else self._cached_kernel
            self._backend = CasadiBackend(self._functions, threads=default_threads(), kernels=kernels)
        else:
            self._backend = CompiledBackend(self._compiled, self._functions)

    def _cached_kernel(self, name: str):
        """Function ``name``'s compiled library when the cache holds it fresh (:func:`impulsekit.compiled.cached_library`), else None."""
        from impulsekit.compiled import cached_library

        return cached_library(self, name)

    def __repr__(self) -> str:
        backend = ", compiled C" if self.compiled else ""
        joints = f"{self.n_joints} joints, {self.n} independent" if self.closed else f"{self.n} joints"
        return f"<impulsekit model {self.name!r}: {joints}, {'planar' if self.planar else 'spatial'}{backend}, {self.path}>"

    @property
    def compiled(self) -> bool:
        """True when evaluation runs through compiled C (``load(..., compiled=True)`` with a compiler)."""
        return self._backend.compiled

    @property
    def last_engine(self) -> str:
        """What evaluated this model's last call, the provenance of its numbers (:attr:`impulsekit.backends.Backend.last_engine`).

        A batch of a model loaded without ``compiled=True`` runs through the function's
        compiled library when a ``compiled=True`` load (in any process) left it fresh in the
        cache (``"compiled C (cached library), T threads"``), else casadi's map over threads
        (``"casadi map, T threads"``).
        """
        return self._backend.last_engine

    # ------------------------------------------------------------------ plumbing
    @property
    def function_names(self) -> list[str]:
        """Names of the model's generated casadi functions, sorted."""
        return sorted(self._functions)

    def function(self, name: str) -> ca.Function:
        """The casadi function ``name`` (symbolic use: NLPs, further code generation).

        Parameters
        ----------
        name : str
            A generated function's name (see :attr:`function_names`).

        Returns
        -------
        casadi.Function
            The function, inputs and outputs named as in the manifest.
        """
        try:
            return self._functions[name]
        except KeyError:
            omitted = self.manifest.get("omitted_functions") or {}
            if name in omitted:  # derive left it out (e.g. inertia_power above 30 joints): say how to get it
                raise FunctionNotDerivedError(f"{self.path}: {name}: {omitted[name]}") from None
            raise ArtifactError(f"{self.path}: no function {name!r}; has {', '.join(self.function_names)}") from None

    def parametric_function(self, name: str) -> ca.Function:
        """The generated function ``name`` as derived: with the input ``p`` of a parametric model.

        Parameters
        ----------
        name : str
            A generated function's name.

        Returns
        -------
        casadi.Function
            The function with ``p`` among its inputs (for a model without parameters, :meth:`function`).
        """
        self.function(name)  # the same errors for a name that is not there
        return self._parametric[name]

    def _q(self, q, name: str = "q", joints=None, guess=None, check_limits: bool = True) -> tuple[np.ndarray, bool]:
        """The posture the generated functions take: q itself, or a closed chain's assembled joints.

        For a closed chain, ``joints`` (every joint) bypasses the assembly and is checked
        against the closure; otherwise the dependent joints are assembled from ``q`` (starting
        from ``guess``, every joint, to pick the branch). One posture that does not assemble
        raises :class:`impulsekit.assembly.AssemblyError`; in a batch its row is NaN and
        ``last_assembly.assembled`` is False there. With ``check_limits`` a posture outside
        the joint limits raises :class:`JointLimitError` (see :meth:`check_limits`).
        """
        if self.closed and joints is not None:
            a, batch = valid.every_joint(joints, self.joints)
            self._chain.check_closes(a)
            if check_limits:
                self.check_limits(a, every_joint=True, batch=batch, name="joints")
            return a, batch
        a = self._vecn(q, name)
        batch = np.ndim(q) == 2
        if check_limits:
            self.check_limits(a, batch=batch, name=name)
        if not self.closed:
            return a, batch
        asm = self.assemble(a, guess)
        if not batch and not asm.assembled[0]:
            self._chain.raise_unassembled(a, asm)
        return asm.joints, batch

    def _limit_table(self, every_joint: bool) -> list[tuple[int, str, float, float, str]]:
        cache = self.__dict__.setdefault("_limit_tables", {})
        if every_joint not in cache:
            cache[every_joint] = binding_limits(self, every_joint)
        return cache[every_joint]

    def _posture_range(self, check_limits: bool) -> tuple[list[float], list[float]]:
        """(lo, hi) of one posture's every column (:func:`impulsekit.inputs.posture_range`), with or without the limits."""
        cache = self.__dict__.setdefault("_posture_ranges", {})
        if check_limits not in cache:
            cache[check_limits] = valid.posture_range(self.n, self._limit_table(False) if check_limits else [], LIMIT_TOLERANCE)
        return cache[check_limits]

    def check_limits(self, q, *, every_joint: bool = False, batch: bool | None = None, name: str = "q") -> None:
        """Raise :class:`JointLimitError` when a posture ``q`` puts a joint outside its limits.

        The rule (tolerance, full-turn joints, the message) is :func:`impulsekit.limits.check`.

        Parameters
        ----------
        q : array_like, shape (n,) or (N, n)
            Postures, rad or m: the independent joints, or every joint with ``every_joint``.
        every_joint : bool, optional
            ``q`` holds every joint of a closed chain.
        batch : bool or None, optional
            Word the message for a batch (the count and first offending row); default: ``q`` is 2-D.
        name : str, optional
            The argument's name in the message.

        Raises
        ------
        JointLimitError
            A joint is outside its limits (beyond ``LIMIT_TOLERANCE``).
        """
        check(self.name, self._limit_table(every_joint), q, batch=batch, name=name)

    def _vecn(self, q, name: str) -> np.ndarray:
        return valid.joint_values(q, self.n, self.independent, name)

    def _vectors(self, v, n_rows: int, name: str, speed: bool = False) -> np.ndarray:
        return valid.vectors(v, n_rows, self.task_dim, name, speed=speed)

    def _direction(self, d, n_rows: int) -> np.ndarray:
        return valid.direction(d, n_rows, self.task_dim)

    def assemble(self, q, guess=None):
        """Assemble a closed chain: :class:`impulsekit.assembly.Assembly` with NaN where it fails.

        Dependent joints are wrapped into (and checked against) their limits; an assembly
        outside them, or at a parallel singularity, counts as not assembled.

        Parameters
        ----------
        q : array_like, shape (n,) or (N, n)
            Independent joint values, rad or m.
        guess : array_like, shape (n_joints,), optional
            Starting point of the Newton solve (every joint), which picks the branch.

        Returns
        -------
        impulsekit.assembly.Assembly
            Every joint, shape (N, n_joints), with flags and residuals per row (N = 1 for one
            posture). A serial arm returns q itself, assembled everywhere.
        """
        a = self._vecn(q, "q")
        if not self.closed:
            from impulsekit.assembly import Assembly

            return Assembly(a, np.ones(len(a), dtype=bool), np.zeros(len(a)), np.ones(len(a)))
        self.last_assembly = self._chain.assemble(a, guess)
        return self.last_assembly

    def evaluate(self, name: str, **inputs) -> dict[str, np.ndarray]:
        """Evaluate function ``name`` for one set of inputs or a batch.

        Each input is a vector (one case) or an (N, size) array (one row per case); one-row
        inputs are broadcast.

        Parameters
        ----------
        name : str
            A generated function's name.
        **inputs : array_like
            The function's inputs by name, each shape (size,) or (N, size).

        Returns
        -------
        dict of str to ndarray
            Every output as an (N, rows, cols) array, N >= 1.

        Examples
        --------
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> out = m.evaluate("effective_mass", q=[0.3, 1.2, 0.0], direction=[1, 0])
        >>> sorted(out), out["effective_mass"].shape
        (['effective_mass', 'mobility'], (1, 1, 1))
        >>> round(float(out["effective_mass"][0, 0, 0]), 4)
        0.4895
        >>> m.evaluate("effective_mass", q=[[0.3, 1.2, 0.0], [0.2, 1.0, 0.1]], direction=[1, 0])["mobility"].shape  # direction broadcast
        (2, 1, 1)
        """
        f = self.function(name)
        if self.closed and "q" in inputs and "joints" not in inputs and f.n_in() and f.name_in(0) == "joints":
            inputs["joints"] = inputs.pop("q")  # callers pass the assembled posture as q
        rows = 1
        cols = {}
        for i in range(f.n_in()):
            nm = f.name_in(i)
            if nm not in inputs:
                raise InputError(f"{name}: missing input {nm!r}")
            a = real_array(inputs[nm], f"{name}: input {nm!r}")
            size = f.numel_in(i)
            a = a.reshape(1, 1) if a.ndim == 0 else np.atleast_2d(a)
            if a.ndim != 2 or a.shape[1] != size:
                raise InputError(f"{name}: input {nm!r}: expected {size} value{'s' if size != 1 else ''} per case, got shape {np.shape(inputs[nm])}")
            if a.shape[0] == 0:
                raise InputError(f"{name}: input {nm!r}: expected at least one case, got an empty batch")
            cols[nm] = a
            rows = max(rows, a.shape[0])
        for nm, a in cols.items():
            if a.shape[0] not in (1, rows):
                raise InputError(f"{name}: input {nm!r} has {a.shape[0]} rows, expected 1 or {rows}")
        return self._backend.evaluate(name, cols, rows)


    def _single(self, name: str, q, joints=None, guess=None, check_limits: bool = True, **inputs) -> np.ndarray:
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        out = self.evaluate(name, q=qa, **inputs)
        (val,) = out.values()
        return val if batch else val[0]
