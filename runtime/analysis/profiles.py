"""Sawing-stroke profiles (paper section 5.1, figs. 8-10): F_imp along a horizontal stroke and
the impulse per chip over one period of the saw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impulsekit.analysis.points import impulse_at_points, material_label, policy_along
from impulsekit.core.errors import InputError
from impulsekit.model import DEFAULT_WORKPIECE, Model
from impulsekit.optimize.policy import posture_solver
from impulsekit.planes import stroke_axes
from impulsekit.posture import Policy, PostureSolver

D_SAW = 1e-3
"""Distance between two adjacent teeth of the saw, m (paper, after eq. 9)."""


@dataclass
class StrokeProfile:
    """The impulse of every chip along a sawing stroke (paper Fig. 9a).

    The saw cuts on the forward stroke: the contact moves from ``x0`` to ``x1`` at height
    ``height`` with constant ``speed``; a chip is cut every dt_c = d_saw / v (eq. 9). On the
    return stroke nothing is cut (impulse 0). ``time`` starts at the start of the stroke.
    The stroke's points are ``origin + s * axis + height * height_axis`` for s from ``x0`` to
    ``x1`` (``position`` holds s, m); the saw moves along ``axis`` (towards x1).

    Parameters
    ----------
    model : str
        The model's name.
    policy : Policy
        The posture policy used.
    height : float
        Height of the stroke, m along ``height_axis``.
    x0, x1 : float
        Start and end of the cutting stroke, m along ``axis``.
    speed : float
        Contact speed, m/s.
    period : float
        Duration of one forward and return stroke, s.
    chip_interval : float
        dt_c, s (eq. 9).
    time : ndarray, shape (K,)
        Sample times, s.
    position : ndarray, shape (K,)
        s along ``axis``, m; NaN on the return stroke.
    impulse : ndarray, shape (K,)
        F_imp per chip, N s (0 on the return stroke, NaN where unreachable).
    reachable : ndarray of bool, shape (K,)
        The policy found a posture.
    workpiece_mass : float or str
        M_c, kg or a material name.
    cycles : int, default 1
        Number of periods.
    origin : tuple of float
        Origin of the stroke's coordinates in the base frame, m.
    axis : tuple of float
        Unit direction of the stroke in the base frame.
    height_axis : tuple of float
        Unit direction of the height in the base frame.
    """

    model: str
    policy: Policy
    height: float
    x0: float
    x1: float
    speed: float
    period: float
    chip_interval: float
    time: np.ndarray
    position: np.ndarray
    impulse: np.ndarray  # NaN where the stroke point is unreachable
    reachable: np.ndarray
    workpiece_mass: float | str
    cycles: int = 1
    origin: tuple = (0.0, 0.0)
    axis: tuple = (1.0, 0.0)
    height_axis: tuple = (0.0, 1.0)

    @property
    def cutting(self) -> np.ndarray:
        """Which samples are on the cutting (forward) stroke.

        Returns
        -------
        ndarray of bool, shape (K,)
            True while cutting.
        """
        return ~np.isnan(self.position)

    def mean(self) -> float:
        """Mean impulse per chip over the reachable cutting samples.

        Returns
        -------
        float
            Mean F_imp, N s; NaN when none is reachable.
        """
        sel = self.cutting & self.reachable
        return float(np.mean(self.impulse[sel])) if sel.any() else math.nan

    def fully_reachable(self) -> bool:
        """Whether every cutting sample is reachable.

        Returns
        -------
        bool
            True when the policy reaches the whole stroke.
        """
        return bool(np.all(self.reachable[self.cutting]))

    def to_csv(self, path) -> None:
        """Write one row per sample: ``time_s``, the position along the line ``s_m`` (empty on the return stroke), ``impulse_Ns``.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file to write.
        """
        with open(path, "w") as fh:
            fh.write(f"# stroke profile of {self.model}, policy {self.policy.name}, height {self.height} m along {list(self.height_axis)}, "
                     f"s {self.x0}..{self.x1} m along {list(self.axis)} from {list(self.origin)}, "
                     f"speed {self.speed} m/s, period {self.period} s, chip interval {self.chip_interval} s, workpiece {material_label(self.workpiece_mass)}\n")
            fh.write("time_s,s_m,impulse_Ns\n")  # s_m: along the line, as in stroke's and trajectory's CSVs
            for t, x, v in zip(self.time, self.position, self.impulse):
                fh.write(f"{t:.6f},{'' if np.isnan(x) else f'{x:.6f}'},{'' if np.isnan(v) else repr(float(v))}\n")


def stroke_profile(
    model: Model,
    height: float,
    x0: float = 0.35,
    x1: float = 0.65,
    speed: float = 0.6,
    period: float | None = None,
    workpiece_mass: float | str = DEFAULT_WORKPIECE,
    policy: Policy | str | None = None,
    restitution: float = 0.0,
    cycles: int = 1,
    d_saw: float = D_SAW,
    solver: PostureSolver | None = None,
    origin=None,
    axis=None,
    height_axis=None,
) -> StrokeProfile:
    """Impulse per chip along a straight stroke, over ``cycles`` periods.

    Parameters
    ----------
    model : Model
        The loaded model.
    height : float
        Height of the stroke, m along ``height_axis``.
    x0, x1 : float
        Start and end of the cutting stroke, m along ``axis`` from ``origin``.
    speed : float, default 0.6
        Contact speed, m/s.
    period : float, optional
        Duration of one forward and return stroke, s (default twice the cutting time); at least
        the cutting time.
    workpiece_mass : float or str, default "soft"
        M_c, kg or a material name (eq. 13).
    policy : Policy or str, optional
        The posture policy (:mod:`impulsekit.posture`) that picks the posture at each contact
        point; default the model's first policy.
    restitution : float, default 0.0
        Coefficient of restitution e in [0, 1] (eq. 12).
    cycles : int, default 1
        Number of periods.
    d_saw : float, default 1e-3
        Distance between chips (tooth pitch), m; the chip interval is d_saw / speed (eq. 9).
    solver : PostureSolver, optional
        A prepared solver (overrides ``policy``), to reuse its warm starts across calls.
    origin : array_like, shape (task_dim,), optional
        m; default the base frame's origin.
    axis, height_axis : array_like, shape (task_dim,), optional
        Unit vectors (normalised here) of the stroke and its height. Defaults (see
        :func:`impulsekit.planes.stroke_axes`): height along -gravity, the stroke along +x made
        orthogonal to it; for the paper's planar arms (gravity -y) these are +x and +y.
        The saw moves along ``axis`` from x0 to x1; its direction n is that motion's.

    Returns
    -------
    StrokeProfile
        Times, positions and the impulse of every chip.

    Raises
    ------
    InputError
        A non-positive speed, x0 == x1, or a period shorter than the cutting time.

    Examples
    --------
    >>> import impulsekit as ik
    >>> from impulsekit.analysis import stroke_profile
    >>> p = stroke_profile(ik.load("human_arm"), height=-0.3, x0=0.35, x1=0.65, speed=0.6)
    >>> p.chip_interval  # d_saw / v = 1 mm / (0.6 m/s)
    0.001666...
    >>> int(p.cutting.sum())  # one chip per mm over 0.3 m
    301
    >>> bool((p.impulse[~p.cutting] == 0).all())  # nothing is cut on the return stroke
    True
    """
    if not (speed > 0 and math.isfinite(speed)):
        raise InputError(f"speed: expected a positive speed in m/s, got {speed}")
    length = abs(x1 - x0)
    if not length > 0:
        raise InputError(f"stroke: expected x0 != x1, got {x0}, {x1}")
    m = model.task_dim
    ax, hax = stroke_axes(model, None, axis, height_axis)
    o = np.zeros(m) if origin is None else np.asarray(origin, dtype=float).reshape(-1)
    if o.size != m or not np.all(np.isfinite(o)):
        raise InputError(f"origin: expected {m} finite coordinates in m, got {np.asarray(origin).tolist()}")
    t_cut = length / speed
    period = 2 * t_cut if period is None else float(period)
    if period < t_cut - 1e-12:
        raise InputError(f"period: expected at least the cutting time {t_cut:g} s (stroke {length:g} m at {speed:g} m/s), got {period:g} s")
    dt_c = d_saw / speed  # eq. (9)
    sign = 1.0 if x1 > x0 else -1.0
    n_chips = int(math.floor(t_cut / dt_c + 1e-9)) + 1
    t_chip = np.arange(n_chips) * dt_c
    x_chip = x0 + sign * speed * t_chip
    d = tuple(float(v) for v in sign * ax)
    solver = solver or posture_solver(model, policy_along(policy, d))
    targets = o[None, :] + x_chip[:, None] * ax[None, :] + float(height) * hax[None, :]
    ik, imp, _ = impulse_at_points(model, solver, targets, d, speed, workpiece_mass, restitution)
    # the return stroke: sampled at the same interval, no cutting
    n_ret = int(math.floor((period - t_cut) / dt_c + 1e-9))
    t_ret = t_cut + (np.arange(1, n_ret + 1)) * dt_c
    t_ret = t_ret[t_ret < period - 1e-12]
    times, pos, vals, reach = [], [], [], []
    for c in range(int(cycles)):
        times += [t_chip + c * period, t_ret + c * period]
        pos += [x_chip, np.full(len(t_ret), np.nan)]
        vals += [imp, np.zeros(len(t_ret))]
        reach += [ik.reachable, np.ones(len(t_ret), dtype=bool)]
    tup = lambda a: tuple(0.0 if abs(v) < 1e-15 else float(v) for v in a)  # noqa: E731
    return StrokeProfile(
        model.name, solver.policy, float(height), float(x0), float(x1), float(speed), period, dt_c,
        np.concatenate(times), np.concatenate(pos), np.concatenate(vals), np.concatenate(reach), workpiece_mass, int(cycles),
        tup(o), tup(ax), tup(hax),
    )
