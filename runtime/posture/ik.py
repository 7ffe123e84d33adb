"""Inverse kinematics of the contact point under a posture policy, for one target or many.

The residual ``[x(q) - target; policy rows]`` is built once per policy in casadi from the
generated contact functions and solved by batched Newton steps
(:func:`impulsekit.core.newton.solve`) from Halton seeds over the free joints' ranges. Among
the converged solutions that satisfy the limits and the branch conditions the one nearest the
middle of the joint ranges is taken; a target with none is unreachable (NaN plus a mask in
maps, an :class:`~impulsekit.core.errors.UnreachableError` for a single point). The
impulse-optimal policy is an optimisation, not inverse kinematics: it is solved a layer up, by
:func:`impulsekit.optimize.policy.posture_solver`.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from impulsekit.core import newton
from impulsekit.core.angles import wrap_into_limits
from impulsekit.core.buffers import BufferedFunction
from impulsekit.core.errors import InputError
from impulsekit.core.halton import halton
from impulsekit.posture.policies import Policy, parse_policy
from impulsekit.posture.result import IKResult, PolicySolver

TOL = 1e-10  # residual norm accepted as converged, m (and rad)
STOP_TOL = 1e-3 * TOL  # Newton stops below this: the step after TOL brings a posture to round-off, as a fixed count did
ITERATIONS = 40
CHUNK = 512  # columns per mapped casadi call of the IK system


class _Newton:
    """The policy's square system ``[x(q) - target; policy rows; closure]`` in casadi, solved by
    :func:`impulsekit.core.newton.solve` (undamped Newton, steps of at most 0.5 rad or m)."""

    def __init__(self, model, policy: Policy):
        # over every joint: a closed chain's closure rows join the contact rows
        n, m = model.n_joints, model.task_dim
        free = policy.free(n)
        closure_rows = int(model.function("closure").size_out(0)[0]) if model.closed else 0
        rows = m + (1 if policy.tool_angle is not None else 0) + closure_rows
        if len(free) != rows:
            raise InputError(
                f"policy {policy.name!r}: {len(free)} free joints for {rows} conditions on {model.name}; "
                f"fix {len(free) - rows} more joint(s)" if len(free) > rows else
                f"policy {policy.name!r}: {len(free)} free joints cannot meet {rows} conditions on {model.name}"
            )
        self.free, self.rows = free, rows
        u = ca.SX.sym("u", len(free))
        t = ca.SX.sym("t", m)
        q = ca.SX.zeros(n)
        for i, v in policy.fixed:
            q[i] = v
        for k, i in enumerate(free):
            q[i] = u[k]
        r = model.function("contact_position")(q) - t
        if policy.tool_angle is not None:
            r = ca.vertcat(r, model.function("contact_orientation")(q) - policy.tool_angle)
        if closure_rows:
            r = ca.vertcat(r, model.function("closure")(q)[0])
        self.system = ca.Function("ik_system", [u, t], [r, ca.densify(ca.jacobian(r, u))], ["u", "t"], ["residual", "jacobian"])
        self.fixed = [(int(i), float(v)) for i, v in policy.fixed]
        self.n = n
        self._chunk: tuple | None = None

    def __getstate__(self):
        return self.__dict__ | {"_chunk": None}  # casadi's buffers hold raw pointers: rebuilt on first use

    def q(self, u: np.ndarray) -> np.ndarray:
        """u (K, f) -> every joint (K, n): the free joints from u, the fixed ones at their values."""
        q = np.zeros((len(u), self.n))
        for i, v in self.fixed:
            q[:, i] = v
        q[:, self.free] = u
        return q

    def evaluate(self, x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x (K, f), t (K, m) -> residual (K, rows), Jacobian (K, rows, f): the system mapped over
        CHUNK columns, fed chunk by chunk through casadi's zero-copy buffers (no DM conversion)."""
        f, rows = len(self.free), self.rows
        if self._chunk is None:
            fm = BufferedFunction(self.system.map(CHUNK, "serial"))
            # the buffer's own arrays, case-major: each column of the mapped call is one case
            views = (fm.inputs[0].reshape(CHUNK, f), fm.inputs[1].reshape(CHUNK, t.shape[1]),
                     fm.outputs[0].reshape(CHUNK, rows), fm.outputs[1].reshape(CHUNK, f, rows))
            self._chunk = (fm, views)
        fm, (ux, ut, ur, uj) = self._chunk
        K = len(x)
        r, J = np.empty((K, rows)), np.empty((K, rows, f))
        for a in range(0, K, CHUNK):
            b = min(K, a + CHUNK)
            ux[: b - a], ut[: b - a] = x[a:b], t[a:b]
            fm.trigger()
            r[a:b] = ur[: b - a]
            J[a:b] = uj[: b - a].transpose(0, 2, 1)  # each column's Jacobian block is column-major
        return r, J

    def run(self, u0: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """u0 (K, f), targets (K, m) -> (u (K, f), residual norm (K,))."""
        res = newton.solve(lambda x, index: self.evaluate(x, targets[index]), None, u0, tol=STOP_TOL, max_iterations=ITERATIONS,
                           max_step=0.5)
        return res.x, res.residual


class PostureSolver(PolicySolver):
    """Inverse kinematics of the contact point under a policy, for one target or many.

    Parameters
    ----------
    model : Model
        The loaded model.
    policy : Policy or str, optional
        The posture policy, or its text for :func:`~impulsekit.posture.policies.parse_policy`
        (default: the model's default policy).
    seeds : int, optional
        Number of Halton starting points over the free joints' ranges (5 % to 95 % of each
        range; ``+-pi`` for unlimited joints).

    Raises
    ------
    InputError
        The policy leaves more or fewer free joints than it has conditions, or cannot be parsed.
    """

    def __init__(self, model, policy: Policy | str | None = None, seeds: int = 8):
        self.model = model
        self.policy = parse_policy(model, policy)
        if self.policy.optimize is not None:
            # an optimisation per contact point, not a square system: the layer above solves it
            raise InputError(f"policy {self.policy.name!r}: the impulse-optimal policy is an optimisation, not inverse kinematics; "
                             "impulsekit.optimize.policy.posture_solver(model, policy) solves it (the command line does)")
        self.newton = _Newton(model, self.policy)
        lim = model.joint_limits[self.newton.free]
        lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -math.pi)
        hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], math.pi)
        # deterministic seeds spread over the free joints' ranges (a Halton set)
        h = halton(seeds, len(self.newton.free))
        self.seeds = lo + (hi - lo) * (0.05 + 0.9 * h)

    def solve(self, targets) -> IKResult:
        """The postures reaching each target under the policy.

        Each target is solved from every seed; among the converged solutions (residual below
        ``TOL``) within the joint limits and on the policy's branch, the one nearest the middle of
        the joint ranges is taken.

        Parameters
        ----------
        targets : array_like, shape (K, m) or (m,)
            Contact points in the base frame, m (m: the model's task dimension).

        Returns
        -------
        IKResult
            The postures, the reachable mask and a reason per unreachable target (outside the
            reach, every solution outside the joint limits, or none on the policy's branch).

        Raises
        ------
        InputError
            A target is not finite or has the wrong number of coordinates.
        """
        model, n = self.model, self.model.n_joints
        T = self.targets(targets)
        K, S = T.shape[0], self.seeds.shape[0]
        u0 = np.repeat(self.seeds, K, axis=0)  # seed-major
        tt = np.tile(T, (S, 1))
        u, res = self.newton.run(u0, tt)
        q = self.newton.q(u)
        q = wrap_into_limits(q, model.all_joint_types, model.joint_limits)
        conv = np.isfinite(res) & (res < TOL) & np.all(np.isfinite(q), axis=1)
        lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
        inlim = np.all((q >= lo - 1e-9) & (q <= hi + 1e-9), axis=1)
        br = np.ones(K * S, dtype=bool)
        for j, sgn in self.policy.branch:
            br &= sgn * q[:, j] >= -1e-12
        ok = conv & inlim & br
        fin = np.isfinite(lo) & np.isfinite(hi)  # an unlimited joint (inf - inf) gets the centre 0 and the span 2 pi
        mid = np.where(fin, 0.5 * (np.where(fin, lo, 0.0) + np.where(fin, hi, 0.0)), 0.0)
        span = np.where(fin, np.where(fin, hi, 0.0) - np.where(fin, lo, 0.0), 2 * math.pi)
        cost = np.where(ok, np.sum(((q - mid) / span) ** 2, axis=1), np.inf).reshape(S, K)
        best = np.argmin(cost, axis=0)
        qs = q.reshape(S, K, n)[best, np.arange(K)]
        reach = np.isfinite(cost[best, np.arange(K)])
        qs[~reach] = np.nan
        reasons = []
        convK = conv.reshape(S, K)
        limK = (conv & inlim).reshape(S, K)
        # per target, the joints some converged solution violates
        viol = (((q < lo - 1e-9) | (q > hi + 1e-9)).reshape(S, K, n) & convK[:, :, None]).any(axis=0)
        for k in range(K):
            if reach[k]:
                reasons.append("")
            elif not convK[:, k].any():
                reasons.append("outside the reach of the arm under this policy")
            elif not limK[:, k].any():
                bad = sorted(model.joints[j] for j in np.flatnonzero(viol[k]))
                reasons.append("every solution violates the joint limits of " + ", ".join(bad))
            else:
                reasons.append("no solution on the policy's branch (" + ", ".join(f"{model.joints[j]} {'>=' if s > 0 else '<='} 0" for j, s in self.policy.branch) + ")")
        return IKResult(qs[:, model.independent_index], reach, reasons, joints=qs)
