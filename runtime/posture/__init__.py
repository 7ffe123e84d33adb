"""Posture policies and inverse kinematics of the contact point.

A redundant arm reaches a contact point in many postures; the paper does not say which one
its maps use (docs/guide/paper.md). A :class:`Policy` makes that choice explicit and named:

* fixed joints (``fix:arm/wrist=0`` -- a straight wrist),
* a fixed tool angle for planar arms (``tool:0`` -- the saw held horizontal),
* branch conditions (``branch:arm/elbow>=0`` -- an elbow that flexes one way, as a human's),
* the impulse-optimal posture (``impulse_optimal``, or ``impulse_optimal:NX/NY`` for another
  saw direction than +x): F_imp maximised over the joints the other terms leave free, with
  the contact pinned (:class:`impulsekit.optimize.policy.ImpulseOptimalPostures`, IPOPT, a layer
  up: :func:`impulsekit.optimize.policy.posture_solver` gives the solver any policy needs),
* and always the spec's joint limits.

Inverse kinematics is solved by damped Newton iterations on the residual
``[x(q) - target; policy rows]``, built once per policy in casadi from the generated
contact functions and evaluated for all targets and seeds in bulk. Among the converged
solutions that satisfy the limits and the branch conditions the one nearest the middle of
the joint ranges is taken; a target with none is unreachable (NaN plus a mask in maps, an
:class:`~impulsekit.core.errors.UnreachableError` for a single point).

Modules: :mod:`~impulsekit.posture.policies` (the policies and their parsing),
:mod:`~impulsekit.posture.ik` (the Newton IK solver), :mod:`~impulsekit.posture.result`
(what a posture solver returns, and the interface both solvers keep). This package never imports :mod:`impulsekit.optimize`.
"""

from __future__ import annotations

from impulsekit.posture.ik import ITERATIONS, TOL, IKResult, PostureSolver
from impulsekit.posture.policies import Policy, default_policy, parse_policy, presets
from impulsekit.posture.result import PolicySolver

__all__ = ["ITERATIONS", "TOL", "IKResult", "Policy", "PolicySolver", "PostureSolver", "default_policy", "parse_policy", "presets"]
