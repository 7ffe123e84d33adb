"""Posture solvers that upper layers plug in: the interface and the registry.

The posture layer cannot solve every policy itself: the impulse-optimal policy is an IPOPT
problem per contact point, which lives in :mod:`impulsekit.optimize` (above this layer).
That layer registers a factory here (``register_solver("impulse_optimal", ...)`` in
:mod:`impulsekit.optimize.policy`); :class:`~impulsekit.posture.ik.PostureSolver` looks it up
by the policy's kind. This module never imports the layers that register.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from impulsekit.core.errors import InputError

if TYPE_CHECKING:
    from impulsekit.posture.policies import Policy

PROVIDERS = {"impulse_optimal": "impulsekit.optimize.policy"}
"""Where each kind's solver is registered: named in the error when it has not been imported."""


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


class PolicySolver(Protocol):
    """Postures of one model under one policy, for many targets at once.

    A protocol: what a registered factory returns; it is not instantiated itself.

    Parameters
    ----------
    *args, **kwargs : object
        Not used (a protocol's constructor).
    """

    def solve(self, targets: np.ndarray) -> IKResult:
        """targets (K, m) -> :class:`~impulsekit.posture.ik.IKResult`.

        Parameters
        ----------
        targets : ndarray, shape (K, m)
            Contact points in the base frame, m.

        Returns
        -------
        IKResult
            The postures and the reachable mask.
        """
        ...


_FACTORIES: dict[str, Callable[[object, Policy], PolicySolver]] = {}


def register_solver(kind: str, factory: Callable[[object, Policy], PolicySolver]) -> None:
    """Make ``factory(model, policy)`` the solver of policies of ``kind`` (a later registration replaces it).

    Parameters
    ----------
    kind : str
        The policy kind (e.g. ``"impulse_optimal"``).
    factory : callable
        ``factory(model, policy)`` returning a :class:`PolicySolver`.
    """
    _FACTORIES[kind] = factory


def policy_solver(kind: str, model, policy: Policy) -> PolicySolver:
    """The registered solver of ``kind`` for ``model`` and ``policy``; an :class:`InputError` naming the import if none is.

    Parameters
    ----------
    kind : str
        The policy kind.
    model : Model
        The loaded model.
    policy : Policy
        The policy to solve.

    Returns
    -------
    PolicySolver
        ``factory(model, policy)`` of the registered factory.

    Raises
    ------
    InputError
        No solver of ``kind`` is registered (the message names the module to import, from
        :data:`PROVIDERS`).
    """
    factory = _FACTORIES.get(kind)
    if factory is None:
        where = PROVIDERS.get(kind, "the module that provides it")
        raise InputError(f"policy {policy.name!r}: the {kind} policy is solved by {where}, which is not loaded; "
                         f"`import {where}` first (impulsekit.analysis and the command line do)")
    return factory(model, policy)
