"""Workspace impulse maps over a plane and 3-D grids of contact points (paper section 4,
figs. 5-7): F_imp at every reachable point under a posture policy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impulsekit.analysis.points import impulse_at_points, material_label, policy_along, saw_direction
from impulsekit.core.errors import InputError
from impulsekit.model import DEFAULT_WORKPIECE, Model
from impulsekit.optimize.policy import posture_solver
from impulsekit.planes import Plane, parse_plane, up_direction
from impulsekit.posture import Policy, PostureSolver


@dataclass
class ImpulseMap:
    """F_imp over a grid of contact points (paper Figs. 5, 6).

    ``impulse[i, j]`` is at ``(x[j], y[i])``; NaN where ``reachable`` is False.
    ``postures[i, j]`` is the posture the policy chose there. For a spatial arm the grid lies
    in ``plane`` and ``x``, ``y`` are its in-plane coordinates u, v (m from the plane's point,
    see :mod:`impulsekit.planes`); "upper" and "lower" are then v > 0 and v < 0.

    Parameters
    ----------
    model : str
        The model's name.
    policy : Policy
        The posture policy used.
    x, y : ndarray, shape (nx,), (ny,)
        Grid coordinates, m: task-space x, y of a planar model, in-plane u, v of ``plane`` for a
        spatial one.
    impulse : ndarray, shape (ny, nx)
        F_imp, eq. (19), N s; NaN where not reachable.
    reachable : ndarray of bool, shape (ny, nx)
        The policy found a posture there.
    postures : ndarray, shape (ny, nx, n)
        The posture at each point, rad or m.
    direction : tuple of float
        The saw direction n in the base frame (unit).
    speed : float
        Contact speed |v_I|, m/s.
    workpiece_mass : float or str
        M_c, kg or a material name.
    restitution : float
        Coefficient of restitution e.
    singular : ndarray of bool, shape (ny, nx), optional
        The arm cannot move along n there.
    plane : Plane, optional
        Spatial models: the plane of the grid (:mod:`impulsekit.planes`).
    """

    model: str
    policy: Policy
    x: np.ndarray
    y: np.ndarray
    impulse: np.ndarray
    reachable: np.ndarray
    postures: np.ndarray
    direction: tuple
    speed: float
    workpiece_mass: float | str
    restitution: float
    singular: np.ndarray = field(default=None)  # type: ignore[assignment]
    plane: Plane | None = None

    @property
    def points(self) -> np.ndarray:
        """The contact points of the grid, (ny, nx, task_dim), m, base frame."""
        X, Y = np.meshgrid(self.x, self.y)
        return self.plane.points(X, Y) if self.plane is not None else np.stack([X, Y], axis=-1)

    def axis_labels(self) -> tuple[str, str]:
        """Axis labels of the grid for figures.

        Returns
        -------
        tuple of str
            ``("x [m]", "y [m]")``, or the plane's u, v axes for a spatial arm.
        """
        if self.plane is None:
            return "x [m]", "y [m]"
        f = lambda a: ", ".join(f"{v:.3g}" for v in a)  # noqa: E731
        return f"u [m], along [{f(self.plane.u)}]", f"v [m], along [{f(self.plane.v)}]"

    def mean(self, where: np.ndarray | None = None) -> float:
        """Mean F_imp over the reachable points (inside ``where``).

        Parameters
        ----------
        where : ndarray of bool, shape (ny, nx), optional
            A mask (see :meth:`region`); default the whole grid.

        Returns
        -------
        float
            Mean impulse, N s; NaN when no point is reachable.
        """
        sel = self.reachable if where is None else (self.reachable & where)
        return float(np.mean(self.impulse[sel])) if sel.any() else math.nan

    def region(self, name: str) -> np.ndarray:
        """Boolean grid mask: "upper" (y > 0), "lower" (y < 0) or "all".

        Parameters
        ----------
        name : {"upper", "lower", "all"}
            The region.

        Returns
        -------
        ndarray of bool, shape (ny, nx)
            True inside the region.
        """
        Y = np.broadcast_to(self.y[:, None], self.impulse.shape)
        if name == "upper":
            return Y > 0
        if name == "lower":
            return Y < 0
        if name == "all":
            return np.ones_like(Y, dtype=bool)
        raise InputError(f"region: expected upper, lower or all, got {name!r}")

    def argmax(self, where: np.ndarray | None = None) -> tuple[float, float, float]:
        """The largest reachable value (inside ``where``).

        Parameters
        ----------
        where : ndarray of bool, shape (ny, nx), optional
            A mask (see :meth:`region`); default the whole grid.

        Returns
        -------
        tuple of float
            (x, y, impulse): grid coordinates in m and F_imp in N s.
        """
        sel = self.reachable if where is None else (self.reachable & where)
        if not sel.any():
            raise InputError("impulse map: no reachable point in the region")
        vals = np.where(sel, self.impulse, -np.inf)
        i, j = np.unravel_index(np.argmax(vals), vals.shape)
        return float(self.x[j]), float(self.y[i]), float(self.impulse[i, j])

    def rows_fully_reachable(self) -> np.ndarray:
        """Which grid rows (constant y) are reachable over the whole x range.

        Returns
        -------
        ndarray of bool, shape (ny,)
            True for fully reachable rows.
        """
        return np.all(self.reachable, axis=1)

    def best_stroke(self) -> tuple[float, float]:
        """The best horizontal stroke reachable over the whole x range.

        Returns
        -------
        tuple of float
            (y in m, mean impulse in N s) of the row with the largest mean.
        """
        full = self.rows_fully_reachable()
        if not full.any():
            raise InputError("impulse map: no stroke height is reachable over the whole x range")
        means = np.where(full, np.mean(np.where(self.reachable, self.impulse, 0.0), axis=1), -np.inf)
        i = int(np.argmax(means))
        return float(self.y[i]), float(means[i])

    def to_csv(self, path) -> None:
        """Write one row per grid point: x, y, reachable, impulse, joints.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file to write.
        """
        n = self.postures.shape[-1]
        pts = self.points
        with open(path, "w") as fh:
            fh.write(f"# impulse map of {self.model}, policy {self.policy.name}, workpiece {material_label(self.workpiece_mass)}, "
                     f"speed {self.speed} m/s, direction {list(self.direction)}, restitution {self.restitution}"
                     + ("" if self.plane is None else f", {self.plane.describe()}") + "\n")
            coords = "x_m,y_m" if self.plane is None else "u_m,v_m,x_m,y_m,z_m"
            fh.write(coords + ",reachable,impulse_Ns," + ",".join(f"q{k}" for k in range(n)) + "\n")
            for i, yv in enumerate(self.y):
                for j, xv in enumerate(self.x):
                    q = self.postures[i, j]
                    imp = self.impulse[i, j]
                    c = [xv, yv] if self.plane is None else [xv, yv, *pts[i, j]]
                    fh.write(",".join(f"{0.0 if abs(v) < 1e-12 else v:.6g}" for v in c) + f",{int(self.reachable[i, j])},{'' if np.isnan(imp) else repr(float(imp))},"
                             + ",".join("" if np.isnan(v) else repr(float(v)) for v in q) + "\n")


def _decimals(v: float) -> int:
    """Decimal places of ``v`` as written (``0.01`` -> 2, ``-0.4`` -> 1), at most 12."""
    text = repr(float(v))
    if "e" in text or "E" in text:
        return 12
    return min(12, len(text.partition(".")[2].rstrip("0")))


def grid(lo: float, hi: float, step: float) -> np.ndarray:
    """Evenly spaced grid coordinates from ``lo`` to ``hi`` inclusive, rounded to the decimals of
    ``lo``, ``hi`` and ``step`` (``-0.31``, not ``-0.31000000000000005``).

    Parameters
    ----------
    lo, hi : float
        The ends, m; ``lo < hi``.
    step : float
        The spacing, m (rounded so that both ends are on the grid).

    Returns
    -------
    ndarray, shape (k,)
        The coordinates.

    Raises
    ------
    InputError
        ``lo >= hi``, a non-finite end or a non-positive step.
    """
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) or not (step > 0):
        raise InputError(f"grid: expected lo < hi and a positive step, got {lo}, {hi}, {step}")
    n = int(round((hi - lo) / step)) + 1
    return np.round(np.linspace(lo, hi, n), max(_decimals(lo), _decimals(hi), _decimals(step)))


def _plane(model: Model, plane) -> Plane | None:
    if model.task_dim == 2:
        if plane is not None:
            raise InputError(f"plane: {model.name} is planar; its maps are in its own x-y plane (give no plane)")
        return None
    if plane is None:
        raise InputError(f"{model.name}: a spatial arm's map needs a plane (plane='xy', 'xz', 'yz', 'NX,NY,NZ:PX,PY,PZ' or a "
                         "impulsekit.planes.Plane) or a 3-D grid (impulse_volume)")
    return plane if isinstance(plane, Plane) else parse_plane(plane, up_direction(model), "plane")


def impulse_map(
    model: Model,
    x: np.ndarray,
    y: np.ndarray,
    policy: Policy | str | None = None,
    direction=None,
    speed: float = 0.6,
    workpiece_mass: float | str = DEFAULT_WORKPIECE,
    restitution: float = 0.0,
    solver: PostureSolver | None = None,
    plane: Plane | str | None = None,
) -> ImpulseMap:
    """F_imp at every grid point; postures from ``policy``.

    Parameters
    ----------
    model : Model
        The loaded model.
    x, y : array_like, shape (nx,), (ny,)
        Grid coordinates, m: the task-space x, y of a planar model, or the in-plane coordinates
        u, v of ``plane`` for a spatial one.
    policy : Policy or str, optional
        The posture policy (:mod:`impulsekit.posture`) that picks the posture at each contact
        point; default the model's first policy.
    direction : array_like, shape (task_dim,), optional
        Saw direction n in the base frame (default +x), normalised by the model.
    speed : float, default 0.6
        Contact speed |v_I|, m/s.
    workpiece_mass : float or str, default "soft"
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"`` (eq. 13).
    restitution : float, default 0.0
        Coefficient of restitution e in [0, 1] (eq. 12).
    solver : PostureSolver, optional
        A prepared solver (overrides ``policy``), to reuse its warm starts across calls.
    plane : str or Plane, optional
        Spatial models only (required there): ``"xy"``, ``"xz"``, ``"yz"``,
        ``"NX,NY,NZ:PX,PY,PZ"`` or a :class:`~impulsekit.planes.Plane`; the in-plane axes are
        documented in :mod:`impulsekit.planes`.

    Returns
    -------
    ImpulseMap
        Impulse, reachability and postures over the grid.

    Examples
    --------
    >>> import numpy as np
    >>> import impulsekit as ik
    >>> from impulsekit.analysis import impulse_map
    >>> m = ik.load("human_arm")
    >>> mp = impulse_map(m, x=np.linspace(0.35, 0.65, 4), y=np.linspace(-0.3, 0.3, 3))
    >>> mp.impulse.shape, mp.postures.shape
    ((3, 4), (3, 4, 3))
    >>> bool(np.all(np.isnan(mp.impulse) == ~mp.reachable))
    True
    """
    pl = _plane(model, plane)
    d = saw_direction(model, direction)
    solver = solver or posture_solver(model, policy_along(policy, d))
    xs, ys = np.asarray(x, float), np.asarray(y, float)
    X, Y = np.meshgrid(xs, ys)
    targets = np.c_[X.ravel(), Y.ravel()] if pl is None else pl.points(X, Y).reshape(-1, 3)
    ik, imp, sing = impulse_at_points(model, solver, targets, d, speed, workpiece_mass, restitution)
    shape = X.shape
    return ImpulseMap(
        model.name, solver.policy, xs, ys, imp.reshape(shape), ik.reachable.reshape(shape),
        ik.q.reshape(shape + (model.n,)), d, float(speed), workpiece_mass, float(restitution), sing.reshape(shape), pl,
    )


@dataclass
class ImpulseVolume:
    """F_imp over a 3-D grid of contact points of a spatial arm.

    ``impulse[k, i, j]`` is at ``(x[j], y[i], z[k])`` (m, the model's base frame); NaN where
    ``reachable`` is False; ``postures[k, i, j]`` the policy's posture there. :meth:`slice`
    gives one z level as an :class:`ImpulseMap` over the plane z = z[k].

    Parameters
    ----------
    model : str
        The model's name.
    policy : Policy
        The posture policy used.
    x, y, z : ndarray, shape (nx,), (ny,), (nz,)
        Grid coordinates in the base frame, m.
    impulse : ndarray, shape (nz, ny, nx)
        F_imp, eq. (19), N s; NaN where not reachable.
    reachable : ndarray of bool, shape (nz, ny, nx)
        The policy found a posture there.
    postures : ndarray, shape (nz, ny, nx, n)
        The posture at each point, rad or m.
    direction : tuple of float
        The saw direction n in the base frame (unit).
    speed : float
        Contact speed |v_I|, m/s.
    workpiece_mass : float or str
        M_c, kg or a material name.
    restitution : float
        Coefficient of restitution e.
    singular : ndarray of bool, shape (nz, ny, nx)
        The arm cannot move along n there.
    """

    model: str
    policy: Policy
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    impulse: np.ndarray
    reachable: np.ndarray
    postures: np.ndarray
    direction: tuple
    speed: float
    workpiece_mass: float | str
    restitution: float
    singular: np.ndarray

    def mean(self) -> float:
        """Mean F_imp over the reachable points.

        Returns
        -------
        float
            Mean impulse, N s; NaN when no point is reachable.
        """
        return float(np.mean(self.impulse[self.reachable])) if self.reachable.any() else math.nan

    def argmax(self) -> tuple[float, float, float, float]:
        """The largest reachable value.

        Returns
        -------
        tuple of float
            (x, y, z, impulse): base-frame coordinates in m and F_imp in N s.
        """
        if not self.reachable.any():
            raise InputError("impulse volume: no reachable point")
        k, i, j = np.unravel_index(np.argmax(np.where(self.reachable, self.impulse, -np.inf)), self.impulse.shape)
        return float(self.x[j]), float(self.y[i]), float(self.z[k]), float(self.impulse[k, i, j])

    def slice(self, k: int) -> ImpulseMap:
        """One z level of the volume as a map over the plane z = z[k].

        Parameters
        ----------
        k : int
            Index into ``z``.

        Returns
        -------
        ImpulseMap
            The level's impulse map (its plane is z = z[k]).
        """
        pl = Plane(f"z = {self.z[k]:.6g} m", np.array([0.0, 0.0, float(self.z[k])]), np.eye(3)[0], np.eye(3)[1])
        return ImpulseMap(self.model, self.policy, self.x, self.y, self.impulse[k], self.reachable[k], self.postures[k], self.direction,
                          self.speed, self.workpiece_mass, self.restitution, self.singular[k], pl)

    def to_csv(self, path) -> None:
        """Write one row per grid point: x, y, z, reachable, impulse, joints.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file to write.
        """
        n = self.postures.shape[-1]
        with open(path, "w") as fh:
            fh.write(f"# impulse over a 3-D grid of {self.model}, policy {self.policy.name}, workpiece {material_label(self.workpiece_mass)}, "
                     f"speed {self.speed} m/s, direction {list(self.direction)}, restitution {self.restitution}\n")
            fh.write("x_m,y_m,z_m,reachable,impulse_Ns," + ",".join(f"q{k}" for k in range(n)) + "\n")
            for idx in np.ndindex(self.impulse.shape):
                k, i, j = idx
                imp = self.impulse[idx]
                fh.write(f"{self.x[j]:.6g},{self.y[i]:.6g},{self.z[k]:.6g},{int(self.reachable[idx])},{'' if np.isnan(imp) else repr(float(imp))},"
                         + ",".join("" if np.isnan(v) else repr(float(v)) for v in self.postures[idx]) + "\n")


def impulse_volume(
    model: Model,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    policy: Policy | str | None = None,
    direction=None,
    speed: float = 0.6,
    workpiece_mass: float | str = DEFAULT_WORKPIECE,
    restitution: float = 0.0,
    solver: PostureSolver | None = None,
) -> ImpulseVolume:
    """F_imp at every point of a 3-D grid (spatial models).

    Parameters
    ----------
    model : Model
        A spatial model.
    x, y, z : array_like, shape (nx,), (ny,), (nz,)
        Grid coordinates in the base frame, m.
    policy : Policy or str, optional
        The posture policy (:mod:`impulsekit.posture`) that picks the posture at each contact
        point; default the model's first policy.
    direction : array_like, shape (3,), optional
        Saw direction n in the base frame (default +x).
    speed : float, default 0.6
        Contact speed |v_I|, m/s.
    workpiece_mass : float or str, default "soft"
        M_c, kg, or a material name (eq. 13).
    restitution : float, default 0.0
        Coefficient of restitution e in [0, 1] (eq. 12).
    solver : PostureSolver, optional
        A prepared solver (overrides ``policy``), to reuse its warm starts across calls.

    Returns
    -------
    ImpulseVolume
        Impulse, reachability and postures over the grid.
    """
    if model.task_dim != 3:
        raise InputError(f"{model.name}: a 3-D grid is for spatial models; a planar model's map is 2-D (impulse_map)")
    d = saw_direction(model, direction)
    solver = solver or posture_solver(model, policy_along(policy, d))
    xs, ys, zs = (np.asarray(a, float) for a in (x, y, z))
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    ik, imp, sing = impulse_at_points(model, solver, np.c_[X.ravel(), Y.ravel(), Z.ravel()], d, speed, workpiece_mass, restitution)
    shape = X.shape
    return ImpulseVolume(model.name, solver.policy, xs, ys, zs, imp.reshape(shape), ik.reachable.reshape(shape), ik.q.reshape(shape + (model.n,)),
                         d, float(speed), workpiece_mass, float(restitution), sing.reshape(shape))
