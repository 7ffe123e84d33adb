"""What a posture solver returns, and the interface every posture solver keeps.

Two solvers keep it: :class:`~impulsekit.posture.ik.PostureSolver` (inverse kinematics, this
layer) and :class:`impulsekit.optimize.policy.ImpulseOptimalPostures` (an IPOPT problem per
contact point, the layer above). :func:`impulsekit.optimize.policy.posture_solver` picks the
one a policy needs; this layer never imports the one above it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from impulsekit.core.errors import InputError, UnreachableError

MAX_TARGET = 1e6
"""Largest contact point coordinate a posture solver takes, m (no arm reaches a kilometre; beyond
1e154 m the squared distances overflow)."""


@dataclass
class IKResult:
    """Postures for K targets under a policy, and why each unreachable one is.

    Parameters
    ----------
    q : ndarray, shape (K, n)
        The postures (the independent joints), rad or m; NaN where unreachable.
    reachable : ndarray of bool, shape (K,)
        A posture was found for the target.
    reason : list of str
        Per target, why it is unreachable; ``""`` when reachable.
    joints : ndarray, shape (K, N), optional
        Every joint (a closed chain's assembly), rad or m; None (the default) means ``q``.
    """
    q: np.ndarray  # (K, n) postures (the independent joints), NaN where unreachable
    reachable: np.ndarray  # (K,) bool
    reason: list[str]  # per target, "" when reachable
    joints: np.ndarray | None = None  # (K, N) every joint (a closed chain's assembly); None: q

    def __post_init__(self):
        if self.joints is None:
            self.joints = self.q


class PolicySolver:
    """Postures of one model under one policy, for many targets at once (the base of both solvers).

    A subclass sets ``model`` and ``policy`` and implements :meth:`solve`; :meth:`posture` (one
    target, or :class:`~impulsekit.core.errors.UnreachableError`) and :meth:`targets` (the
    check every solver runs on its input) are shared. It takes no parameters itself: each
    subclass takes the model and the policy.
    """

    model: object
    policy: object

    def targets(self, targets) -> np.ndarray:
        """``targets`` as a (K, m) float array of finite points, or :class:`InputError`.

        Parameters
        ----------
        targets : array_like, shape (K, m) or (m,)
            Contact points in the base frame, m (m: the model's task dimension).

        Returns
        -------
        ndarray, shape (K, m)
            The points.

        Raises
        ------
        InputError
            A target is not finite, has the wrong number of coordinates or lies beyond
        :data:`MAX_TARGET`.
        """
        T = np.atleast_2d(np.asarray(targets, dtype=float))
        if T.ndim != 2 or T.shape[1] != self.model.task_dim or not np.all(np.isfinite(T)):
            raise InputError(f"target: expected finite points with {self.model.task_dim} coordinates, got shape {np.shape(targets)}")
        if np.any(np.abs(T) > MAX_TARGET):  # beyond it distances overflow (1e308 squared) before any reach test
            raise InputError(f"target: expected coordinates within +-{MAX_TARGET:g} m (the bound MAX_TARGET), got {np.abs(T).max():g}")
        return T

    def solve(self, targets) -> IKResult:
        """The postures reaching each target under the policy.

        Parameters
        ----------
        targets : array_like, shape (K, m) or (m,)
            Contact points in the base frame, m.

        Returns
        -------
        IKResult
            The postures, the reachable mask and a reason per unreachable target.
        """
        raise NotImplementedError

    def posture(self, target) -> np.ndarray:
        """The posture reaching one target, or :class:`UnreachableError`.

        Parameters
        ----------
        target : array_like, shape (m,)
            The contact point in the base frame, m.

        Returns
        -------
        ndarray, shape (n,)
            The independent joints, rad or m.

        Raises
        ------
        UnreachableError
            The target cannot be reached under the policy (the message says why).
        InputError
            The target is not finite or has the wrong number of coordinates.
        """
        r = self.solve(self.targets(np.asarray(target, dtype=float).reshape(1, -1)))
        if not r.reachable[0]:
            pt = ", ".join(f"{v:g}" for v in np.asarray(target, dtype=float))
            raise UnreachableError(f"point ({pt}) m is not reachable by {self.model.name} under policy {self.policy.name}: {r.reason[0]}")
        return r.q[0]
