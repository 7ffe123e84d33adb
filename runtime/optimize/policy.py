"""The impulse-optimal posture policy: the posture maximising F_imp with the contact pinned, per point.

The posture layer solves policies by inverse kinematics; this one is an optimisation per
contact point, so it lives a layer up. :func:`posture_solver` is the one entry for any policy:
it gives :class:`ImpulseOptimalPostures` for the impulse-optimal policy and
:class:`impulsekit.posture.PostureSolver` for the others.
"""

from __future__ import annotations

import logging

import numpy as np

from impulsekit.model import Model
from impulsekit.optimize.posture_optimizer import PostureOptimizer
from impulsekit.optimize.regions import Constraints
from impulsekit.posture.ik import PostureSolver
from impulsekit.posture.policies import Policy, parse_policy
from impulsekit.posture.result import IKResult, PolicySolver

log = logging.getLogger(__name__)


class ImpulseOptimalPostures(PolicySolver):
    """The ``impulse_optimal`` posture policy of :mod:`impulsekit.posture`.

    For each contact point, the posture maximising F_imp along the policy's direction with the
    contact pinned. The policy's other terms become constraints: fixed joints are limits with
    lo == hi, branch conditions halve a joint's range, a tool angle is an equality on the contact
    link's angle. Without internal-impulse bounds the maximiser does not depend on the speed, the
    restitution or the workpiece mass (they only scale F_imp, eq. 19), so one posture per point
    serves every material. The last batch of targets is remembered: a map evaluated for two
    materials with the same solver solves once.

    Parameters
    ----------
    model : Model
        The loaded model.
    policy : Policy
        The posture policy (its ``optimize`` direction, fixed joints, branches, tool angle).
    screen : int, default 24
        Screening seeds per point (:meth:`PostureOptimizer.solve_points`).
    """

    def __init__(self, model: Model, policy, screen: int = 24):
        self.model = model
        self.policy = policy
        lim = np.array(model.joint_limits, dtype=float)  # policy terms index every joint
        self.empty: str | None = None
        for j, val in policy.fixed:
            lim[j] = (val, val)
        for j, sgn in policy.branch:
            lo, hi = lim[j]
            lim[j] = (max(lo, 0.0), hi) if sgn > 0 else (lo, min(hi, 0.0))
            if lim[j, 0] > lim[j, 1]:
                self.empty = f"the branch condition on {model.joints[j]} leaves no range within its limits"
        tool = None if policy.tool_angle is None else (policy.tool_angle, policy.tool_angle)
        self.constraints = Constraints(limits=lim if self.empty is None else None, tool_angle=tool)
        self.direction = tuple(policy.optimize)
        self.screen = screen
        self.optimizer = PostureOptimizer(model)
        self._last: tuple[bytes, object] | None = None

    def solve(self, targets) -> IKResult:
        """The impulse-optimal postures at ``targets``.

        Parameters
        ----------
        targets : array_like, shape (K, task_dim)
            Contact points, base frame, m.

        Returns
        -------
        IKResult
            Independent joints ``q`` (K, n), reachability, reasons and every joint ``joints``
            (NaN where unreachable, e.g. when a branch condition leaves no range).
        """
        T = self.targets(targets)
        key = T.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        if self.empty is not None:
            nan = np.full((len(T), self.model.n_joints), np.nan)
            res = IKResult(nan[:, self.model.independent_index], np.zeros(len(T), dtype=bool), [self.empty] * len(T), joints=nan)
        else:
            pr = self.optimizer.solve_points(T, self.constraints, direction=self.direction, workpiece_mass="soft", screen=self.screen)
            log.info("%s: impulse-optimal postures at %d points in %.2f s (%d IPOPT iterations)", self.model.name, len(T), pr.seconds,
                     int(pr.iterations.sum()))
            res = IKResult(pr.q[:, self.model.independent_index], pr.success.copy(), pr.reason, joints=pr.q)
        self._last = (key, res)
        return res



def posture_solver(model: Model, policy: Policy | str | None = None) -> PostureSolver | ImpulseOptimalPostures:
    """The solver of ``policy`` on ``model``: inverse kinematics, or an optimisation per point.

    Parameters
    ----------
    model : Model
        The loaded model.
    policy : Policy or str, optional
        The posture policy, or its text for :func:`~impulsekit.posture.policies.parse_policy`
        (default: the model's default policy).

    Returns
    -------
    PostureSolver or ImpulseOptimalPostures
        :class:`ImpulseOptimalPostures` when the policy maximises F_imp (``impulse_optimal``),
        else a :class:`~impulsekit.posture.PostureSolver`; both answer ``solve(targets)`` with
        an :class:`~impulsekit.posture.IKResult`.

    Raises
    ------
    InputError
        The policy cannot be parsed, or leaves more or fewer free joints than it has conditions.

    Examples
    --------
    >>> import impulsekit as ik
    >>> from impulsekit.optimize.policy import posture_solver
    >>> arm = ik.load("human_arm")
    >>> type(posture_solver(arm, "impulse_optimal")).__name__
    'ImpulseOptimalPostures'
    >>> type(posture_solver(arm, "straight_wrist")).__name__
    'PostureSolver'
    """
    parsed = parse_policy(model, policy)
    if parsed.optimize is not None:
        return ImpulseOptimalPostures(model, parsed)
    return PostureSolver(model, parsed)
