"""The impulse of a loaded model at its contact: eqs. (12), (14), (19), the effective mass and
the singularity flag.

:class:`ImpulseQuantities` holds the impulse methods of :class:`impulsekit.model.Model`;
:class:`ImpulseReport` is what :meth:`~ImpulseQuantities.impulse_report` returns. The
denominator of eq. (12) adds the arm's mobility along n, n^T G I*^-1 G^T n, to the workpiece's
inverse effective mass 1 / M_c; a posture where the arm cannot move along n is flagged
singular (:data:`SINGULAR_RATIO`) rather than reported as a huge number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impulsekit import inputs as valid
from impulsekit.core.errors import InputError
from impulsekit.inputs import DEFAULT_WORKPIECE, posture_doc, workpiece_inverse_mass

SINGULAR_RATIO = 1e10
"""A posture is singular along n when the arm's effective mass along n exceeds this many
times the arm's total mass: the arm cannot move along n (a kinematic singularity)."""


@dataclass(frozen=True)
class ImpulseReport:
    """The impulse model at one posture or a batch (arrays with a leading N axis).

    Parameters
    ----------
    impulse : float or ndarray, shape (N,)
        F_imp, eq. (19), N s, non-negative (inf when ``singular`` against a rigid wall).
    impulse_vector : ndarray, shape (m,) or (N, m)
        F~_I, eq. (12), the impulse on the arm at the contact in the base frame, N s.
    velocity_jump : ndarray, shape (n,) or (N, n)
        Joint velocity jump, eq. (6), rad/s or m/s.
    effective_mass : float or ndarray, shape (N,)
        The arm's effective mass along n, kg (inf when singular).
    mobility : float or ndarray, shape (N,)
        n^T G I*^-1 G^T n, 1/kg.
    singular : bool or ndarray, shape (N,)
        The arm cannot move along n at this posture (see ``SINGULAR_RATIO``).
    """

    impulse: np.ndarray | float
    impulse_vector: np.ndarray
    velocity_jump: np.ndarray
    effective_mass: np.ndarray | float
    mobility: np.ndarray | float
    singular: np.ndarray | bool


class ImpulseQuantities:
    """The impulse methods of :class:`impulsekit.model.Model` (a base class of it: use the model).

    It takes no parameters itself; :class:`~impulsekit.model.Model` is built by
    :func:`impulsekit.model.load`.
    """

    def _flag(self, mobility: np.ndarray) -> np.ndarray:
        return mobility * self.total_mass * SINGULAR_RATIO <= 1.0

    @posture_doc
    def impulse(self, q, direction, speed: float = 0.6, workpiece_mass: float | str = DEFAULT_WORKPIECE, restitution: float = 0.0, *, joints=None, guess=None, check_limits: bool = True):
        """The impulse measure F_imp of eq. (19), N s.

        At a posture where the arm cannot move along n (see :meth:`impulse_report`) the
        rigid-wall impulse is ``inf``. A posture outside the joint limits raises
        :class:`JointLimitError` unless ``check_limits=False`` (every posture-taking method takes it).

        Parameters
        ----------
        {q}
        {direction}
        speed : float, default 0.6
            Contact speed |v_I| along n, m/s.
        {contact}
        {posture_options}

        Returns
        -------
        float or ndarray, shape (N,)
            F_imp in N s: a float for one posture, (N,) for a batch.

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> f = m.impulse([0.3, 1.2, 0.0], direction=(1, 0), speed=0.6, workpiece_mass="soft")
        >>> 0 < f < 0.6 * 0.35  # bounded by the workpiece's own momentum M_c |v_I|
        True
        >>> m.impulse(np.array([[0.3, 1.2, 0.0], [0.2, 1.0, 0.1]]), (1, 0)).shape
        (2,)
        """
        if joints is None and self._backend.fast_impulse:
            fast = self._impulse_point(q, direction, speed, workpiece_mass, restitution, check_limits)
            if fast is not None:
                return fast
        rep = self.impulse_report(q, direction, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution, vector=False,
                                  joints=joints, guess=guess, check_limits=check_limits)
        return rep.impulse

    def _impulse_point(self, q, direction, speed, workpiece_mass, e, check_limits: bool = True) -> float | None:
        """:meth:`impulse` at one valid posture, checked once and evaluated through the backend's buffer.

        Returns None for anything but one well-formed case the validators accept; the general
        path then evaluates it or raises the usual error (in its own order of checks), so both
        paths accept and reject the same inputs and give the same numbers.
        """
        lo, hi = self._posture_range(check_limits)
        qs = valid.one_posture(q, lo, hi)  # shape, finiteness, MAX_JOINT_VALUE and the limits at once
        ds = self._unit_direction(direction)
        if qs is None or ds is None:
            return None  # the general path assembles the batch, or raises the shape, bound or limit error
        try:
            v, e, inv_mc = valid.contact_speed(speed), valid.restitution(e), workpiece_inverse_mass(workpiece_mass)
        except InputError:
            return None
        out = self._backend.impulse_point(qs, ds, v, e, inv_mc)
        if out is None:
            return None
        imp, mob = out
        if mob * self.total_mass * SINGULAR_RATIO <= 1.0:  # self._flag, for one case
            if inv_mc == 0.0:
                return math.inf if v > 0 else 0.0
            return (1 + e) * v / inv_mc
        return imp

    def _unit_direction(self, direction) -> list[float] | None:
        """:func:`impulsekit.inputs.direction_floats`, remembered for a direction given as a tuple (a stroke's fixed n)."""
        if type(direction) is not tuple:
            return valid.direction_floats(direction, self.task_dim)
        memo = self.__dict__.setdefault("_unit_directions", {})
        try:
            return memo[direction]
        except KeyError:
            pass
        except TypeError:  # an element that is not hashable
            return valid.direction_floats(direction, self.task_dim)
        ds = valid.direction_floats(direction, self.task_dim)
        if len(memo) < 256:
            memo[direction] = ds
        return ds

    @posture_doc
    def impulse_report(
        self,
        q,
        direction,
        speed: float = 0.6,
        workpiece_mass: float | str = DEFAULT_WORKPIECE,
        restitution: float = 0.0,
        object_velocity=None,
        vector: bool = True,
        *,
        joints=None,
        guess=None,
        check_limits: bool = True,
    ) -> ImpulseReport:
        """Impulse, impulse vector, velocity jump, effective mass and the singularity flag.

        The contact moves at ``speed`` along ``direction`` (v_I = |v_I| n, eq. 19); the
        workpiece moves at ``object_velocity`` (default at rest, eq. 14).

        Parameters
        ----------
        {q}
        {direction}
        speed : float, default 0.6
            Contact speed |v_I| along n, m/s.
        {contact}
        object_velocity : array_like, shape (m,), optional
            The workpiece's velocity v_c in the base frame, m/s (default at rest).
        vector : bool, default True
            Also compute the impulse vector and the velocity jump (False leaves them NaN, faster
            for large batches).
        {posture_options}

        Returns
        -------
        ImpulseReport
            Floats for one posture, arrays with a leading N axis for a batch.

        Examples
        --------
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> r = m.impulse_report([0.3, 1.2, 0.0], direction=(1, 0), workpiece_mass="wall")
        >>> bool(r.singular), r.impulse_vector.shape, r.velocity_jump.shape
        (False, (2,), (3,))
        >>> abs(r.impulse - r.effective_mass * 0.6) < 1e-9  # rigid wall: F_imp = m_eff |v_I|
        True
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        rows = qa.shape[0]
        n = self._direction(direction, rows)
        speed = valid.contact_speed(speed)
        e = valid.restitution(restitution)
        inv_mc = workpiece_inverse_mass(workpiece_mass)
        out = self.evaluate("impulse", q=qa, direction=n, speed=speed, restitution=e, workpiece_inverse_mass=inv_mc)
        mob = out["mobility"].reshape(rows)
        imp = out["impulse"].reshape(rows)
        singular = self._flag(mob)
        with np.errstate(divide="ignore"):
            meff = np.where(singular, np.inf, 1.0 / np.where(singular, 1.0, mob))
        if inv_mc == 0.0:
            imp = np.where(singular, np.inf if speed > 0 else 0.0, imp)
        else:
            # the rigid arm moves nothing along n: the workpiece's mass alone takes the blow
            imp = np.where(singular, (1 + e) * speed / inv_mc, imp)
        if vector:
            vc = np.zeros((1, self.task_dim)) if object_velocity is None else self._vectors(object_velocity, rows, "object_velocity", speed=True)
            vo = self.evaluate(
                "impulse_vector", q=qa, direction=n, velocity=speed * n, object_velocity=vc, restitution=e, workpiece_inverse_mass=inv_mc
            )
            jump = vo["velocity_jump"][..., 0]
            # v_I = |v_I| n: F~_I = -F_imp n (eq. 12); written so that inf * 0 stays 0
            with np.errstate(invalid="ignore"):
                fvec = np.where(n == 0.0, 0.0, -imp[:, None] * n)
            bad = singular & (inv_mc == 0.0)
            if np.any(bad):
                jump = np.where(bad[:, None], np.nan, jump)
        else:
            fvec = np.full((rows, self.task_dim), np.nan)
            jump = np.full((rows, self.n), np.nan)
        if batch:
            return ImpulseReport(imp, fvec, jump, meff, mob, singular)
        return ImpulseReport(float(imp[0]), fvec[0], jump[0], float(meff[0]), float(mob[0]), bool(singular[0]))

    @posture_doc
    def impulse_vector(self, q, direction, velocity, object_velocity=None, workpiece_mass: float | str = DEFAULT_WORKPIECE, restitution: float = 0.0, *, joints=None, guess=None, check_limits: bool = True):
        """Eq. (12): the impulse on the arm and the joint velocity jump for a general contact velocity.

        At a posture singular along n (see :meth:`impulse_report`) against a rigid wall the
        impulse is unbounded, as in :meth:`impulse_report`: F~_I is ``-inf * n`` for an approach
        speed (v_I - v_c) . n > 0 (``+inf * n`` for a negative one, 0 for none), 0 in every
        component where n is 0, and the velocity jump is NaN.

        Parameters
        ----------
        {q}
        {direction}
        velocity : array_like, shape (m,) or (N, m)
            The contact point's velocity v_I in the base frame, m/s.
        object_velocity : array_like, shape (m,), optional
            The workpiece's velocity v_c in the base frame, m/s (default at rest).
        {contact}
        {posture_options}

        Returns
        -------
        impulse_vector : ndarray, shape (m,) or (N, m)
            F~_I on the arm at the contact, base frame, N s.
        velocity_jump : ndarray, shape (n,) or (N, n)
            Joint velocity jump of eq. (6), rad/s or m/s.

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> f, jump = m.impulse_vector([0.3, 1.2, 0.0], (1, 0), velocity=(0.6, 0), workpiece_mass="wall")
        >>> round(float(f[0]), 4), jump.shape  # the wall pushes back along -x
        (-0.2937, (3,))
        >>> bool(np.isclose(-f[0], m.effective_mass([0.3, 1.2, 0.0], (1, 0)) * 0.6))  # rigid wall: m_eff |v_I|
        True
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        rows = qa.shape[0]
        n = self._direction(direction, rows)
        v = self._vectors(velocity, rows, "velocity", speed=True)
        vc = np.zeros((1, self.task_dim)) if object_velocity is None else self._vectors(object_velocity, rows, "object_velocity", speed=True)
        inv_mc = workpiece_inverse_mass(workpiece_mass)
        out = self.evaluate(
            "impulse_vector", q=qa, direction=n, velocity=v, object_velocity=vc,
            restitution=valid.restitution(restitution), workpiece_inverse_mass=inv_mc,
        )
        fvec, jump = out["impulse_vector"][..., 0], out["velocity_jump"][..., 0]
        if inv_mc == 0.0:
            bad = self._flag(self.evaluate("effective_mass", q=qa, direction=n)["mobility"].reshape(rows))
            if np.any(bad):
                approach = np.sign(np.sum((v - vc) * n, axis=1))
                with np.errstate(invalid="ignore"):
                    unbounded = np.where((n == 0.0) | (approach[:, None] == 0.0), 0.0, -approach[:, None] * np.inf * n)
                fvec = np.where(bad[:, None], unbounded, fvec)
                jump = np.where(bad[:, None], np.nan, jump)
        return (fvec, jump) if batch else (fvec[0], jump[0])

    @posture_doc
    def effective_mass(self, q, direction, *, joints=None, guess=None, check_limits: bool = True):
        """The arm's effective mass along n, 1 / (n^T G I*^-1 G^T n).

        Parameters
        ----------
        {q}
        {direction}
        {posture_options}

        Returns
        -------
        float or ndarray, shape (N,)
            Effective mass, kg (inf when singular).

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> q, n = [0.3, 1.2, 0.0], np.array([1.0, 0.0])
        >>> round(m.effective_mass(q, n), 4)
        0.4895
        >>> G, I = m.contact_jacobian(q), m.inertia(q)
        >>> round(float(1 / (n @ G @ np.linalg.solve(I, G.T @ n))), 4)  # 1 / (n^T G I*^-1 G^T n)
        0.4895
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        n = self._direction(direction, qa.shape[0])
        mob = self.evaluate("effective_mass", q=qa, direction=n)["mobility"].reshape(-1)
        with np.errstate(divide="ignore"):
            meff = np.where(self._flag(mob), np.inf, 1.0 / np.where(self._flag(mob), 1.0, mob))
        return meff if batch else float(meff[0])
