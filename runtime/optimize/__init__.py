"""Constrained posture optimisation: the posture that maximises the external impulse.

For a given contact direction n, speed |v|, workpiece effective mass M_c and restitution e,
find the joints q that maximise F_imp (eq. 19) subject to any combination of

* joint limits (the spec's, or overridden),
* the contact point inside a region: a :class:`Box`, a convex :class:`Polytope` ``A x <= b``
  (e.g. a polygon from its vertices) or pinned at a :class:`Point`,
* tool orientation bounds (planar: the contact link's absolute angle; spatial: a cone
  about a world axis),
* the contact direction tied to the tool axis (the saw moves along its blade:
  ``direction="tool"``),
* bounds on the internal impulse carried by chosen joints (the impulsive joint reactions
  of the generated ``internal_impulse`` function, docs/math.md), so that a wrist or a
  gearbox survives the blow.

The NLP is built once per constraint *structure* in casadi SX by calling the loaded
generated functions symbolically, so IPOPT gets exact first and second derivatives; the
task (direction, speed, mass, restitution) and the constraint *values* (limits, region
bounds, tool bounds, internal bounds) are parameters or bounds, so re-solving with new
values does not rebuild anything.

The objective handed to IPOPT is the denominator of eq. (19) without the constant 1/M_c,
the arm's inverse effective mass along n, ``n^T G I*^-1 G^T n``: the numerator
``(1+e)|v|`` does not depend on the posture, so minimising the denominator maximises F_imp,
and it stays bounded and smooth where F_imp against a rigid wall grows without bound (a
posture singular along n). Such an optimum is reported as ``status="unbounded"``.

Global answers come from multi-start: a deterministic Halton set over the joint ranges,
pulled onto the feasible set by a batched Gauss-Newton projection (closure, region and tool
rows, clipped into the limits; the first ``starts`` points that reach it are kept), moved
downhill along it by a cheap batched descent, then one IPOPT solve per start. Every result
carries its status, success, objective, posture, contact point, active constraints with
multipliers and impulse sensitivities, iterations and time. A problem without a feasible
posture gives ``status="infeasible"`` and a message, never a number.

A closed chain's decision variables are all its joints, with the loop closure as equality
constraints; postures in results are every joint (``model.joints``). A revolute joint whose
range covers a full turn is unbounded for IPOPT (its ends are one angle) and answers are
wrapped back into its range.

:meth:`PostureOptimizer.solve_points` pins the contact at many points at once (the
``impulse_optimal`` posture policy of :mod:`impulsekit.posture`, impulse maps): batched
screening, answers carried between neighbouring points, IPOPT polishing per point.

:class:`StrokeOptimizer` optimises a whole sawing stroke: the height of a line through a set
of stroke points and the posture at each, maximising the mean or the minimum impulse along
it, with limits on the posture change between neighbouring points.

Modules: :mod:`~impulsekit.optimize.regions` (regions and constraints),
:mod:`~impulsekit.optimize.task` (a problem resolved against a model),
:mod:`~impulsekit.optimize.problem` (the casadi/IPOPT NLP and its batched projection and descent,
:class:`~impulsekit.optimize.problem.Problem`, and one task's instance of it),
:mod:`~impulsekit.optimize.starts` (multi-start seeds, distinct optima), :mod:`~impulsekit.optimize.bounds` (bound scale,
violation, active side), :mod:`~impulsekit.optimize.task_keys` (a task's inputs keyed by value),
:mod:`~impulsekit.optimize.messages` (texts of the messages),
:mod:`~impulsekit.optimize.results`, :mod:`~impulsekit.optimize.posture_optimizer` (PostureOptimizer),
:mod:`~impulsekit.optimize.pinned_points` (many pinned points), :mod:`~impulsekit.optimize.stroke`
(StrokeOptimizer), :mod:`~impulsekit.optimize.policy` (the impulse-optimal posture policy and
posture_solver, the solver any policy needs), :mod:`~impulsekit.optimize.settings`,
:mod:`~impulsekit.optimize.torque` (effort/velocity limits, the torque-limited posture with the
speed free), :mod:`~impulsekit.optimize.constant_speed` (the paper's stroke under those limits),
:mod:`~impulsekit.optimize.trajectory` (the whole stroke as an optimal control problem).
"""

from __future__ import annotations

from impulsekit.core.errors import ImpulsekitError, InfeasibleError, InputError, OptimizationError, UnboundedImpulseError
from impulsekit.optimize.policy import ImpulseOptimalPostures
from impulsekit.optimize.posture_optimizer import PostureOptimizer, optimize
from impulsekit.optimize.regions import Box, Constraints, InternalBound, Point, Polytope, Region
from impulsekit.optimize.results import ActiveConstraint, OptimizationResult, PointsResult, StartResult, StrokeResult
from impulsekit.optimize.settings import (
    ACTIVE_TOL,
    DESCEND_STARTS,
    DISTINCT_TOL,
    FEAS_TOL,
    IPOPT_OPTIONS,
    NEIGHBOUR_RADIUS,
    NEIGHBOUR_WINDOW,
    OK_STATUSES,
    POLISH_MARGIN,
    PROJECTION_STEPS,
    SCREEN_TOL,
    SEED_POOL,
    SUSPECT_SINGULAR,
)
from impulsekit.optimize.starts import seed_postures
from impulsekit.optimize.stroke import StrokeOptimizer
from impulsekit.optimize.task import joint_index, resolve_limits, resolve_task
from impulsekit.optimize.torque import DEPRECATED_JOINT_LIMITS, ActuatorLimits, SpeedPosture
from impulsekit.optimize.trajectory import TrajectoryOptimizer
from impulsekit.optimize.trajectory_result import TrajectoryResult

__all__ = [
    "ACTIVE_TOL", "DESCEND_STARTS", "DISTINCT_TOL", "FEAS_TOL", "IPOPT_OPTIONS", "NEIGHBOUR_RADIUS", "NEIGHBOUR_WINDOW", "OK_STATUSES",
    "POLISH_MARGIN", "PROJECTION_STEPS", "SCREEN_TOL", "SEED_POOL", "SUSPECT_SINGULAR",
    "ActiveConstraint", "Box", "Constraints", "ImpulseOptimalPostures", "ImpulsekitError", "InfeasibleError", "InputError",
    "ActuatorLimits", "InternalBound", "OptimizationError", "OptimizationResult", "Point", "PointsResult", "Polytope", "PostureOptimizer", "Region",
    "SpeedPosture", "StartResult", "StrokeOptimizer", "StrokeResult", "TrajectoryOptimizer", "TrajectoryResult", "UnboundedImpulseError", "joint_index", "optimize", "resolve_task",
    "resolve_limits", "seed_postures",
]


def __getattr__(name: str):
    """``JointLimits``: the old name of :class:`ActuatorLimits`, with a DeprecationWarning (PEP 562)."""
    if name == "JointLimits":
        import warnings

        warnings.warn(DEPRECATED_JOINT_LIMITS, DeprecationWarning, stacklevel=2)
        return ActuatorLimits
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
