"""Joint effort and velocity limits, and the torque a posture or a stroke needs.

The torque the joints must exert is the generated inverse dynamics plus the cutting load,

    T = I* q'' + q'^T P* q' + gravity + G^T (F_c n),

the workpiece pushing back on the contact with F_c along -n (the arm's reaction, so the
actuators add G^T F_c n). ``cutting_force`` is a force in N, or ``"chips"``: the mean force of
the paper's chip model, one chip of momentum F_imp every d_saw / v (eqs. 8-9), F_c = F_imp v / d_saw.

:class:`ActuatorLimits` (formerly ``JointLimits``, still importable with a DeprecationWarning: it
never held joint position limits) holds the effort (N m or N) and velocity (rad/s or m/s) limits of the
independent joints, from the spec (``effort =`` / ``velocity =`` in a joint table, or a URDF's
``<limit effort= velocity=>``) or given. :class:`SpeedPosture` is the posture NLP with the
contact speed as a decision variable: the largest F_imp (eq. 19) at a contact point whose
holding and accelerating torques stay within the limits. Everything is built in casadi SX from
the loaded generated functions, so IPOPT gets exact derivatives. This module does not know
about strokes (:mod:`impulsekit.optimize.trajectory`).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from impulsekit.core.artifact import effort_bounds
from impulsekit.core.errors import InputError
from impulsekit.model import Model, workpiece_inverse_mass
from impulsekit.optimize.messages import renamed_active
from impulsekit.optimize.settings import FEAS_TOL, IPOPT_OPTIONS, OK_STATUSES

D_SAW = 1e-3
"""Tooth pitch, m (the paper's 1 mm; the same as :data:`impulsekit.analysis.D_SAW`)."""


DEPRECATED_JOINT_LIMITS = ("JointLimits is renamed ActuatorLimits: it holds the effort and velocity limits of the independent "
                           "joints, not their position limits (impulsekit.optimize.ActuatorLimits)")


@dataclass(frozen=True)
class ActuatorLimits:
    """Effort and velocity limits of the independent joints, (n,) each; inf where unlimited.

    Parameters
    ----------
    joints : tuple of str
        The independent joints' names.
    effort : ndarray, shape (n,)
        Largest T_j, N m (revolute) or N (prismatic): the upper bound (largest |T_j| when symmetric).
    velocity : ndarray, shape (n,)
        Largest |q'_j|, rad/s or m/s.
    dependent_velocity : ndarray, shape (N - n,), optional
        A closed chain's dependent joints (passive: the independent joints carry the torques):
        the spec's, scaled or removed as ``velocity`` is when given as ``spec*F`` or ``none``;
        numbers given for the independent joints leave them at the spec's.
    effort_lower : ndarray, shape (n,), optional
        Most negative T_j (an asymmetric spec pair ``effort = [lower, upper]``); default ``-effort``.
    """

    joints: tuple[str, ...]
    effort: np.ndarray
    velocity: np.ndarray
    dependent_velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    effort_lower: np.ndarray | None = None

    def __post_init__(self):
        if self.effort_lower is None:
            object.__setattr__(self, "effort_lower", -np.asarray(self.effort, dtype=float))

    @classmethod
    def from_model(cls, model: Model, effort=None, velocity=None) -> ActuatorLimits:
        """The spec's limits (``None``), one number for every joint, one per joint, or ``"none"`` (unlimited).

        A limit may also be given as ``"spec*F"``: the spec's limits scaled by F. The spec's effort
        limits may be asymmetric (``effort = [lower, upper]``); numbers given are symmetric.

        Parameters
        ----------
        model : Model
            The loaded model.
        effort : float or array_like or str, optional
            The effort limits.
        velocity : float or array_like or str, optional
            The velocity limits.

        Returns
        -------
        ActuatorLimits
            The limits.
        """
        idx = model.independent_index
        lo, hi = effort_bounds(model.manifest)
        spec_eff, spec_lo = np.array(hi, dtype=float)[idx], np.array(lo, dtype=float)[idx]
        spec_vel = np.array(model.manifest.get("velocity_limits", [math.inf] * model.n_joints), dtype=float)[idx]
        dep = [i for i in range(model.n_joints) if i not in idx]
        spec_dep = np.array(model.manifest.get("velocity_limits", [math.inf] * model.n_joints), dtype=float)[dep]
        symbolic = velocity is None or (isinstance(velocity, str) and velocity.strip().lower().startswith(("spec", "none", "inf", "unlimited")))
        vel_dep = _limit(velocity, spec_dep, "velocity", model) if symbolic and spec_dep.size else spec_dep
        return cls(model.independent, _limit(effort, spec_eff, "effort", model), _limit(velocity, spec_vel, "velocity", model), vel_dep,
                   -_limit(effort, -spec_lo, "effort", model))

    @property
    def bounded(self) -> bool:
        """True when some limit is finite (else a stroke's speed, and its impulse, grow without bound)."""
        return bool(np.isfinite(self.effort).any() or np.isfinite(self.velocity).any())

    def to_dict(self) -> dict:
        """The limits as a JSON-able dict.

        Returns
        -------
        dict
            ``joints``, ``effort`` (upper), ``effort_lower``, ``velocity`` and ``dependent_velocity``.
        """
        return {"joints": list(self.joints), "effort": self.effort.tolist(), "effort_lower": self.effort_lower.tolist(),
                "velocity": self.velocity.tolist(), "dependent_velocity": self.dependent_velocity.tolist()}


def _limit(x, spec: np.ndarray, what: str, model: Model) -> np.ndarray:
    n = spec.size
    if x is None or (isinstance(x, str) and x.strip().lower() == "spec"):
        return spec.copy()
    if isinstance(x, str):
        t = x.strip().lower()
        if t in ("none", "inf", "unlimited"):
            return np.full(n, math.inf)
        if t.startswith("spec*"):
            try:
                f = float(t[5:])
            except ValueError:
                f = math.nan
            if not f > 0 or not math.isfinite(f):
                raise InputError(f"{what} limits: expected spec*FACTOR with a positive factor, got {x!r}")
            return spec * f
        try:
            x = [float(v) for v in t.split(",")]
        except ValueError:
            raise InputError(f"{what} limits: expected spec, spec*FACTOR, none, or {n} numbers ({', '.join(model.independent)}), got {x!r}") from None
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.size == 1:
        a = np.full(n, float(a[0]))
    if a.size != n or np.any(np.isnan(a)) or np.any(a <= 0):
        raise InputError(f"{what} limits: expected one positive limit or {n} ({', '.join(model.independent)}), got {np.asarray(x).tolist()}")
    return a


def cutting_force_expression(cutting_force, impulse: ca.SX, speed: ca.SX, d_saw: float = D_SAW):
    """F_c (N, symbolic): 0 for None, a constant, or ``"chips"`` F_imp v / d_saw (eqs. 8-9).

    Parameters
    ----------
    cutting_force : float or "chips" or None
        The cutting-force model.
    impulse : casadi.SX
        F_imp, N s.
    speed : casadi.SX
        Contact speed v, m/s.
    d_saw : float, default D_SAW
        Tooth pitch, m.

    Returns
    -------
    casadi.SX
        F_c, N.

    Raises
    ------
    InputError
        If ``cutting_force`` is a string other than "chips", or not a non-negative finite force.
    """
    if cutting_force is None:
        return ca.SX(0.0)
    if isinstance(cutting_force, str):
        if cutting_force.strip().lower() != "chips":
            raise InputError(f"cutting force: expected a force in N or 'chips', got {cutting_force!r}")
        return impulse * speed / d_saw
    f = float(cutting_force)
    if not math.isfinite(f) or f < 0:
        raise InputError(f"cutting force: expected a non-negative finite force in N, got {cutting_force!r}")
    return ca.SX(f)


def torque_expression(model: Model, joints, qd, qdd, direction, force) -> ca.SX:
    """T = I* q'' + q'^T P* q' + gravity + G^T (F_c n), symbolic, (n, 1), N m or N.

    Parameters
    ----------
    model : Model
        The loaded model.
    joints : casadi.SX, shape (N, 1)
        The posture the generated functions take (every joint of a closed chain).
    qd : casadi.SX, shape (n, 1)
        The independent joints' velocities.
    qdd : casadi.SX, shape (n, 1)
        The independent joints' accelerations.
    direction : casadi.SX, shape (m, 1)
        The unit contact direction n.
    force : casadi.SX
        F_c, N, the workpiece's push on the arm along -n.

    Returns
    -------
    casadi.SX, shape (n, 1)
        The joint torques T, N m or N.
    """
    p = model.posture_input
    tau = model.function("inverse_dynamics")(**{p: joints, "qd": qd, "qdd": qdd})["tau"]
    G = model.function("contact_jacobian")(**{p: joints})["contact_jacobian"]
    return tau + G.T @ (force * direction)


def contact_acceleration(model: Model, joints, qd, qdd) -> ca.SX:
    """x'' = G q'' + q'^T H q' of the contact point, symbolic (m, 1), m/s^2.

    Parameters
    ----------
    model : Model
        The loaded model.
    joints : casadi.SX, shape (N, 1)
        The posture the generated functions take (every joint of a closed chain).
    qd : casadi.SX, shape (n, 1)
        The independent joints' velocities.
    qdd : casadi.SX, shape (n, 1)
        The independent joints' accelerations.

    Returns
    -------
    casadi.SX, shape (m, 1)
        The contact point's acceleration, base frame, m/s^2.
    """
    p = model.posture_input
    G = model.function("contact_jacobian")(**{p: joints})["contact_jacobian"]
    H = model.function("contact_hessian")(**{p: joints})["contact_hessian"]  # (m, n*n), column k*n + l
    n = model.n
    quad = ca.vertcat(*[ca.dot(qd, ca.reshape(H[r, :], n, n) @ qd) for r in range(model.task_dim)])
    return G @ qdd + quad


@dataclass
class SpeedPostureResult:
    """The fastest, highest-impulse posture at a contact point under torque and velocity limits.

    Parameters
    ----------
    status : str
        optimal | infeasible | failed.
    success : bool
        Whether it converged.
    message : str
        What happened.
    impulse : float
        F_imp, N s.
    speed : float
        Contact speed along n, m/s.
    q : ndarray, shape (N,)
        Every joint, rad or m.
    qd : ndarray, shape (n,)
        The independent joints' velocities.
    qdd : ndarray, shape (n,)
        The independent joints' accelerations.
    tau : ndarray, shape (n,)
        Torques, N m or N.
    holding : ndarray, shape (n,)
        The gravity torque alone at q.
    active_constraints : list of str
        The limits at their bounds.
    seconds : float
        Solve time, s.
    """

    status: str  # optimal | infeasible | failed
    success: bool
    message: str
    impulse: float  # N s
    speed: float  # contact speed along n, m/s
    q: np.ndarray  # every joint, rad or m
    qd: np.ndarray  # independent joints
    qdd: np.ndarray
    tau: np.ndarray  # N m or N
    holding: np.ndarray  # gravity torque alone at q
    active_constraints: list[str]
    seconds: float

    @property
    def active(self) -> list:
        """Deprecated: the old name of :attr:`active_constraints` (DeprecationWarning)."""
        return renamed_active(self)

    def to_dict(self) -> dict:
        """The result as a JSON-able dict.

        Returns
        -------
        dict
            Every field, arrays as lists of float.
        """
        arr = lambda a: [float(v) for v in np.asarray(a).ravel()]  # noqa: E731
        return {"status": self.status, "success": self.success, "message": self.message, "impulse": self.impulse, "speed": self.speed,
                "q": arr(self.q), "qd": arr(self.qd), "qdd": arr(self.qdd), "tau": arr(self.tau), "holding": arr(self.holding),
                "active_constraints": self.active_constraints, "seconds": self.seconds}


class SpeedPosture:
    """max F_imp over (q, q', q'', v) at a contact point.

    Subject to x(q) = target, G q' = v n, G q'' + q'^T H q' = a n, |T| <= effort,
    |q'| <= velocity limit (v, the contact speed, is free). Built once; the target, direction,
    contact acceleration, material and limits are parameters or bounds. ``solve`` starts from
    the given postures (e.g. the posture policy's).

    Parameters
    ----------
    model : Model
        The loaded model.
    cutting_force : float or "chips", optional
        The workpiece's push back F_c (:func:`cutting_force_expression`).
    ipopt_options : dict, optional
        IPOPT options overriding the defaults.
    """

    def __init__(self, model: Model, cutting_force=None, ipopt_options: dict | None = None):
        self.model = model
        N, n, m = model.n_joints, model.n, model.task_dim
        J, qd, qdd, v = ca.SX.sym("joints", N), ca.SX.sym("qd", n), ca.SX.sym("qdd", n), ca.SX.sym("speed")
        tgt, d, acc = ca.SX.sym("target", m), ca.SX.sym("direction", m), ca.SX.sym("acceleration")
        e, inv = ca.SX.sym("restitution"), ca.SX.sym("workpiece_inverse_mass")
        p = model.posture_input
        imp = model.function("impulse")(**{p: J, "direction": d, "speed": v, "restitution": e, "workpiece_inverse_mass": inv})["impulse"]
        G = model.function("contact_jacobian")(**{p: J})["contact_jacobian"]
        x = model.function("contact_position")(**{p: J})["contact_position"]
        force = cutting_force_expression(cutting_force, imp, v)
        tau = torque_expression(model, J, qd, qdd, d, force)
        rows = [x - tgt, G @ qd - v * d, contact_acceleration(model, J, qd, qdd) - acc * d, tau]
        if model.closed:
            rows.insert(0, model.function("closure")(joints=J)["residual"])
        self.n_eq = sum(r.numel() for r in rows[:-1])
        z = ca.vertcat(J, qd, qdd, v)
        P = ca.vertcat(tgt, d, acc, e, inv)
        self.solver = ca.nlpsol(f"{model.name}_speed_posture", "ipopt", {"x": z, "p": P, "f": -imp, "g": ca.vertcat(*rows)},
                                {**IPOPT_OPTIONS, "ipopt.max_iter": 500, **(ipopt_options or {})})
        self.post = ca.Function("post", [z, P], [imp, tau, model.function("gravity")(**{p: J})["gravity"]])

    def solve(self, target, direction, q0, acceleration: float = 0.0, workpiece_mass="soft", restitution: float = 0.0,
              limits: ActuatorLimits | None = None) -> SpeedPostureResult:
        """Solve from each posture in ``q0``; the best converged answer.

        Parameters
        ----------
        target : array_like, shape (task_dim,)
            The contact point, base frame, m.
        direction : array_like, shape (task_dim,)
            The contact direction n (normalised here).
        q0 : array_like, shape (S, N)
            Starting postures, every joint.
        acceleration : float, default 0.0
            The contact acceleration a along n, m/s^2.
        workpiece_mass : float or str, default "soft"
            M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
        restitution : float, default 0.0
            Coefficient of restitution e in [0, 1] (eq. 12).
        limits : ActuatorLimits, optional
            Default the spec's.

        Returns
        -------
        SpeedPostureResult
            The best answer; status "infeasible" when no start holds itself within the effort limits.

        Raises
        ------
        InputError
            If no effort or velocity limit is finite (the contact speed, and F_imp, are unbounded).
        """
        t0 = time.perf_counter()
        model, N, n = self.model, self.model.n_joints, self.model.n
        lim = limits or ActuatorLimits.from_model(model)
        if not lim.bounded:
            raise InputError(f"{model.name}: no finite effort or velocity limit: the contact speed, and F_imp, are unbounded")
        d = np.asarray(direction, dtype=float)
        d = d / np.linalg.norm(d)
        p = np.r_[np.asarray(target, dtype=float), d, float(acceleration), float(restitution), workpiece_inverse_mass(workpiece_mass)]
        lo, hi = model.joint_limits[:, 0].copy(), model.joint_limits[:, 1].copy()
        lbz = np.r_[lo, -lim.velocity, np.full(n, -np.inf), 0.0]
        ubz = np.r_[hi, lim.velocity, np.full(n, np.inf), np.inf]
        lbg = np.r_[np.zeros(self.n_eq), lim.effort_lower]
        ubg = np.r_[np.zeros(self.n_eq), lim.effort]
        best = None
        for q in np.atleast_2d(q0):
            z0 = np.r_[q, np.zeros(2 * n), 0.0]
            r = self.solver(x0=z0, p=p, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
            st = self.solver.stats()["return_status"]
            z, g = np.asarray(r["x"]).ravel(), np.asarray(r["g"]).ravel()
            viol = max(0.0, float(np.max(np.r_[lbg - g, g - ubg, lbz - z, z - ubz])))
            if st in OK_STATUSES and viol <= FEAS_TOL * 10 and (best is None or -float(r["f"]) > best[0]):
                best = (-float(r["f"]), z, g)
        if best is None:
            return SpeedPostureResult("infeasible", False, f"{model.name}: no posture at {np.asarray(target).tolist()} holds itself within the "
                                      "effort limits from the given starts", math.nan, math.nan, np.full(N, np.nan), np.full(n, np.nan),
                                      np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan), [], time.perf_counter() - t0)
        val, z, g = best
        imp, tau, grav = (np.asarray(a).ravel() for a in self.post(z, p))
        qd, qdd, v = z[N:N + n], z[N + n:N + 2 * n], float(z[-1])
        active = [f"|T| of {j} at its limit {b:g}" for i, j in enumerate(lim.joints) for b in (lim.effort_lower[i], lim.effort[i])
                  if abs(tau[i] - b) <= 1e-6 * max(1, abs(b))]
        active += [f"|q'| of {j} at its limit {lim.velocity[i]:g}" for i, j in enumerate(lim.joints) if abs(abs(qd[i]) - lim.velocity[i]) <= 1e-6 * max(1, lim.velocity[i])]
        return SpeedPostureResult("optimal", True, f"F_imp = {val:.6g} N s at {v:.6g} m/s", val, v, z[:N], qd, qdd, tau, grav, active,
                                  time.perf_counter() - t0)


def __getattr__(name: str):
    """``JointLimits``: the old name of :class:`ActuatorLimits`, with a DeprecationWarning (PEP 562)."""
    if name == "JointLimits":
        warnings.warn(DEPRECATED_JOINT_LIMITS, DeprecationWarning, stacklevel=2)
        return ActuatorLimits
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
