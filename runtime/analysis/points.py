"""Evaluating F_imp at contact points under a posture policy: the step every map, volume and
profile of :mod:`impulsekit.analysis` shares (postures solved in one batch, then the impulse).
"""

from __future__ import annotations

import numpy as np

from impulsekit.core.errors import InputError
from impulsekit.model import Model, workpiece_inverse_mass
from impulsekit.posture import PostureSolver


def material_label(mass: float | str) -> str:
    """A human-readable label for a workpiece mass (legends, titles).

    Parameters
    ----------
    mass : float or str
        M_c in kg, a material name or ``inf``/``"wall"``.

    Returns
    -------
    str
        E.g. ``"soft material (M_c = 0.35 kg)"`` or ``"rigid wall"``.
    """
    inv = workpiece_inverse_mass(mass)
    if isinstance(mass, str) and mass.lower() in ("soft", "hard"):
        return f"{mass.lower()} material (M_c = {1 / inv:g} kg)"
    return "rigid wall" if inv == 0 else f"M_c = {1 / inv:g} kg"


def policy_along(policy, direction):
    """The policy to evaluate ``direction`` with: the bare ``impulse_optimal`` preset optimises along it.

    Parameters
    ----------
    policy : Policy or str or None
        The posture policy asked for.
    direction : sequence of float
        The saw direction being evaluated.

    Returns
    -------
    Policy or str or None
        ``"impulse_optimal:NX/NY[/NZ]"`` for the bare preset, else ``policy`` itself.
    """
    if policy == "impulse_optimal":
        return "impulse_optimal:" + "/".join(repr(float(v)) for v in direction)
    return policy


def saw_direction(model: Model, direction) -> tuple:
    """The saw direction as ``task_dim`` floats (default +x; normalised later, by the model).

    Parameters
    ----------
    model : Model
        The loaded model.
    direction : array_like or None
        The direction given, or None for +x.

    Returns
    -------
    tuple of float
        Its components.

    Raises
    ------
    InputError
        It has another number of components than the model's task space.
    """
    m = model.task_dim
    d = np.eye(m)[0] if direction is None else np.asarray(direction, dtype=float).reshape(-1)
    if d.size != m:
        raise InputError(f"direction: expected {m} components for {model.name}, got {d.size}")
    return tuple(float(v) for v in d)


def impulse_at_points(model: Model, solver: PostureSolver, targets: np.ndarray, direction, speed, workpiece_mass, restitution):
    """Postures and F_imp at contact points, one batch each.

    Parameters
    ----------
    model : Model
        The loaded model.
    solver : PolicySolver
        The posture policy's solver (:func:`impulsekit.optimize.policy.posture_solver`).
    targets : ndarray, shape (K, m)
        Contact points, base frame, m.
    direction : sequence of float
        The saw direction.
    speed : float
        Contact speed, m/s.
    workpiece_mass : float or str
        M_c, kg, or a material name.
    restitution : float
        Coefficient of restitution.

    Returns
    -------
    tuple
        ``(IKResult, impulse (K,), singular (K,))``; NaN impulse where a point is unreachable.
    """
    ik = solver.solve(targets)
    imp = np.full(len(targets), np.nan)
    sing = np.zeros(len(targets), dtype=bool)
    if ik.reachable.any():
        rep = model.impulse_report(ik.q[ik.reachable], direction, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution,
                                   vector=False, joints=ik.joints[ik.reachable] if model.closed else None)
        imp[ik.reachable] = rep.impulse
        sing[ik.reachable] = rep.singular
    return ik, imp, sing
