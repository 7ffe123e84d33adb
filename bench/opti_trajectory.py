"""The reference for bench_trajectory.py: the same stroke OCP written directly with casadi Opti.

The problem impulsekit.optimize.trajectory solves (objective "total", no cutting force, free end
velocities, height fixed), written the way a casadi user would: one Opti variable per knot
quantity, the model's generated functions called per knot (MX call nodes), the same spline
transcription, limits, smoothing term and IPOPT options. It starts from the same point.
Benchmark code only: nothing in impulsekit imports it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from impulsekit.optimize.constant_speed import trapezoid_weights
from impulsekit.optimize.settings import IPOPT_OPTIONS
from impulsekit.optimize.trajectory import DT_MIN, SEGMENT_BAND, SMOOTHING, WARM_OPTIONS


class OptiStroke:
    """max mean F_imp per chip over (dt, q, q', q'', T) at K knots on the line y = height (a parameter)."""

    def __init__(self, model, xk: np.ndarray, effort: np.ndarray, velocity: np.ndarray, restitution=0.0, workpiece_inverse_mass=1 / 0.35):
        K, n = xk.size, model.n
        op = ca.Opti()
        self.opti = op
        self.h = op.parameter()
        self.dt = op.variable(K - 1)
        self.q, self.qd, self.qdd, self.tau = (op.variable(n, K) for _ in range(4))
        d = ca.DM([1.0, 0.0])
        lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
        F, V = [], []
        for k in range(K):
            q, qd, qdd, tau = self.q[:, k], self.qd[:, k], self.qdd[:, k], self.tau[:, k]
            op.subject_to(model.function("contact_position")(q=q)["contact_position"] == ca.vertcat(xk[k], self.h))
            v = ca.dot(model.function("contact_jacobian")(q=q)["contact_jacobian"] @ qd, d)
            F.append(model.function("impulse")(q=q, direction=d, speed=v, restitution=restitution,
                                               workpiece_inverse_mass=workpiece_inverse_mass)["impulse"])
            op.subject_to(tau == model.function("inverse_dynamics")(q=q, qd=qd, qdd=qdd)["tau"])
            op.subject_to(v >= 0)
            V.append(v)
            op.subject_to(op.bounded(lo, q, hi))
            op.subject_to(op.bounded(-velocity, qd, velocity))
            op.subject_to(op.bounded(-effort, tau, effort))
        for k in range(K - 1):
            dt = self.dt[k]
            a0, a1 = self.qdd[:, k], self.qdd[:, k + 1]
            op.subject_to(self.qd[:, k + 1] == self.qd[:, k] + dt * (a0 + a1) / 2)
            op.subject_to(self.q[:, k + 1] == self.q[:, k] + dt * self.qd[:, k] + dt**2 * (2 * a0 + a1) / 6)
            op.subject_to(op.bounded(-SEGMENT_BAND, dt * (V[k] + V[k + 1]) / 2 / (xk[k + 1] - xk[k]) - 1, SEGMENT_BAND))
        op.subject_to(self.dt >= DT_MIN)
        w = ca.DM(trapezoid_weights(K))
        self.F = ca.vertcat(*F)
        smooth = SMOOTHING * ca.sumsqr(self.qdd[:, 1:] - self.qdd[:, :-1]) / (K - 1)
        op.minimize(-ca.dot(w, self.F) + smooth)
        self.plugin = {k: v for k, v in IPOPT_OPTIONS.items() if k.startswith(("print_time", "show_eval"))} | {"calc_lam_p": False}
        self.ipopt = {k[6:]: v for k, v in IPOPT_OPTIONS.items() if k.startswith("ipopt.")} | {"max_iter": 1000, "mu_init": 1e-1}
        op.solver("ipopt", self.plugin, self.ipopt)
        self.sol, self.warm_options = None, False

    def solve(self, height: float, dt, q, qd, qdd, tau, warm: bool = False):
        """Solve at ``height`` from the given start (arrays (K-1,), (K, n) each), or from the last answer (``warm``)."""
        op = self.opti
        op.set_value(self.h, height)
        if warm and self.sol is not None:
            if not self.warm_options:  # the same warm-start options impulsekit's re-solve uses
                op.solver("ipopt", self.plugin, self.ipopt | {k[6:]: v for k, v in WARM_OPTIONS.items()})
                self.warm_options = True
            op.set_initial(self.sol.value_variables())
            op.set_initial(op.lam_g, self.sol.value(op.lam_g))
        else:
            for var, val in ((self.dt, dt), (self.q, q.T), (self.qd, qd.T), (self.qdd, qdd.T), (self.tau, tau.T)):
                op.set_initial(var, val)
        self.sol = op.solve()
        return float(np.asarray(self.sol.value(self.F)).ravel() @ trapezoid_weights(self.q.shape[1])), self.sol.stats()["iter_count"]

