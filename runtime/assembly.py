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


class ClosedChain:
    """A loaded closed chain's assembly as :class:`impulsekit.model.Model` uses it.

    The :class:`Assembler` plus what a model adds: the dependent joints wrapped into (and
    checked against) their limits, and the errors for one posture that does not assemble and
    for given joints that do not close the loops.

    Parameters
    ----------
    name : str
        The model's name, for the messages.
    closure : casadi.Function
        The closure function h(phi) and its Jacobian.
    info : dict
        The manifest's ``closure`` entry: ``independent_index``, ``dependent_index``, ``reference``.
    joint_types : sequence of str
        Every joint's type (``"revolute"`` or ``"prismatic"``).
    joint_limits : ndarray, shape (n_joints, 2)
        Every joint's limits, rad or m.
    no_wrap : set of int, optional
        Joints never wrapped by 2 pi (mimic joints: linear rows of the closure).
    """

    def __init__(self, name: str, closure: ca.Function, info: dict, joint_types, joint_limits: np.ndarray, no_wrap=()):
        self.name = name
        self.assembler = Assembler(closure, info["independent_index"], info["dependent_index"], info["reference"])
        self.joint_types = tuple(joint_types)
        self.joint_limits = np.asarray(joint_limits, dtype=float)
        self.no_wrap = set(no_wrap)

    def assemble(self, qa: np.ndarray, guess=None) -> Assembly:
        """Assemble, with NaN where it fails; outside the limits or at a parallel singularity counts as failed.

        Parameters
        ----------
        qa : ndarray, shape (K, n)
            Independent joint values, rad or m (validated).
        guess : array_like, shape (n_joints,), optional
            Starting point of the Newton solve (every joint), which picks the branch.

        Returns
        -------
        Assembly
            Every joint, shape (K, n_joints), with ``within_limits`` set.
        """
        asm = self.assembler.assemble(qa, guess)
        J = asm.joints
        ip = self.assembler.ip
        for j in ip:
            if self.joint_types[j] == "revolute" and j not in self.no_wrap:
                lo, hi = self.joint_limits[j]
                col = np.mod(J[:, j] + math.pi, 2 * math.pi) - math.pi
                if math.isfinite(lo):
                    cand = col + 2 * math.pi * np.ceil((lo - col) / (2 * math.pi))
                    col = np.where(cand <= hi + 1e-12, cand, col)
                J[:, j] = np.where(np.isnan(J[:, j]), np.nan, col)
        lo, hi = self.joint_limits[ip, 0], self.joint_limits[ip, 1]
        with np.errstate(invalid="ignore"):
            inlim = np.all((J[:, ip] >= lo - 1e-9) & (J[:, ip] <= hi + 1e-9), axis=1)
        ok = asm.assembled & inlim & ~asm.singular
        J[~ok] = np.nan
        return Assembly(J, ok, asm.residual, asm.condition, within_limits=inlim)

    def raise_unassembled(self, qa: np.ndarray, asm: Assembly) -> None:
        """Raise :class:`AssemblyError` saying why the first posture of ``asm`` did not assemble.

        Parameters
        ----------
        qa : ndarray, shape (K, n)
            The independent joint values assembled.
        asm : Assembly
            :meth:`assemble`'s result for them (``asm.assembled[0]`` False).

        Raises
        ------
        AssemblyError
            Always: no assembly reached, a dependent joint outside its limits, or a parallel singularity.
        """
        qs = ", ".join(f"{v:g}" for v in qa[0])
        if not np.isfinite(asm.residual[0]) or asm.residual[0] > 1e-6:
            why = f"no assembly reached (closure residual {asm.residual[0]:.3g}); try another guess"
        elif not asm.within_limits[0]:
            why = "the assembly puts a dependent joint outside its limits"
        else:
            why = f"at a parallel singularity (cond(A_p) = {asm.condition[0]:.3g})"
        raise AssemblyError(f"{self.name}: the closure does not assemble for q = [{qs}]: {why}")

    def check_closes(self, joints: np.ndarray) -> None:
        """Raise :class:`AssemblyError` unless every row of ``joints`` closes the loops.

        Parameters
        ----------
        joints : ndarray, shape (K, n_joints)
            Every joint, rad or m (validated by :func:`impulsekit.inputs.every_joint`).

        Raises
        ------
        AssemblyError
            A row's closure residual is 1e-9 or more (the first such row is named).
        """
        res = self.assembler.check(joints)
        bad = np.flatnonzero(~(res < 1e-9))
        if bad.size:
            raise AssemblyError(f"joints: expected a posture that closes the loops of {self.name}, got closure residual {res[bad[0]]:.3g} (row {bad[0]})")
