"""The symbolic model in kinematic influence coefficient (KIC) form (docs/math.md), composed.

:class:`SymbolicArm` is a serial model over all joints: kinematics (frames, G and H of the
bodies and the contact point, :mod:`~impulsekit.modeling.symbolic.kinematics`), the body
sums I* and gravity (:mod:`~impulsekit.modeling.symbolic.dynamics`), the closure
constraints (:mod:`~impulsekit.modeling.symbolic.constraints`) and the impulse model
(:mod:`~impulsekit.modeling.symbolic.impulse`), built in that order into one
:class:`~impulsekit.modeling.symbolic.ladder.Ladder`. :class:`ReducedArm` is the impulse
model and dynamics of a closed chain over placeholders for its reduced quantities.
All expressions are referenced to the independent joint set (for a serial arm: all joints);
nothing is simplified. The names of those modules are re-exported here.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import sympy as sp

from impulsekit.modeling.spec.types import ArmSpec
from impulsekit.modeling.symbolic.constraints import closure_constraints
from impulsekit.modeling.symbolic.dynamics import DynamicsModel, body_sums
from impulsekit.modeling.symbolic.impulse import ImpulseDynamics, internal_impulses
from impulsekit.modeling.symbolic.kinematics import ArmKinematics, BodyKin, JointKin, num, num_matrix
from impulsekit.modeling.symbolic.ladder import Ladder

__all__ = [
    "ArmKinematics", "BodyKin", "DynamicsModel", "ImpulseDynamics", "JointKin", "ReducedArm", "SymbolicArm", "num", "num_matrix",
]

log = logging.getLogger(__name__)


class SymbolicArm(ArmKinematics, ImpulseDynamics):
    """Symbolic KIC model of an :class:`~impulsekit.modeling.spec.ArmSpec` (serial chains).

    Attributes hold sympy expressions in the joint symbols ``q`` and the named definitions
    of ``ladder``; use ``ladder.explicit(expr)`` for an expression in ``q`` alone.

    Parameters
    ----------
    spec : ArmSpec
        The validated spec.
    progress : callable, optional
        ``progress(message)``, called once per stage and body.
    """

    def __init__(self, spec: ArmSpec, progress: Callable[[str], None] | None = None):
        ArmKinematics.__init__(self, spec, progress)  # frames, body and contact KICs
        sums = body_sums(self)
        self.inertia, self.gravity = sums.inertia, sums.gravity  # P*: in casadi (impulsekit.modeling.sx.inertia_power)
        self.body_kics: dict[int, tuple] = sums.body_kics  # body index -> (G^c, G^w, point name), for internal impulses
        closure = closure_constraints(self)
        self.closure_rows: list[sp.Expr] = closure.rows
        self.closure_jacobian_rows: list[list[sp.Expr]] = closure.jacobian
        self.closure_hessian_rows: list[list[list[sp.Expr]]] = closure.hessian
        self.closure_labels: list[str] = closure.labels

    def closure_residual(self) -> sp.Matrix:
        """The closure residual h(phi), zero on an assembled posture.

        Returns
        -------
        sympy.Matrix, shape (rows, 1)
            Translation rows (m) and, for welds, rotation rows (rad).
        """
        return sp.Matrix(self.closure_rows)

    def closure_jacobian(self) -> sp.Matrix:
        """The closure Jacobian A = dh/dphi over every joint.

        Returns
        -------
        sympy.Matrix, shape (rows, n)
            ``A[i, k]``.
        """
        return sp.Matrix(self.closure_jacobian_rows)

    def closure_hessian(self) -> sp.Matrix:
        """Rows of the closure, flattened: column k*n + l holds d(A_i,k)/dphi_l.

        Returns
        -------
        sympy.Matrix, shape (rows, n*n)
            The flattened Hessian.
        """
        n = self.n
        return sp.Matrix([[h[k][l] for k in range(n) for l in range(n)] for h in self.closure_hessian_rows])

    def inertia_matrix(self) -> sp.Matrix:
        """I*, the generalized inertia matrix over every joint (eq. 2).

        Returns
        -------
        sympy.Matrix, shape (n, n)
            Symmetric; kg m^2, kg m or kg by joint type.
        """
        return sp.Matrix(self.inertia)

    def gravity_vector(self) -> sp.Matrix:
        """The gravity load: the joint loads that hold the arm still against gravity.

        Returns
        -------
        sympy.Matrix, shape (n, 1)
            N m (revolute) or N (prismatic).
        """
        return sp.Matrix(self.gravity)

    def internal_impulse_model(self, jump: list | None = None, impulse: list | None = None, closure_impulse: list | None = None) -> dict:
        """Impulsive reactions carried by every moving joint at the impact: :func:`~impulsekit.modeling.symbolic.impulse.internal_impulses`.

        Parameters
        ----------
        jump, impulse, closure_impulse : list of sympy.Expr, optional
            A closed chain's joint velocity jump (every joint), external impulse and closure
            impulses (see :func:`~impulsekit.modeling.symbolic.impulse.internal_impulses`);
            default: the serial model's own eq. (6) and (12).

        Returns
        -------
        dict
            ``force`` (n x task rows, N s) and ``moment`` (n x rotation rows, N m s), world axes.
        """
        # cached: the model names its terms in the ladder once (a second function table over
        # the same arm, e.g. for another independent set, reuses them)
        key = tuple(tuple(x) if x is not None else None for x in (jump, impulse, closure_impulse))
        cache = self.__dict__.setdefault("_internal_cache", {})
        if key not in cache:
            cache[key] = internal_impulses(self, jump, impulse, closure_impulse)
        return cache[key]


class ReducedArm(ImpulseDynamics):
    """The impulse model and dynamics over placeholders for the reduced quantities of a closed chain.

    ``inertia`` (I*_aa), ``gravity`` and the contact KIC ``G_a^{v_I}`` are free symbols (and,
    as for every model, the velocity terms of :meth:`dynamics_model`); the export computes their values in casadi from the
    full-coordinate model and the closure (docs/math.md), keeping the A_p solves in
    the casadi graph, and binds them to these symbols.

    Parameters
    ----------
    n : int
        The number of independent joints.
    m : int
        The task dimension (2 planar, 3 spatial).
    """

    def __init__(self, n: int, m: int):
        self.ladder = Ladder()
        self.n, self.m = n, m
        sym = lambda name: sp.Symbol(name, real=True)  # noqa: E731
        self.inertia = [[sym(f"Ia_{min(j, k)}_{max(j, k)}") for k in range(n)] for j in range(n)]
        self.gravity = [sym(f"ga_{j}") for j in range(n)]
        self.jacobian = [[sym(f"Ga_{r}_{k}") for k in range(n)] for r in range(m)]

    def contact_jacobian(self) -> sp.Matrix:
        """The placeholder contact KIC G_a^{v_I}.

        Returns
        -------
        sympy.Matrix, shape (m, n)
            Symbols ``Ga_r_k``.
        """
        return sp.Matrix(self.jacobian)

    def placeholders(self) -> dict[str, list]:
        """Every placeholder symbol, for binding to the reduced casadi quantities.

        Returns
        -------
        dict of str to list
            ``inertia`` (n x n, symmetric: ``Ia_j_k`` with j <= k), ``gravity`` (n) and
            ``jacobian`` (m x n), as nested lists of symbols.
        """
        return {"inertia": self.inertia, "gravity": self.gravity, "jacobian": self.jacobian}
