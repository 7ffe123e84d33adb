"""The stroke between its knots: path, velocity and torque constraints checked densely along the motion.

A stroke of :class:`impulsekit.optimize.trajectory.TrajectoryOptimizer` is a C2 cubic spline of
the independent joints (q'' linear in time between knots, the transcription's own interpolation,
the one a controller replays from the CSV). The knots satisfying their constraints says nothing
about the motion in between: this module samples each segment at ``points`` interior instants
(and the knots), rebuilds every joint there (a closed chain's dependent joints from the closure,
started from the segment's first knot), and measures, in the units a user reads,

* the contact's distance from the saw line (m) and its speed across the line (m/s),
* the smallest speed along the line (m/s; negative: the saw runs backwards),
* the largest |q'| / velocity limit, |T| / effort limit over the joints (a closed chain's
  dependent joints' velocities too), and how far a joint leaves its position range (rad or m).

Each figure comes with the segment and the fraction of it where it is largest. Evaluation only
(the generated functions, numpy): nothing here changes a stroke.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impulsekit.model import Model

POINTS = 20
"""Interior instants sampled per segment by default (besides the two knots)."""
POSITION_NOTE = 1e-8
"""A joint this far (rad or m) outside its range is named in the text (IPOPT keeps bounds to about 1e-9)."""


@dataclass(frozen=True)
class BetweenKnots:
    """The largest deviations of a stroke along its whole motion (see the module docstring).

    Parameters
    ----------
    points : int
        Interior instants sampled per segment.
    line_distance : float
        Largest distance of the contact from the saw line, m.
    cross_speed : float
        Largest contact speed across the line, m/s.
    min_forward_speed : float
        Smallest contact speed along the line, m/s (negative: backwards).
    velocity_ratio : float
        Largest |q'_j| / velocity limit over the joints with a finite limit (dependent ones too).
    torque_ratio : float
        Largest |T_j| / effort limit over the independent joints with a finite limit.
    position_excess : float
        Largest distance of a joint outside its position range, rad or m (0 inside).
    where : dict
        For each figure, ``[segment, fraction]`` where it is largest (segment k runs from knot k
        to k + 1, the fraction of its duration).
    """

    points: int
    line_distance: float
    cross_speed: float
    min_forward_speed: float
    velocity_ratio: float
    torque_ratio: float
    position_excess: float
    where: dict

    def holds(self, distance_tol: float = 1e-6, relative_tol: float = 1e-6) -> bool:
        """Whether the stroke meets its constraints along the whole motion.

        Parameters
        ----------
        distance_tol : float, default 1e-6
            On the line within this, m (and no backward speed beyond this per second).
        relative_tol : float, default 1e-6
            Speeds and torques within (1 + this) times their limits, joints within this of their ranges.

        Returns
        -------
        bool
            True when every figure is within its tolerance.
        """
        return bool(self.line_distance <= distance_tol and self.min_forward_speed >= -distance_tol
                    and self.velocity_ratio <= 1 + relative_tol and self.torque_ratio <= 1 + relative_tol
                    and self.position_excess <= relative_tol)

    def to_dict(self) -> dict:
        """The figures as a JSON-able dict (names with units).

        Returns
        -------
        dict
            ``points_per_segment``, ``line_distance_m``, ``cross_speed_m_s``, ``min_forward_speed_m_s``,
            ``velocity_ratio``, ``torque_ratio``, ``position_excess``, ``where``.
        """
        return {"points_per_segment": self.points, "line_distance_m": self.line_distance, "cross_speed_m_s": self.cross_speed,
                "min_forward_speed_m_s": self.min_forward_speed, "velocity_ratio": self.velocity_ratio, "torque_ratio": self.torque_ratio,
                "position_excess": self.position_excess, "where": self.where}

    def text(self) -> str:
        """One line for the command line (:func:`describe`).

        Returns
        -------
        str
            The figures.
        """
        return describe(self.to_dict())


def describe(figures: dict) -> str:
    """One line of the figures of :meth:`BetweenKnots.to_dict` (as a result's JSON holds them).

    Parameters
    ----------
    figures : dict
        The figures.

    Returns
    -------
    str
        What a user reads.
    """
    f = figures
    return (f"between knots ({f['points_per_segment']} points per segment): {f['line_distance_m']:.2g} m off the line, "
            f"{f['cross_speed_m_s']:.2g} m/s across it, speed along it >= {f['min_forward_speed_m_s']:.3g} m/s, "
            f"joint speed <= {f['velocity_ratio']:.6g} x limit, torque <= {f['torque_ratio']:.6g} x limit"
            + (f", {f['position_excess']:.2g} outside a joint range" if f["position_excess"] > POSITION_NOTE else ""))


def spline(t0: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, fractions: np.ndarray):
    """The transcription's interpolation inside each segment: q'' linear in time, q' and q integrated from the knot before.

    Parameters
    ----------
    t0 : ndarray, shape (K,)
        Knot times, s.
    q : ndarray, shape (K, n)
        The independent joints at the knots.
    qd : ndarray, shape (K, n)
        Their velocities.
    qdd : ndarray, shape (K, n)
        Their accelerations.
    fractions : ndarray, shape (P,)
        Instants inside a segment, as fractions of its duration.

    Returns
    -------
    tuple of ndarray
        q, q', q'' at every (segment, fraction), shape ((K - 1) * P, n), segment-major.
    """
    dt = np.diff(t0)[:, None, None]  # (K-1, 1, 1)
    s = np.asarray(fractions, dtype=float)[None, :, None] * dt  # time into the segment
    a0, a1 = qdd[:-1, None, :], qdd[1:, None, :]
    j = (a1 - a0) / dt  # the jerk, constant in the segment
    acc = a0 + j * s
    vel = qd[:-1, None, :] + a0 * s + j * s**2 / 2
    pos = q[:-1, None, :] + qd[:-1, None, :] * s + a0 * s**2 / 2 + j * s**3 / 6
    n = q.shape[1]
    return pos.reshape(-1, n), vel.reshape(-1, n), acc.reshape(-1, n)


def check_between_knots(model: Model, time: np.ndarray, joints: np.ndarray, qd: np.ndarray, qdd: np.ndarray, *, start, axis, normal,
                        height: float, effort, velocity, dependent_velocity=None, cutting_force=None, d_saw: float = 1e-3,
                        effort_lower=None,
                        workpiece_inverse_mass: float = 0.0, restitution: float = 0.0, points: int = POINTS) -> BetweenKnots:
    """Sample a stroke densely along its own spline and measure its constraints there.

    Parameters
    ----------
    model : Model
        The loaded model.
    time : array_like, shape (K,)
        Knot times, s.
    joints : array_like, shape (K, N)
        Every joint at the knots.
    qd : array_like, shape (K, n)
        The independent joints' velocities at the knots.
    qdd : array_like, shape (K, n)
        Their accelerations.
    start : array_like, shape (task_dim,)
        The line's point at the stroke's start (height 0), m.
    axis : array_like, shape (task_dim,)
        The unit direction of the stroke.
    normal : array_like, shape (task_dim,)
        The unit height axis.
    height : float
        The stroke's height along ``normal``, m.
    effort : array_like, shape (n,)
        Effort limits (inf: none); the upper bound when ``effort_lower`` is given.
    velocity : array_like, shape (n,)
        Velocity limits of the independent joints.
    dependent_velocity : array_like, shape (N - n,), optional
        A closed chain's dependent joints' velocity limits.
    cutting_force : float or "chips" or None
        The workpiece's push back in the torques (see :mod:`impulsekit.optimize.torque`).
    d_saw : float, default 1e-3
        Tooth pitch, m (for "chips").
    workpiece_inverse_mass : float, default 0.0
        1 / M_c, 1/kg (for "chips").
    restitution : float, default 0.0
        e (for "chips").
    effort_lower : array_like, shape (n,), optional
        The most negative torques of asymmetric effort pairs (default ``-effort``).
    points : int, default POINTS
        Interior instants per segment.

    Returns
    -------
    BetweenKnots
        The largest deviations and where they are.
    """
    t, J, qd, qdd = (np.asarray(a, dtype=float) for a in (time, joints, qd, qdd))
    K, N, n = J.shape[0], model.n_joints, model.n
    ia = model.independent_index
    fr = np.linspace(0.0, 1.0, points + 2)
    P = fr.size
    qa, v, a = spline(t, J[:, ia], qd, qdd, fr)
    if model.closed:  # the dependent joints from the closure, each segment started from its first knot
        Jall = np.full((qa.shape[0], N), np.nan)
        for k in range(K - 1):
            rows = slice(k * P, (k + 1) * P)
            Jall[rows] = model.assemble(qa[rows], guess=J[k]).joints
    else:
        Jall = qa
    ax, nm = np.asarray(axis, dtype=float), np.asarray(normal, dtype=float)
    o = np.asarray(start, dtype=float) + float(height) * nm
    x = model.evaluate("contact_position", q=Jall)["contact_position"].reshape(-1, model.task_dim)
    G = model.evaluate("contact_jacobian", q=Jall)["contact_jacobian"]
    cv = np.einsum("kij,kj->ki", G, v)
    r = x - o
    along = cv @ ax
    dist = np.linalg.norm(r - (r @ ax)[:, None] * ax, axis=1)
    cross = np.linalg.norm(cv - along[:, None] * ax, axis=1)
    tau = model.evaluate("inverse_dynamics", q=Jall, qd=v, qdd=a)["tau"].reshape(-1, n)
    force = np.zeros(len(tau))
    if isinstance(cutting_force, str):
        imp = model.evaluate("impulse", q=Jall, direction=ax, speed=along[:, None], restitution=float(restitution),
                             workpiece_inverse_mass=float(workpiece_inverse_mass))["impulse"].ravel()
        force = imp * along / d_saw
    elif cutting_force is not None:
        force[:] = float(cutting_force)
    tau = tau + np.einsum("kij,i->kj", G, ax) * force[:, None]
    ratio = lambda val, lim: np.where(np.isfinite(lim), np.abs(val) / np.where(np.isfinite(lim), lim, 1.0), 0.0).max(axis=1)  # noqa: E731
    vel_r = ratio(v, np.asarray(velocity, dtype=float)[None])
    dep = [i for i in range(N) if i not in ia]
    if dep and dependent_velocity is not None and np.size(dependent_velocity):
        Gp = model.evaluate("joint_kic", joints=Jall)["joint_jacobian"][:, dep, :]
        vel_r = np.maximum(vel_r, ratio(np.einsum("kij,kj->ki", Gp, v), np.asarray(dependent_velocity, dtype=float)[None]))
    upper = np.asarray(effort, dtype=float)[None]
    lower = -upper if effort_lower is None else np.asarray(effort_lower, dtype=float)[None]
    tq_r = np.maximum(ratio(np.maximum(tau, 0.0), upper), ratio(np.minimum(tau, 0.0), lower))  # signed: asymmetric pairs
    lo, hi = model.joint_limits[:, 0][None], model.joint_limits[:, 1][None]
    excess = np.maximum(0.0, np.maximum(lo - Jall, Jall - hi)).max(axis=1)
    figs = {"line_distance": dist, "cross_speed": cross, "min_forward_speed": -along, "velocity_ratio": vel_r, "torque_ratio": tq_r,
            "position_excess": excess}
    out, where = {}, {}
    for name, arr in figs.items():
        bad = ~np.isfinite(arr)
        i = int(np.argmax(bad)) if bad.any() else int(np.argmax(arr))
        val = math.inf if bad.any() else float(arr[i])
        out[name] = -val if name == "min_forward_speed" else val
        where[name] = [i // P, float(fr[i % P])]
    return BetweenKnots(points, where=where, **out)


def check_result(model: Model, result, points: int = POINTS) -> BetweenKnots:
    """:func:`check_between_knots` on a :class:`~impulsekit.optimize.trajectory_result.TrajectoryResult`.

    Parameters
    ----------
    model : Model
        The model it was solved on.
    result : TrajectoryResult
        A successful stroke (its settings carry the line).
    points : int, default POINTS
        Interior instants per segment.

    Returns
    -------
    BetweenKnots
        The largest deviations and where they are.
    """
    s, lim = result.settings, result.limits
    return check_between_knots(model, result.time, result.joints, result.qd, result.qdd, start=s["line_start"], axis=s["line_axis"],
                               normal=s["line_normal"], height=result.height, effort=lim["effort"], effort_lower=lim.get("effort_lower"),
                               velocity=lim["velocity"],
                               dependent_velocity=lim.get("dependent_velocity"), cutting_force=s.get("cutting_force"), d_saw=s["d_saw"],
                               workpiece_inverse_mass=s["workpiece_inverse_mass"], restitution=s["restitution"], points=points)
