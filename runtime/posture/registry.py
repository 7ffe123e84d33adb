"""Posture solvers that upper layers plug in: the interface and the registry.

The posture layer cannot solve every policy itself: the impulse-optimal policy is an IPOPT
problem per contact point, which lives in :mod:`impulsekit.optimize` (above this layer).
That layer registers a factory here (``register_solver("impulse_optimal", ...)`` in
:mod:`impulsekit.optimize.policy`); :class:`~impulsekit.posture.ik.PostureSolver` looks it up
by the policy's kind. This module never imports the layers that register.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

from impulsekit.core.errors import InputError

if TYPE_CHECKING:
    import numpy as np
    from impulsekit.posture.ik import IKResult
    from impulsekit.posture.policies import Policy

PROVIDERS = {"impulse_optimal": "impulsekit.optimize.policy"}
"""Where each kind's solver is registered: named in the error when it has not been imported."""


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
