"""A loaded model: the generated casadi functions behind a numpy API (no sympy here).

Every method takes one posture ``q`` of shape ``(n,)`` or a batch of shape ``(N, n)``. A
batch is evaluated in bulk by casadi's ``map`` (fixed-size chunks, mapped functions cached),
never by a Python loop over postures. With ``load(..., compiled=True)`` the same functions
run as compiled C instead (:mod:`impulsekit.compiled`): one posture through casadi's zero-copy
buffers, a batch in a C loop over threads; the numpy API and the numbers stay the same.

The parts live beside this module: the input checks in :mod:`impulsekit.inputs`, a closed
chain's assembly in :mod:`impulsekit.assembly`, the two evaluation backends in
:mod:`impulsekit.backends`. ``Model`` reads the manifest, validates, assembles, hands the
checked inputs to its backend and turns the outputs into the documented quantities.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from impulsekit import inputs as valid
from impulsekit.backends import CasadiBackend, CompiledBackend
from impulsekit.batch import MappedBatches  # noqa: F401  (re-exported)
from impulsekit.catalog import bundled_models, resolve  # noqa: F401  (bundled_models: public API)
from impulsekit.core.artifact import load_functions, read_manifest, tool_versions
from impulsekit.core.docs import fill_doc
from impulsekit.core.errors import (
    ArtifactError,
    FunctionNotDerivedError,
    InputError,
    JointLimitError,  # noqa: F401  (JointLimitError: documented here)
)
from impulsekit.inputs import (  # noqa: F401  (MATERIALS, workpiece, workpiece_inverse_mass and the bounds: public here too)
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
from impulsekit.limits import LIMIT_TOLERANCE, binding_limits, check, within  # noqa: F401  (LIMIT_TOLERANCE: re-exported)

log = logging.getLogger(__name__)

DEFAULT_WORKPIECE = "soft"
"""The workpiece every entry point (API and command line) assumes when none is given: the
paper's soft material, M_c = 0.35 kg. impulsekit models sawing, where the saw cuts a chip of
finite effective mass (eq. 14); a rigid wall (eq. 13) is the limit case, and against it the
impulse is unbounded at a kinematic singularity, so it is a poor silent default."""

SINGULAR_RATIO = 1e10
"""A posture is singular along n when the arm's effective mass along n exceeds this many
times the arm's total mass: the arm cannot move along n (a kinematic singularity)."""

_Q = """\
q : array_like, shape (n,) or (N, n)
    Independent joint values, rad (revolute) or m (prismatic); a batch has one posture a row."""
_POSTURE_OPTIONS = """\
joints : array_like, shape (n_joints,) or (N, n_joints), optional
    Closed chains only: every joint, already assembled (checked against the closure).
guess : array_like, shape (n_joints,), optional
    Closed chains only: the assembly's starting point, which picks the branch.
check_limits : bool, default True
    Refuse a posture outside the joint limits (:class:`JointLimitError`); False evaluates it anyway."""
_DIRECTION = """\
direction : array_like, shape (2,) or (3,)
    Contact normal n in the base frame (normalised here), the direction of the stroke."""
_CONTACT = """\
workpiece_mass : float or {"soft", "hard", "wall"}, default DEFAULT_WORKPIECE ("soft")
    The workpiece's (chip's) effective mass M_c, kg: ``"soft"`` 0.35, ``"hard"`` 0.7, ``inf``
    or ``"wall"`` for a rigid wall (eq. 13).
restitution : float, default 0.0
    Coefficient of restitution e in [0, 1] (eq. 12)."""
_posture_doc = fill_doc(q=_Q, posture_options=_POSTURE_OPTIONS, posture_parameters=_Q + "\n" + _POSTURE_OPTIONS, direction=_DIRECTION,
                        contact=_CONTACT)
"""The posture-taking methods' shared parameters: ``{q}``, ``{posture_options}`` (joints, guess,
check_limits), ``{posture_parameters}`` (both), ``{direction}``, ``{contact}`` (workpiece_mass, restitution)."""


def load(name_or_path: str | os.PathLike, compiled: bool = False) -> Model:
    """Load a generated model, verifying its manifest against its files.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A bundled model name (``"human_arm"``, ``"testbed"``) or a ``generated/<model>/`` path.
    compiled : bool, default False
        Evaluate through the model's exported C, compiled once and cached (see
        :mod:`impulsekit.compiled`; the cache is ``$IMPULSEKIT_CACHE``, else
        ``$XDG_CACHE_HOME/impulsekit``, else ``~/.cache/impulsekit``). A failing compiler
        raises :class:`impulsekit.compiled.CompileError` with its stderr; without a compiler the
        model stays on casadi's virtual machine and a warning is logged (``Model.compiled``
        tells which).

    Returns
    -------
    Model
        The loaded model; loading never runs code from the folder.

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
    return Model(resolve(name_or_path), compiled=compiled)


@dataclass(frozen=True)
class ImpulseReport:
    """The impulse model at one posture or a batch (arrays with a leading N axis).

    Parameters
    ----------
    impulse : float or ndarray, shape (N,)
        F_imp, eq. (19), N s, non-negative (inf when ``singular`` against a rigid wall).
    impulse_vector : ndarray, shape (m,) or (N, m)
        F~_I, eq. (12), the impulse on the arm at the contact in the base frame, N s.
    velocity_jump : ndarray, shape (n,) or (N, n)
        Joint velocity jump, eq. (6), rad/s or m/s.
    effective_mass : float or ndarray, shape (N,)
        The arm's effective mass along n, kg (inf when singular).
    mobility : float or ndarray, shape (N,)
        n^T G I*^-1 G^T n, 1/kg.
    singular : bool or ndarray, shape (N,)
        The arm cannot move along n at this posture (see ``SINGULAR_RATIO``).
    """

    impulse: np.ndarray | float
    impulse_vector: np.ndarray
    velocity_jump: np.ndarray
    effective_mass: np.ndarray | float
    mobility: np.ndarray | float
    singular: np.ndarray | bool


class Model:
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
    """

    def __init__(self, path: Path, compiled: bool = False):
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
        self._functions: dict[str, ca.Function] = load_functions(self.path, mf)
        for fname, entry in mf["functions"].items():
            f = self._functions[fname]
            names = [f.name_in(i) for i in range(f.n_in())]
            if names != [i["name"] for i in entry["inputs"]]:
                raise ArtifactError(f"{self.path / entry['file']}: inputs: expected {[i['name'] for i in entry['inputs']]} from the manifest, got {names}")
        self._chain = self._assembler = None
        if self.closed:
            from impulsekit.assembly import ClosedChain

            # mimic joints are linear rows of the closure (q_m = k q_j + offset): never wrapped by 2 pi
            mimic = {self.joints.index(m["joint"]) for m in mf.get("mimic", []) if m.get("joint") in self.joints}
            self._chain = ClosedChain(self.name, self._functions["closure"], closure, self.all_joint_types, self.joint_limits, mimic)
            self._assembler = self._chain.assembler
        self.last_assembly = None
        self._compiled = None  # the compiled library (impulsekit.compiled.CompiledModel), when there is one
        if compiled:
            from impulsekit.compiled import compile_model

            self._compiled = compile_model(self)
        self._backend = CasadiBackend(self._functions) if self._compiled is None else CompiledBackend(self._compiled, self._functions)

    def __repr__(self) -> str:
        backend = ", compiled C" if self.compiled else ""
        joints = f"{self.n_joints} joints, {self.n} independent" if self.closed else f"{self.n} joints"
        return f"<impulsekit model {self.name!r}: {joints}, {'planar' if self.planar else 'spatial'}{backend}, {self.path}>"

    @property
    def compiled(self) -> bool:
        """True when evaluation runs through compiled C (``load(..., compiled=True)`` with a compiler)."""
        return self._backend.compiled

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

    # ------------------------------------------------------------------ model quantities
    @_posture_doc
    def inertia(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The generalised inertia matrix I* (KIC form, eq. 2).

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (n, n) or (N, n, n)
            I*, kg m^2 (mixed units for prismatic joints).
        """
        return self._single("inertia", q, joints, guess, check_limits)

    @_posture_doc
    def inertia_power(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The inertia power array P* of eq. (2).

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (n, n, n) or (N, n, n, n)
            ``P[j, k, l]``: the velocity-product term of joint j for joints k, l.
        """
        self.function("inertia_power")  # derived without P* (FunctionNotDerivedError): said before any assembly
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        p = self.evaluate("inertia_power", q=qa)["inertia_power"].reshape(-1, self.n, self.n, self.n)
        return p if batch else p[0]

    @_posture_doc
    def gravity(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The joint load holding the arm against gravity.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (n,) or (N, n)
            Joint torques in N m (forces in N for prismatic joints).
        """
        return self._single("gravity", q, joints, guess, check_limits)[..., 0]

    @_posture_doc
    def contact_jacobian(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The contact point's kinematic influence coefficients G^{v_I}.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (m, n) or (N, m, n)
            Contact velocity per joint velocity in the base frame, m/rad (or m/m).
        """
        return self._single("contact_jacobian", q, joints, guess, check_limits)

    @_posture_doc
    def contact_hessian(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The contact point's second-order coefficients H^{v_I}.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (m, n, n) or (N, m, n, n)
            ``H[:, k, l] = dG[:, k]/dphi_l`` in the base frame.
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        h = self.evaluate("contact_hessian", q=qa)["contact_hessian"].reshape(-1, self.task_dim, self.n, self.n)
        return h if batch else h[0]

    @_posture_doc
    def contact_position(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The contact point in the base frame.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (m,) or (N, m)
            Position, m.
        """
        return self._single("contact_position", q, joints, guess, check_limits)[..., 0]

    @_posture_doc
    def contact_orientation(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The contact link's orientation in the base frame.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        float or ndarray
            Planar: the contact link angle in rad (scalar or (N,)); spatial: the rotation matrix,
            shape (3, 3) or (N, 3, 3).
        """
        val = self._single("contact_orientation", q, joints, guess, check_limits)
        return val[..., 0, 0] if self.planar else val

    @_posture_doc
    def body_positions(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Frame origins and centres of mass in the base frame.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        origins : ndarray, shape (m, frames) or (N, m, frames)
            Joint frame origins, m.
        centres : ndarray, shape (m, links) or (N, m, links)
            Link centres of mass, m.
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        out = self.evaluate("body_positions", q=qa)
        o, c = out["frame_origins"], out["com_positions"]
        return (o, c) if batch else (o[0], c[0])

    @_posture_doc
    def inverse_dynamics(self, q, qd, qdd, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """Joint loads T = I* phi'' + phi'^T P* phi' + gravity (eq. 2).

        Parameters
        ----------
        {q}
        qd : array_like, shape (n,) or (N, n)
            Joint velocities, rad/s or m/s.
        qdd : array_like, shape (n,) or (N, n)
            Joint accelerations, rad/s^2 or m/s^2.
        {posture_options}

        Returns
        -------
        ndarray, shape (n,) or (N, n)
            Joint loads, N m (N for prismatic joints).
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        out = self.evaluate("inverse_dynamics", q=qa, qd=self._vecn(qd, "qd"), qdd=self._vecn(qdd, "qdd"))["tau"][..., 0]
        return out if batch else out[0]

    @_posture_doc
    def forward_dynamics(self, q, qd, tau, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """Joint accelerations under joint loads: phi'' = I*^-1 (T - phi'^T P* phi' - gravity).

        Parameters
        ----------
        {q}
        qd : array_like, shape (n,) or (N, n)
            Joint velocities, rad/s or m/s.
        tau : array_like, shape (n,) or (N, n)
            Joint loads, N m (N for prismatic joints).
        {posture_options}

        Returns
        -------
        ndarray, shape (n,) or (N, n)
            Joint accelerations, rad/s^2 or m/s^2.
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        out = self.evaluate("forward_dynamics", q=qa, qd=self._vecn(qd, "qd"), tau=self._vecn(tau, "tau"))["qdd"][..., 0]
        return out if batch else out[0]

    # ------------------------------------------------------------------ impulse
    def _flag(self, mobility: np.ndarray) -> np.ndarray:
        return mobility * self.total_mass * SINGULAR_RATIO <= 1.0

    @_posture_doc
    def impulse(self, q, direction, speed: float = 0.6, workpiece_mass: float | str = DEFAULT_WORKPIECE, restitution: float = 0.0, *, joints=None, guess=None, check_limits: bool = True):
        """The impulse measure F_imp of eq. (19), N s.

        At a posture where the arm cannot move along n (see :meth:`impulse_report`) the
        rigid-wall impulse is ``inf``. A posture outside the joint limits raises
        :class:`JointLimitError` unless ``check_limits=False`` (every posture-taking method takes it).

        Parameters
        ----------
        {q}
        {direction}
        speed : float, default 0.6
            Contact speed |v_I| along n, m/s.
        {contact}
        {posture_options}

        Returns
        -------
        float or ndarray, shape (N,)
            F_imp in N s: a float for one posture, (N,) for a batch.

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> f = m.impulse([0.3, 1.2, 0.0], direction=(1, 0), speed=0.6, workpiece_mass="soft")
        >>> 0 < f < 0.6 * 0.35  # bounded by the workpiece's own momentum M_c |v_I|
        True
        >>> m.impulse(np.array([[0.3, 1.2, 0.0], [0.2, 1.0, 0.1]]), (1, 0)).shape
        (2,)
        """
        if joints is None and self._backend.fast_impulse:
            fast = self._impulse_point(q, direction, speed, workpiece_mass, restitution, check_limits)
            if fast is not None:
                return fast
        rep = self.impulse_report(q, direction, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution, vector=False,
                                  joints=joints, guess=guess, check_limits=check_limits)
        return rep.impulse

    def _impulse_point(self, q, direction, speed, workpiece_mass, e, check_limits: bool = True) -> float | None:
        """:meth:`impulse` at one valid posture in plain Python floats: the backend's fast path.

        Returns None for anything but one well-formed case the validators accept; the general
        path then evaluates it or raises the usual error (in its own order of checks), so both
        paths accept and reject the same inputs.
        """
        qs, ds = valid.joint_floats(q, self.n), valid.direction_floats(direction, self.task_dim)
        if qs is None or ds is None or (check_limits and not within(self._limit_table(False), qs)):
            return None  # the general path assembles the batch, or raises the shape, bound or limit error
        try:
            v, e, inv_mc = valid.contact_speed(speed), valid.restitution(e), workpiece_inverse_mass(workpiece_mass)
        except InputError:
            return None
        out = self._backend.impulse_point(qs, ds, v, e, inv_mc)
        if out is None:
            return None
        imp, mob = out
        if mob * self.total_mass * SINGULAR_RATIO <= 1.0:  # self._flag, for one case
            if inv_mc == 0.0:
                return math.inf if v > 0 else 0.0
            return (1 + e) * v / inv_mc
        return imp

    @_posture_doc
    def impulse_report(
        self,
        q,
        direction,
        speed: float = 0.6,
        workpiece_mass: float | str = DEFAULT_WORKPIECE,
        restitution: float = 0.0,
        object_velocity=None,
        vector: bool = True,
        *,
        joints=None,
        guess=None,
        check_limits: bool = True,
    ) -> ImpulseReport:
        """Impulse, impulse vector, velocity jump, effective mass and the singularity flag.

        The contact moves at ``speed`` along ``direction`` (v_I = |v_I| n, eq. 19); the
        workpiece moves at ``object_velocity`` (default at rest, eq. 14).

        Parameters
        ----------
        {q}
        {direction}
        speed : float, default 0.6
            Contact speed |v_I| along n, m/s.
        {contact}
        object_velocity : array_like, shape (m,), optional
            The workpiece's velocity v_c in the base frame, m/s (default at rest).
        vector : bool, default True
            Also compute the impulse vector and the velocity jump (False leaves them NaN, faster
            for large batches).
        {posture_options}

        Returns
        -------
        ImpulseReport
            Floats for one posture, arrays with a leading N axis for a batch.

        Examples
        --------
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> r = m.impulse_report([0.3, 1.2, 0.0], direction=(1, 0), workpiece_mass="wall")
        >>> bool(r.singular), r.impulse_vector.shape, r.velocity_jump.shape
        (False, (2,), (3,))
        >>> abs(r.impulse - r.effective_mass * 0.6) < 1e-9  # rigid wall: F_imp = m_eff |v_I|
        True
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        rows = qa.shape[0]
        n = self._direction(direction, rows)
        speed = valid.contact_speed(speed)
        e = valid.restitution(restitution)
        inv_mc = workpiece_inverse_mass(workpiece_mass)
        out = self.evaluate("impulse", q=qa, direction=n, speed=speed, restitution=e, workpiece_inverse_mass=inv_mc)
        mob = out["mobility"].reshape(rows)
        imp = out["impulse"].reshape(rows)
        singular = self._flag(mob)
        with np.errstate(divide="ignore"):
            meff = np.where(singular, np.inf, 1.0 / np.where(singular, 1.0, mob))
        if inv_mc == 0.0:
            imp = np.where(singular, np.inf if speed > 0 else 0.0, imp)
        else:
            # the rigid arm moves nothing along n: the workpiece's mass alone takes the blow
            imp = np.where(singular, (1 + e) * speed / inv_mc, imp)
        if vector:
            vc = np.zeros((1, self.task_dim)) if object_velocity is None else self._vectors(object_velocity, rows, "object_velocity", speed=True)
            vo = self.evaluate(
                "impulse_vector", q=qa, direction=n, velocity=speed * n, object_velocity=vc, restitution=e, workpiece_inverse_mass=inv_mc
            )
            jump = vo["velocity_jump"][..., 0]
            # v_I = |v_I| n: F~_I = -F_imp n (eq. 12); written so that inf * 0 stays 0
            with np.errstate(invalid="ignore"):
                fvec = np.where(n == 0.0, 0.0, -imp[:, None] * n)
            bad = singular & (inv_mc == 0.0)
            if np.any(bad):
                jump = np.where(bad[:, None], np.nan, jump)
        else:
            fvec = np.full((rows, self.task_dim), np.nan)
            jump = np.full((rows, self.n), np.nan)
        if batch:
            return ImpulseReport(imp, fvec, jump, meff, mob, singular)
        return ImpulseReport(float(imp[0]), fvec[0], jump[0], float(meff[0]), float(mob[0]), bool(singular[0]))

    @_posture_doc
    def impulse_vector(self, q, direction, velocity, object_velocity=None, workpiece_mass: float | str = DEFAULT_WORKPIECE, restitution: float = 0.0, *, joints=None, guess=None, check_limits: bool = True):
        """Eq. (12): the impulse on the arm and the joint velocity jump for a general contact velocity.

        At a posture singular along n (see :meth:`impulse_report`) against a rigid wall the
        impulse is unbounded, as in :meth:`impulse_report`: F~_I is ``-inf * n`` for an approach
        speed (v_I - v_c) . n > 0 (``+inf * n`` for a negative one, 0 for none), 0 in every
        component where n is 0, and the velocity jump is NaN.

        Parameters
        ----------
        {q}
        {direction}
        velocity : array_like, shape (m,) or (N, m)
            The contact point's velocity v_I in the base frame, m/s.
        object_velocity : array_like, shape (m,), optional
            The workpiece's velocity v_c in the base frame, m/s (default at rest).
        {contact}
        {posture_options}

        Returns
        -------
        impulse_vector : ndarray, shape (m,) or (N, m)
            F~_I on the arm at the contact, base frame, N s.
        velocity_jump : ndarray, shape (n,) or (N, n)
            Joint velocity jump of eq. (6), rad/s or m/s.
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        rows = qa.shape[0]
        n = self._direction(direction, rows)
        v = self._vectors(velocity, rows, "velocity", speed=True)
        vc = np.zeros((1, self.task_dim)) if object_velocity is None else self._vectors(object_velocity, rows, "object_velocity", speed=True)
        inv_mc = workpiece_inverse_mass(workpiece_mass)
        out = self.evaluate(
            "impulse_vector", q=qa, direction=n, velocity=v, object_velocity=vc,
            restitution=valid.restitution(restitution), workpiece_inverse_mass=inv_mc,
        )
        fvec, jump = out["impulse_vector"][..., 0], out["velocity_jump"][..., 0]
        if inv_mc == 0.0:
            bad = self._flag(self.evaluate("effective_mass", q=qa, direction=n)["mobility"].reshape(rows))
            if np.any(bad):
                approach = np.sign(np.sum((v - vc) * n, axis=1))
                with np.errstate(invalid="ignore"):
                    unbounded = np.where((n == 0.0) | (approach[:, None] == 0.0), 0.0, -approach[:, None] * np.inf * n)
                fvec = np.where(bad[:, None], unbounded, fvec)
                jump = np.where(bad[:, None], np.nan, jump)
        return (fvec, jump) if batch else (fvec[0], jump[0])

    @_posture_doc
    def effective_mass(self, q, direction, *, joints=None, guess=None, check_limits: bool = True):
        """The arm's effective mass along n, 1 / (n^T G I*^-1 G^T n).

        Parameters
        ----------
        {q}
        {direction}
        {posture_options}

        Returns
        -------
        float or ndarray, shape (N,)
            Effective mass, kg (inf when singular).
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        n = self._direction(direction, qa.shape[0])
        mob = self.evaluate("effective_mass", q=qa, direction=n)["mobility"].reshape(-1)
        with np.errstate(divide="ignore"):
            meff = np.where(self._flag(mob), np.inf, 1.0 / np.where(self._flag(mob), 1.0, mob))
        return meff if batch else float(meff[0])
