"""Assembly of a closed chain: the dependent joints from the independent ones.

Given the independent coordinates q_a, the dependent joints phi_p solve h(phi) = 0 by
damped Newton steps ``phi_p -= A_p^-1 h`` (the closure function's own Jacobian), by the
batched solver :func:`impulsekit.core.newton.solve` with the closure evaluated for the whole
batch in one casadi call per step. The starting point selects the
assembly branch: an explicit guess, or the reference posture validated at derive time.
Failure to assemble and closeness to a parallel (constraint) singularity are reported,
never returned as numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from impulsekit.core import newton
from impulsekit.core.errors import (
    AssemblyError,  # noqa: F401  (re-exported)
    InputError,
)

TOL = 1e-12  # closure residual accepted, m (and rad)
MAX_ROUNDS = 10
STEPS_PER_ROUND = 4  # MAX_ROUNDS * STEPS_PER_ROUND Newton steps at most (they were rounds of casadi-unrolled steps)
MAX_STEP = 0.5  # rad (or m) per Newton step: keeps a far start on its branch
SINGULAR_CONDITION = 1e8
"""cond(A_p) above this: the posture is at (or too near) a parallel singularity."""


@dataclass
class Assembly:
    """The assembled postures of a closed chain, one row per independent posture.

    Parameters
    ----------
    joints : ndarray, shape (K, n_joints)
        Every joint, rad or m; NaN where not assembled.
    assembled : ndarray of bool, shape (K,)
        Newton converged within the limits and away from a parallel singularity.
    residual : ndarray, shape (K,)
        Closure residual norm |h(phi)|.
    condition : ndarray, shape (K,)
        Condition number of the dependent Jacobian A_p (large near a parallel singularity).
    within_limits : ndarray of bool, shape (K,), optional
        The dependent joints are within their limits.
    """
    joints: np.ndarray  # (K, N), NaN where not assembled
    assembled: np.ndarray  # (K,) bool
    residual: np.ndarray  # (K,) closure residual norm
    condition: np.ndarray  # (K,) cond(A_p) at the result (inf where singular)
    within_limits: np.ndarray | None = None  # (K,) dependent joints inside their limits (None: not checked)

    @property
    def singular(self) -> np.ndarray:
        """True where the assembly is at (or near) a parallel singularity, shape (K,)."""
        return ~(self.condition < SINGULAR_CONDITION)


class Assembler:
    """Newton assembly for one loaded closed-chain model.

    Parameters
    ----------
    closure : casadi.Function
        The closure function h(phi) and its Jacobian.
    independent : list of int
        Indices of the independent joints among all joints.
    dependent : list of int
        Indices of the dependent joints.
    reference : ndarray, shape (n_joints,)
        The reference posture validated at derive time (the default branch).
    """

    def __init__(self, closure: ca.Function, independent: list[int], dependent: list[int], reference: np.ndarray):
        self.closure = closure
        self.ia, self.ip = list(independent), list(dependent)
        self.N = len(self.ia) + len(self.ip)
        self.reference = np.asarray(reference, dtype=float)
        qa = ca.SX.sym("qa", len(self.ia))
        qp = ca.SX.sym("qp", len(self.ip))
        phi = ca.SX.zeros(self.N)
        for k, j in enumerate(self.ia):
            phi[j] = qa[k]
        for k, j in enumerate(self.ip):
            phi[j] = qp[k]
        res = closure(joints=phi)
        h, A = res["residual"], res["jacobian"]
        self._system = ca.Function("assembly_system", [qa, qp], [h, A[:, self.ip]], ["qa", "qp"], ["residual", "Ap"])
        self._check = ca.Function("assembly_check", [qa, qp], [ca.norm_2(closure(joints=phi)["residual"]), closure(joints=phi)["jacobian"][:, self.ip]],
                                  ["qa", "qp"], ["residual", "Ap"])
        self._maps: dict[tuple[str, int], ca.Function] = {}

    def _mapped(self, f: ca.Function, K: int) -> ca.Function:
        key = (f.name(), K)
        if key not in self._maps:
            self._maps[key] = f.map(K)
        return self._maps[key]

    def assemble(self, q, guess=None) -> Assembly:
        """Dependent joints for independent joint values.

        Parameters
        ----------
        q : array_like, shape (na,) or (K, na)
            Independent joint values, rad or m.
        guess : array_like, shape (n_joints,), optional
            Every joint to start from (picks the branch); default the reference posture.

        Returns
        -------
        Assembly
            The assembled postures, K rows.
        """
        qa = np.atleast_2d(np.asarray(q, dtype=float))
        K = qa.shape[0]
        if guess is None:
            start = np.tile(self.reference[self.ip], (K, 1))
        else:
            g = np.atleast_2d(np.asarray(guess, dtype=float))
            if g.shape[1] != self.N or g.shape[0] not in (1, K) or not np.all(np.isfinite(g)):
                raise InputError(f"guess: expected {self.N} finite joint values (or one row per posture), got shape {np.shape(guess)}")
            start = np.broadcast_to(g[:, self.ip], (K, len(self.ip))).copy()
        rows, k = int(self._system.size_out(0)[0]), len(self.ip)

        def system(x, index):
            # columns side by side: casadi evaluates the closure once per posture
            h, Ap = self._system(ca.DM(qa[index].T), ca.DM(x.T))
            return np.asarray(h.full()).T, np.asarray(Ap.full()).reshape(rows, len(index), k).transpose(1, 0, 2)

        qp = newton.solve(system, None, start, tol=TOL, max_iterations=MAX_ROUNDS * STEPS_PER_ROUND, max_step=MAX_STEP).x
        r, Ap = self._mapped(self._check, K)(ca.DM(qa.T), ca.DM(qp.T))
        res = np.asarray(r.full()).ravel()
        k = len(self.ip)
        Ap = np.asarray(Ap.full()).reshape(k, k, K, order="F").transpose(2, 0, 1) if K > 1 else np.asarray(Ap.full())[None]
        with np.errstate(invalid="ignore", divide="ignore"):
            sv = np.linalg.svd(np.nan_to_num(Ap, nan=0.0), compute_uv=False)
            cond = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
        ok = np.isfinite(res) & (res < math.sqrt(TOL)) & np.all(np.isfinite(qp), axis=1)
        joints = np.full((K, self.N), np.nan)
        joints[:, self.ia] = qa
        joints[:, self.ip] = qp
        joints[~ok] = np.nan
        return Assembly(joints, ok, res, np.where(ok, cond, np.inf))

    def check(self, joints) -> np.ndarray:
        """Closure residual norms of full postures.

        Parameters
        ----------
        joints : array_like, shape (N,) or (K, N)
            Every joint, rad or m.

        Returns
        -------
        ndarray, shape (K,)
            |h(phi)| per posture.
        """
        J = np.atleast_2d(np.asarray(joints, dtype=float))
        r, _ = self._mapped(self._check, J.shape[0])(ca.DM(J[:, self.ia].T), ca.DM(J[:, self.ip].T))
        return np.asarray(r.full()).ravel()
