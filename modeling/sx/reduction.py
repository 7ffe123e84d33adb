"""A closed chain's quantities referenced to its independent joints, in casadi (the A_p solves in the graph).

The translated full-coordinate quantities (closure Jacobian and Hessian, I*, P* made in
casadi by :mod:`impulsekit.modeling.sx.inertia_power`, gravity, the contact KICs) go through
:func:`impulsekit.modeling.sx.closure.reduce_sx` (docs/math.md, the Freeman-Tesar
transfer); the impulse and dynamics formulas of a
:class:`impulsekit.modeling.symbolic.kic.ReducedArm` are then bound to the reduced entries, so
eqs. (6), (12) and (19) are written once, for serial and closed chains alike. The reduced
velocity terms ``qd_a^T P*_aaa qd_a = G^T (phi'^T P*_phiphiphi phi') + G^T I*_phiphi (H_aa^phi : qd_a qd_a)``
with ``phi' = G qd_a`` are made without P*_aaa (:func:`~impulsekit.modeling.sx.inertia_power.velocity_terms_sx`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from impulsekit.modeling.sx.closure import ClosureInfo, reduce_sx
from impulsekit.modeling.sx.inertia_power import inertia_power_sx, translate_terms, velocity_terms_sx
from impulsekit.modeling.sx.translate import Translator
from impulsekit.modeling.symbolic.kic import ReducedArm, SymbolicArm


@dataclass
class Reduction:
    """The reduced quantities (``reduce_sx``'s dict), the placeholder model and its bindings to them.

    Parameters
    ----------
    quantities : dict of str to casadi.SX
        :func:`~impulsekit.modeling.sx.closure.reduce_sx`'s quantities (inertia,
        inertia_power, gravity, jacobian, G, Hphi, ...) over the independent joints.
    model : ReducedArm
        The placeholder model whose formulas are bound to them.
    bind : dict
        Each placeholder symbol of ``model`` to its reduced casadi entry.
    """

    quantities: dict[str, ca.SX]
    model: ReducedArm
    bind: dict


def reduce_to_independent(arm: SymbolicArm, full: Translator, closure: ClosureInfo, qd: ca.SX) -> Reduction:
    """Translate ``arm``'s full-coordinate quantities with ``full`` and reduce them to ``closure.independent``.

    Parameters
    ----------
    arm : SymbolicArm
        The symbolic model of a closed chain.
    full : Translator
        The sympy -> casadi translator over every joint.
    closure : ClosureInfo
        The validated closure (independent and dependent joints).
    qd : casadi.SX, shape (na, 1)
        The independent joint velocities (the dynamics functions' input), rad/s or m/s.

    Returns
    -------
    Reduction
        The reduced quantities, the placeholder model and its bindings.
    """
    bodies, axes = translate_terms(arm, full)
    inertia = full.matrix(arm.inertia_matrix())
    red = reduce_sx(
        full.matrix(arm.closure_jacobian()), full.matrix(arm.closure_hessian()), inertia,
        inertia_power_sx(bodies, axes), full.matrix(arm.gravity_vector()), full.matrix(arm.contact_jacobian()),
        full.matrix(arm.contact_hessian()), closure.independent, closure.dependent,
    )  # fmt: skip
    G = red["G"]
    velocity = G.T @ (velocity_terms_sx(bodies, axes, G @ qd) + inertia @ (red["Hphi"] @ ca.kron(qd, qd)))
    na, m = len(closure.independent), arm.m
    model = ReducedArm(na, m)
    bind: dict = {}
    ph = model.placeholders()
    vt = model.dynamics_model()["velocity_terms"]
    for j in range(na):
        for k in range(na):
            bind[ph["inertia"][j][k]] = red["inertia"][min(j, k), max(j, k)]
        bind[ph["gravity"][j]] = red["gravity"][j]
        bind[vt[j]] = velocity[j]
    for r in range(m):
        for k in range(na):
            bind[ph["jacobian"][r][k]] = red["jacobian"][r, k]
    return Reduction(red, model, bind)
