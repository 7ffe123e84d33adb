"""The posture NLP of a parametric model at one task point, with the parameters as NLP parameters.

``min_q  n^T G I*^-1 G^T n  (q, p)   s.t.  x(q, p) = target,  h(q, p) = 0 (closed chains),  joint limits``

is the posture problem of :mod:`impulsekit.optimize` (the same objective, the denominator of
eq. 19 without 1/M_c) written over the functions as derived, so ``p`` stays a symbol: its
multipliers give the envelope derivative of the optimum (:mod:`~impulsekit.design.sensitivity`),
and it re-solves at another ``p`` from a warm start. The global choice among local optima is the
existing multi-start optimiser's (:func:`impulsekit.optimize.optimize`); this NLP polishes that
posture to a tight tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from impulsekit.core.errors import OptimizationError
from impulsekit.model import Model

POLISH = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-13, "ipopt.acceptable_tol": 1e-11,
          "ipopt.max_iter": 200}
"""IPOPT settings of the polish: the envelope derivative is only as good as the stationarity it is read at."""


@dataclass(frozen=True)
class Impact:
    """The contact task: direction n, contact speed, restitution, the workpiece's inverse mass and the cutting load.

    Parameters
    ----------
    direction : ndarray, shape (m,)
        Unit contact normal, base frame.
    speed : float
        m/s.
    restitution : float
        e in [0, 1].
    inverse_mass : float
        1/M_c, 1/kg (0: a rigid wall).
    cutting_force : float, optional
        N, the workpiece pushing back along -n (effort constraints of a design).
    """

    direction: np.ndarray
    speed: float
    restitution: float
    inverse_mass: float
    cutting_force: float = 0.0

    @classmethod
    def of(cls, model: Model, direction="x", speed: float = 0.6, workpiece_mass="soft", restitution: float = 0.0,
           cutting_force: float = 0.0) -> Impact:
        """The task, each input checked as the rest of the API checks it.

        Parameters
        ----------
        model : Model
            The model (its task dimension).
        direction : array_like or str, optional
            The contact normal n (``"x"``, ``"-y"``, or components; default +x).
        speed : float, optional
            Contact speed, m/s (default 0.6).
        workpiece_mass : float or str, optional
            M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"`` (default soft).
        restitution : float, optional
            Coefficient of restitution e in [0, 1] (default 0).
        cutting_force : float, optional
            N, along -n (default 0).

        Returns
        -------
        Impact
            The checked task.
        """
        from impulsekit import inputs as valid

        axes = {"x": 0, "y": 1, "z": 2}
        if isinstance(direction, str) and direction.lstrip("+-") in axes:
            d = np.zeros(model.task_dim)
            d[axes[direction.lstrip("+-")]] = -1.0 if direction.startswith("-") else 1.0
            direction = d
        n = valid.direction(direction, 1, model.task_dim)[0]
        v = valid.contact_speed(speed)
        e = valid.restitution(restitution)
        return cls(np.asarray(n, dtype=float), float(v), float(e), float(valid.workpiece_inverse_mass(workpiece_mass)), float(cutting_force))


def call(model: Model, name: str, posture, p, **inputs) -> dict:
    """A generated function as derived (with ``p``), called by keyword on casadi values.

    Parameters
    ----------
    model : Model
        A parametric model.
    name : str
        The function's name.
    posture : casadi.SX or array_like
        Every joint (``q`` or ``joints``).
    p : casadi.SX or array_like
        The parameters.
    **inputs
        The function's other inputs by name.

    Returns
    -------
    dict of str to casadi.SX
        Its outputs by name.
    """
    f = model.parametric_function(name)
    return f.call({model.posture_input: posture, "p": p, **inputs})


def impulse_sx(model: Model, posture, p, task: Impact) -> tuple[ca.SX, ca.SX]:
    """F_imp (eq. 19) and the mobility n^T G I*^-1 G^T n at ``posture`` for ``p``.

    Parameters
    ----------
    model : Model
        A parametric model.
    posture : casadi.SX
        Every joint.
    p : casadi.SX
        The parameters.
    task : Impact
        The contact task.

    Returns
    -------
    impulse, mobility : casadi.SX
        N s and 1/kg.
    """
    out = call(model, "impulse", posture, p, direction=ca.DM(task.direction), speed=task.speed, restitution=task.restitution,
               workpiece_inverse_mass=task.inverse_mass)
    return out["impulse"], out["mobility"]


class PointPosture:
    """The posture NLP at one task point with ``p`` a parameter (see the module docstring).

    Parameters
    ----------
    model : Model
        A parametric model.
    task : Impact
        The contact task.
    """

    def __init__(self, model: Model, task: Impact):
        self.model, self.task = model, task
        N, m, n_p = model.n_joints, model.task_dim, len(model.parameters)
        q, p, target = ca.SX.sym("q", N), ca.SX.sym("p", n_p), ca.SX.sym("target", m)
        imp, mob = impulse_sx(model, q, p, task)
        x = call(model, "contact_position", q, p)["contact_position"]
        g = [x - target]
        if model.closed:
            g.append(call(model, "closure", q, p)["residual"])
        g = ca.vertcat(*g)
        P = ca.vertcat(p, target)
        self.n_p, self.m = n_p, m
        self.solver = ca.nlpsol("design_point_posture", "ipopt", {"x": q, "p": P, "f": mob, "g": g}, POLISH)
        self.parts = ca.Function("parts", [q, P], [mob, imp, ca.jacobian(mob, p), ca.jacobian(g, p)], ["q", "P"],
                                 ["mobility", "impulse", "dmob_dp", "dg_dp"])
        self.lbx, self.ubx = model.joint_limits[:, 0], model.joint_limits[:, 1]

    def solve(self, p: np.ndarray, target: np.ndarray, q0: np.ndarray) -> dict:
        """Polish the posture at ``p`` and ``target`` from ``q0``.

        Parameters
        ----------
        p : ndarray
            The parameters.
        target : array_like, shape (m,)
            The task point, m.
        q0 : ndarray
            Every joint: the start.

        Returns
        -------
        dict
            ``q`` (every joint), ``impulse``, ``mobility``, ``lam_g`` (the rows' multipliers) and
            ``envelope``: d(mobility*)/dp = dmob/dp + lam_g^T dg/dp at the optimum.

        Raises
        ------
        OptimizationError
            IPOPT did not converge.
        """
        P = np.concatenate([np.asarray(p, float), np.asarray(target, float)])
        r = self.solver(x0=q0, p=P, lbx=self.lbx, ubx=self.ubx, lbg=0, ubg=0)
        stats = self.solver.stats()
        if not stats["success"]:
            raise OptimizationError(f"{self.model.name}: the posture at {list(np.round(target, 6))} did not converge "
                                    f"({stats['return_status']})")
        q = np.asarray(r["x"]).ravel()
        lam = np.asarray(r["lam_g"]).ravel()
        mob, imp, dmob, dg = (np.asarray(v, float) for v in self.parts(q, P))
        envelope = dmob.ravel() + lam @ dg  # casadi's Lagrangian f + lam_g^T g; the joint limits do not depend on p
        return {"q": q, "impulse": imp.item(), "mobility": mob.item(), "lam_g": lam, "envelope": envelope}
