"""The model's side of an experiment: its impulse per window as a function of the effective mass.

Notes
-----
How the model's per-chip impulse becomes a per-window impulse. The stroke profile gives
F_imp(x_j) (eq. 19) for the chip cut at x_j, one chip every dt_c = d_saw / v (eq. 9), chip j
starting at t_j = j dt_c after the start of the stroke. The chip is sawn off while the saw
travels one tooth pitch, so its impulse is taken as delivered uniformly over [t_j, t_j + dt_c)
(the mean force F_c = F_imp / dt_c of eq. 8); the last chip of a stroke whose length is not a
whole number of pitches is cut short at the end of the stroke. A window [a, b) then collects

    model_k = sum_j F_imp(x_j) |[t_j, t_j + dt_c) n [a, b)| / dt_c,

that is W / dt_c chips for a window wholly inside the stroke. At the paper's testbed speed,
0.1 m/s with a 1 mm pitch, dt_c = 10 ms: the paper's 10 ms window holds exactly one chip, and
the windows here are laid from the start of the stroke so that window and chip boundaries
coincide. On the return stroke nothing is cut (model 0).
"""

from __future__ import annotations

import math

import numpy as np

from impulsekit.analysis import D_SAW, stroke_profile
from impulsekit.core.errors import InputError, UnreachableError
from impulsekit.experiment.stroke import Stroke
from impulsekit.model import Model, workpiece_inverse_mass
from impulsekit.optimize.policy import posture_solver
from impulsekit.posture import Policy, PostureSolver


class StrokeModel:
    """The model's windowed impulse for a stroke, as a function of the effective mass M_c.

    The chips' times, positions and reachability come from :func:`stroke_profile`; their
    postures are solved once (the same :class:`PostureSolver` the profile uses, so the same
    postures), and F_imp(x_j; M_c) is then the generated eq.-(19) function at those postures.
    ``A`` maps chip impulses to window impulses (module docstring).

    Parameters
    ----------
    model : Model
        The loaded (planar) model.
    stroke : Stroke
        The stroke.
    edges : ndarray, shape (K+1,)
        Window edges, s.
    start : float
        The time the first analysed cut begins, s.
    cycles : int
        The strokes analysed.
    policy : Policy or str, optional
        The posture policy (default the solver's default).
    d_saw : float, default D_SAW
        Tooth pitch, m.
    solver : PostureSolver, optional
        A prepared posture solver (overrides ``policy``).

    Raises
    ------
    InputError
        If ``d_saw`` is not a positive finite pitch.
    UnreachableError
        If part of the stroke is not reachable under the policy.
    """

    def __init__(self, model: Model, stroke: Stroke, edges: np.ndarray, start: float, cycles: int,
                 policy: Policy | str | None = None, d_saw: float = D_SAW, solver: PostureSolver | None = None):
        if not (d_saw > 0 and math.isfinite(d_saw)):
            raise InputError(f"d_saw: expected a positive tooth pitch in m, got {d_saw}")
        self.model, self.stroke = model, stroke
        self.solver = solver or posture_solver(model, policy)
        self.policy = self.solver.policy
        self.chip_interval = d_saw / stroke.speed  # eq. (9)
        prof = stroke_profile(model, stroke.height, stroke.x0, stroke.x1, speed=stroke.speed, period=stroke.period,
                              workpiece_mass="soft", solver=self.solver, d_saw=d_saw)
        cut = prof.cutting
        tj, xj = prof.time[cut], prof.position[cut]
        width = np.minimum(self.chip_interval, stroke.cut_duration - tj)
        keep = width > 1e-9 * self.chip_interval  # the stroke's end point starts no chip
        if not np.all(prof.reachable[cut]):
            bad = xj[~prof.reachable[cut]]
            raise UnreachableError(f"stroke {stroke.describe()}: x = {bad.min():g}..{bad.max():g} m is not reachable by {model.name} "
                                   f"under policy {self.policy.name}")
        self.chip_time, self.chip_x, self.chip_width = tj[keep], xj[keep], width[keep]
        ik = self.solver.solve(np.c_[self.chip_x, np.full(self.chip_x.size, stroke.height)])
        self.q = ik.q
        self.direction = (stroke.sign, 0.0) if model.task_dim == 2 else (stroke.sign, 0.0, 0.0)
        a, b = edges[:-1], edges[1:]
        A = np.zeros((a.size, self.chip_time.size))
        for c in range(cycles):
            s = start + c * stroke.period + self.chip_time
            e = s + self.chip_width
            A += np.clip(np.minimum(e[None, :], b[:, None]) - np.maximum(s[None, :], a[:, None]), 0.0, None)
        self.cut_fraction = A.sum(axis=1) / (b - a)  # the part of each window the saw is cutting
        self.A = A / self.chip_interval
        self._cache: dict[float, np.ndarray] = {}

    def chip_impulses(self, mass: float | str) -> np.ndarray:
        """F_imp of every chip (eq. 19), N s, for a workpiece effective mass in kg.

        Parameters
        ----------
        mass : float or str
            M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.

        Returns
        -------
        ndarray, shape (J,)
            Per chip, N s (cached per mass).
        """
        key = 1.0 / workpiece_inverse_mass(mass) if workpiece_inverse_mass(mass) > 0 else math.inf
        if key not in self._cache:
            self._cache[key] = np.asarray(self.model.impulse(self.q, self.direction, speed=self.stroke.speed, workpiece_mass=key), float)
        return self._cache[key]

    def windows(self, mass: float | str) -> np.ndarray:
        """The model's impulse in every window, N s.

        Parameters
        ----------
        mass : float or str
            M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.

        Returns
        -------
        ndarray, shape (K,)
            Per window, N s.
        """
        return self.A @ self.chip_impulses(mass)

    def windows_log(self, theta: float) -> np.ndarray:
        """The model's impulse in every window at M_c = exp(theta), N s.

        Parameters
        ----------
        theta : float
            ln M_c.

        Returns
        -------
        ndarray, shape (K,)
            Per window, N s.
        """
        return self.windows(math.exp(theta))

    def jacobian_log(self, theta: float, h: float = 1e-5) -> np.ndarray:
        """d windows / d ln M_c by central differences, N s.

        Parameters
        ----------
        theta : float
            ln M_c.
        h : float, default 1e-5
            The difference step in ln M_c.

        Returns
        -------
        ndarray, shape (K,)
            Per window, N s.
        """
        return (self.windows_log(theta + h) - self.windows_log(theta - h)) / (2 * h)

    def arm_effective_mass(self) -> np.ndarray:
        """The arm's effective mass along the stroke at each chip, kg.

        Returns
        -------
        ndarray, shape (J,)
            Per chip, kg.
        """
        return np.asarray(self.model.effective_mass(self.q, self.direction), float)
