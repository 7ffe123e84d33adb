"""The paper's stroke under torque limits: constant contact speed along the saw line, postures from a policy.

The paper saws at a fixed speed (0.6 m/s for the human arm) and only asks where. Here that
stroke is checked against the joints' effort and velocity limits: the postures q(x) along the
line come from the posture policy (:class:`impulsekit.posture.PostureSolver`), the path
derivatives q' = dq/dx and q'' = d^2q/dx^2 from central differences of the inverse kinematics
(step ``delta``), and at contact speed v the joints move with q' = q'_x v, q'' = q''_x v^2, so

    T(v) = v^2 (I* q''_x + q'_x^T P* q'_x) + gravity + G^T (F_c n)

is quadratic in v (the ``"chips"`` cutting force F_imp v / d_saw is too): the largest feasible
constant speed at a height follows in closed form (:attr:`ConstantSpeedStroke.max_speed`), and
:func:`best_constant_speed` searches the heights. A baseline for
:mod:`impulsekit.optimize.trajectory`, independent of its optimal control problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from impulsekit.core.angles import wrap_to_pi
from impulsekit.core.errors import InputError
from impulsekit.model import Model, workpiece_inverse_mass
from impulsekit.optimize.policy import posture_solver
from impulsekit.optimize.torque import D_SAW, ActuatorLimits
from impulsekit.planes import stroke_axes

JUMP = 0.1
"""A joint moving more than this (rad or m) over the differencing step ``delta`` is a jump of the policy's
posture (another inverse-kinematics branch), not a path derivative."""


@dataclass
class ConstantSpeedStroke:
    """A constant-speed stroke along the line at one height, at the knots ``x``.

    Parameters
    ----------
    height : float
        The stroke's height, m.
    speed : float
        The constant contact speed, m/s.
    x : ndarray, shape (K,)
        Knot positions on the line, m.
    q : ndarray, shape (K, N)
        Every joint at each knot, rad or m.
    qd : ndarray, shape (K, n)
        The independent joints' velocities at ``speed``.
    qdd : ndarray, shape (K, n)
        The independent joints' accelerations at ``speed``.
    tau : ndarray, shape (K, n)
        The independent joints' torques, N m or N.
    impulse : ndarray, shape (K,)
        F_imp per chip at each knot, N s.
    reachable : bool
        Every knot is reachable under the policy.
    feasible : bool
        ``speed`` is within the limits.
    max_speed : float
        The largest constant speed within the limits, m/s (0 when even holding the postures
        exceeds them, nan when unreachable).
    binding : str
        What limits ``max_speed``.
    effort : ndarray, shape (n,)
        The (upper) effort limits checked.
    path : dict, optional
        Per unit speed: dq/dx, d2q/dx2, T = A v^2 + b, F_imp / v, the sign of x.
    effort_lower : ndarray, shape (n,), optional
        The lower effort limits checked (asymmetric limits); default ``-effort``.
    """

    height: float
    speed: float
    x: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    impulse: np.ndarray
    reachable: bool
    feasible: bool
    max_speed: float
    binding: str  # what limits max_speed
    effort: np.ndarray  # the effort limits checked, (n,)
    path: dict = field(default_factory=dict, repr=False)  # per unit speed: dq/dx, d2q/dx2, T = A v^2 + b, F_imp / v, the sign of x
    effort_lower: np.ndarray | None = None  # the lower effort limits checked (asymmetric), (n,); None: -effort

    def at_speed(self, speed: float) -> ConstantSpeedStroke:
        """The same postures at another constant ``speed``: q' = q'_x v, q'' = q''_x v^2, T = A v^2 + b, F_imp ∝ v.

        Parameters
        ----------
        speed : float
            The contact speed, m/s.

        Returns
        -------
        ConstantSpeedStroke
            The stroke at ``speed`` (unchanged but for the speed when unreachable).
        """
        if not self.reachable:
            return replace(self, speed=speed)
        P = self.path
        return replace(self, speed=speed, qd=P["q1"] * (P["sign"] * speed), qdd=P["q2"] * speed**2, tau=P["A"] * speed**2 + P["b"],
                       impulse=P["imp_per_v"] * speed, feasible=bool(speed <= self.max_speed * (1 + 1e-9)))

    def summary(self, n_chips: int) -> dict:
        """Total and minimum impulse over ``n_chips`` chips (trapezoid over the knots), and the max speed.

        Parameters
        ----------
        n_chips : int
            Chips cut along the stroke.

        Returns
        -------
        dict
            ``height``, ``speed``, ``feasible``, ``reachable``, ``max_speed``, ``binding``,
            ``impulse_per_chip_mean``, ``impulse_total``, ``impulse_min`` (N s) and ``max_torque_ratio``.
        """
        w = trapezoid_weights(self.x.size)
        return {"height": self.height, "speed": self.speed, "feasible": self.feasible, "reachable": self.reachable, "max_speed": self.max_speed,
                "binding": self.binding, "impulse_per_chip_mean": float(w @ self.impulse), "impulse_total": float(n_chips * (w @ self.impulse)),
                "impulse_min": float(np.min(self.impulse)), "max_torque_ratio": float(np.max(self._torque_ratio())) if self.reachable else math.nan}

    def _torque_ratio(self) -> np.ndarray:
        """T / upper where T >= 0, T / lower where T < 0 (asymmetric limits): 1 at a limit."""
        lower = -self.effort if self.effort_lower is None else self.effort_lower
        return np.where(self.tau >= 0, self.tau / self.effort, self.tau / lower)


def trapezoid_weights(K: int) -> np.ndarray:
    """Trapezoid weights of K evenly spaced knots, summing to 1: ``w @ F`` is the mean of F over the stroke.

    The mean impulse per chip of a stroke sampled at K knots (here, in
    :mod:`~impulsekit.optimize.trajectory` and in the benchmarks).

    Parameters
    ----------
    K : int
        The number of knots (one knot: the weight 1).

    Returns
    -------
    ndarray, shape (K,)
        ``[1/2, 1, ..., 1, 1/2] / (K - 1)``.
    """
    w = np.ones(K)
    w[0] = w[-1] = 0.5
    return w / w.sum()


def constant_speed_stroke(model: Model, x, height: float, speed: float, limits: ActuatorLimits | None = None, policy=None, direction=None,
                          origin=None, axis=None, normal=None, cutting_force=None, workpiece_mass="soft", restitution: float = 0.0,
                          d_saw: float = D_SAW, delta: float = 1e-4) -> ConstantSpeedStroke:
    """The stroke through ``origin + x_k axis + height normal`` at constant ``speed`` (m/s) along ``direction``.

    See the module docstring for the derivatives.

    Parameters
    ----------
    model : Model
        The loaded model.
    x : array_like, shape (K,)
        Knot positions, m, in the order the saw passes them.
    height : float
        The height along ``normal``, m.
    speed : float
        The contact speed, m/s.
    limits : ActuatorLimits, optional
        Default the spec's (:meth:`ActuatorLimits.from_model`).
    policy : Policy or str, optional
        The posture policy (default: the model's, e.g. a straight wrist).
    direction : array_like, shape (task_dim,), optional
        The contact direction n (normalised here); default along the stroke.
    origin : array_like, shape (task_dim,), optional
        The line's origin, m; default the base origin.
    axis : array_like, shape (task_dim,), optional
        The line's direction; default +x made orthogonal to the height axis (:func:`impulsekit.planes.stroke_axes`).
    normal : array_like, shape (task_dim,), optional
        The height axis; default up, -gravity.
    cutting_force : float or "chips", optional
        The workpiece's push back F_c, N (None: none).
    workpiece_mass : float or str, default "soft"
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
    restitution : float, default 0.0
        Coefficient of restitution e in [0, 1] (eq. 12).
    d_saw : float, default D_SAW
        Tooth pitch, m.
    delta : float, default 1e-4
        The step of the central differences along the line, m.

    Returns
    -------
    ConstantSpeedStroke
        The stroke (``reachable`` False and NaN arrays when a knot is out of reach).
    """
    m, n = model.task_dim, model.n
    x = np.asarray(x, dtype=float)
    o = np.zeros(m) if origin is None else np.asarray(origin, dtype=float)
    if axis is None or normal is None:  # the defaults of every stroke: height along up (-gravity), +x made orthogonal to it
        axis, normal = stroke_axes(model, None, axis, normal)
    ax, nm = np.asarray(axis, dtype=float), np.asarray(normal, dtype=float)
    sign = 1.0 if x[-1] > x[0] else -1.0
    d = sign * ax if direction is None else np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    lim = limits or ActuatorLimits.from_model(model)
    lim_e = lim.effort
    solver = posture_solver(model, policy)
    pts = lambda xs: o[None] + xs[:, None] * ax[None] + height * nm[None]  # noqa: E731
    K = x.size
    ik = solver.solve(pts(np.r_[x, x - delta, x + delta]))  # one batch: the knots and their neighbours either side
    nan = lambda *shape: np.full(shape, np.nan)  # noqa: E731
    if not ik.reachable.all():
        return ConstantSpeedStroke(height, speed, x, nan(K, model.n_joints), nan(K, n), nan(K, n), nan(K, n), nan(K), False, False, math.nan,
                                   "unreachable", lim_e, effort_lower=lim.effort_lower)
    q0, qm, qp = ik.q[:K], ik.q[K:2 * K], ik.q[2 * K:]
    dq_p, dq_m = _diff(model, qp - q0), _diff(model, q0 - qm)
    jump = np.max(np.abs(np.c_[dq_p, dq_m]), axis=1) > JUMP
    if jump.any():  # the policy's posture jumps (another IK branch) within delta of a knot: no path derivative there
        J = ik.joints[:K]
        return ConstantSpeedStroke(height, speed, x, J, nan(K, n), nan(K, n), nan(K, n), nan(K), False, False, math.nan,
                                   f"the policy's posture jumps near knot {int(np.argmax(jump))}", lim_e)
    q1 = (dq_p + dq_m) / (2 * delta)  # dq/dx
    q2 = (dq_p - dq_m) / delta**2  # d2q/dx2
    J = ik.joints[:K]
    kw = {"joints": J} if model.closed else {}
    qx = None if model.closed else q0
    grav = model.gravity(qx, **kw)
    ID1 = model.inverse_dynamics(qx, q1, q2, **kw) - grav  # per unit v^2 (x advances at +1 m/s along +axis)
    G = model.contact_jacobian(qx, **kw)
    inv = workpiece_inverse_mass(workpiece_mass)
    mob = np.einsum("i,kij,kjl,kml,m->k", d, G, np.linalg.inv(model.inertia(qx, **kw)), G, d)
    imp_per_v = (1 + restitution) / (mob + inv)  # F_imp / v
    GTn = np.einsum("kij,i->kj", G, d)
    A = ID1.copy()
    b = grav.copy()
    if isinstance(cutting_force, str):
        if cutting_force.strip().lower() != "chips":
            raise InputError(f"cutting force: expected a force in N or 'chips', got {cutting_force!r}")
        A += GTn * (imp_per_v / d_saw)[:, None]
    elif cutting_force is not None:
        b += GTn * float(cutting_force)
    vmax, binding = _max_speed(A, b, q1, lim, model.independent)
    path = {"q1": q1, "q2": q2, "A": A, "b": b, "imp_per_v": imp_per_v, "sign": sign}
    nan_k = nan(K, n)
    return ConstantSpeedStroke(height, speed, x, J, nan_k, nan_k, nan_k, nan(K), True, False, vmax, binding, lim_e, path, lim.effort_lower).at_speed(speed)


def _diff(model: Model, dq: np.ndarray) -> np.ndarray:
    rev = np.array([t == "revolute" for t in model.joint_types])
    dq = dq.copy()
    dq[:, rev] = wrap_to_pi(dq[:, rev])
    return dq


def _max_speed(A: np.ndarray, b: np.ndarray, q1: np.ndarray, lim: ActuatorLimits, names) -> tuple[float, str]:
    """The largest v with lower <= A v^2 + b <= upper effort and |q1 v| <= velocity at every knot, and what binds."""
    eff, low, vel = lim.effort[None, :], lim.effort_lower[None, :], lim.velocity[None, :]
    over = np.maximum(b - eff, low - b)  # > 0: the holding torque alone is outside [lower, upper]
    if np.any(over > 0):
        k, j = np.unravel_index(int(np.argmax(over)), b.shape)
        bound = eff[0, j] if b[k, j] > eff[0, j] else low[0, j]
        return 0.0, f"holding torque of {names[j]} ({b[k, j]:.4g}) exceeds its limit {bound:g} at knot {k}"
    with np.errstate(divide="ignore", invalid="ignore"):
        # A v^2 + b stays in [lower, upper]: v^2 <= (upper - b) / A for A > 0, (b - lower) / -A for A < 0
        v2 = np.where(A > 0, (eff - b) / A, np.where(A < 0, (b - low) / -A, np.inf))
        vv = np.where(np.abs(q1) > 0, vel / np.abs(q1), np.inf)
    vt = np.sqrt(np.min(v2))
    vq = float(np.min(vv))
    if vt <= vq:
        k, j = np.unravel_index(int(np.argmin(v2)), v2.shape)
        return float(vt), f"effort of {names[j]} at knot {k}"
    k, j = np.unravel_index(int(np.argmin(vv)), vv.shape)
    return vq, f"velocity of {names[j]} at knot {k}"


def best_constant_speed(model: Model, x, heights, limits: ActuatorLimits | None = None, objective: str = "total", **kw) -> ConstantSpeedStroke | None:
    """The best constant-speed stroke within the limits over ``heights`` (each at its largest feasible speed).

    F_imp grows with v at every posture, so at each height the fastest feasible stroke is the best.

    Parameters
    ----------
    model : Model
        The loaded model.
    x : array_like, shape (K,)
        Knot positions, m, in the order the saw passes them.
    heights : array_like, shape (H,)
        The heights tried, m.
    limits : ActuatorLimits, optional
        Default the spec's (:meth:`ActuatorLimits.from_model`).
    objective : {"total", "min", "power"}, default "total"
        How the heights are ranked.
    **kw
        Passed to :func:`constant_speed_stroke`.

    Returns
    -------
    ConstantSpeedStroke or None
        The best stroke; None when no height is feasible.
    """
    best, val = None, -math.inf
    for h in np.asarray(heights, dtype=float):
        probe = constant_speed_stroke(model, x, float(h), 1.0, limits, **kw)
        if not probe.reachable or not probe.max_speed > 0 or not math.isfinite(probe.max_speed):
            continue
        s = probe.at_speed(probe.max_speed)
        w = trapezoid_weights(s.x.size)
        score = {"total": w @ s.impulse, "min": np.min(s.impulse), "power": (w @ s.impulse) * s.speed}[objective]
        if score > val:
            best, val = s, float(score)
    return best
