"""Workspace impulse maps, impulse geometry and sawing-stroke profiles (paper section 4, 5.1).

Everything is evaluated in batch through the model's generated functions; postures come
from a named :class:`~impulsekit.posture.Policy`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impulsekit.core.errors import InputError
from impulsekit.model import DEFAULT_WORKPIECE, Model, workpiece_inverse_mass
from impulsekit.optimize.policy import posture_solver
from impulsekit.planes import Plane, intervals, parse_plane, stroke_axes, up_direction  # noqa: F401  (intervals: for the studies)
from impulsekit.posture import Policy, PostureSolver

D_SAW = 1e-3
"""Distance between two adjacent teeth of the saw, m (paper, after eq. 9)."""


def material_label(mass: float | str) -> str:
    """A human-readable label for a workpiece mass (legends, titles).

    Parameters
    ----------
    mass : float or str
        M_c in kg, a material name or ``inf``/``"wall"``.

    Returns
    -------
    str
        E.g. ``"soft material (M_c = 0.35 kg)"`` or ``"rigid wall"``.
    """
    inv = workpiece_inverse_mass(mass)
    if isinstance(mass, str) and mass.lower() in ("soft", "hard"):
        return f"{mass.lower()} material (M_c = {1 / inv:g} kg)"
    return "rigid wall" if inv == 0 else f"M_c = {1 / inv:g} kg"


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


def _along(policy, direction):
    """The bare ``impulse_optimal`` preset optimises along the direction being evaluated."""
    if policy == "impulse_optimal":
        return "impulse_optimal:" + "/".join(repr(float(v)) for v in direction)
    return policy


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


def _direction(model: Model, direction) -> tuple:
    """The saw direction as task_dim floats (default +x)."""
    m = model.task_dim
    d = np.eye(m)[0] if direction is None else np.asarray(direction, dtype=float).reshape(-1)
    if d.size != m:
        raise InputError(f"direction: expected {m} components for {model.name}, got {d.size}")
    return tuple(float(v) for v in d)


def _evaluate(model: Model, solver: PostureSolver, targets: np.ndarray, direction, speed, workpiece_mass, restitution):
    """Postures and F_imp at contact points (K, m): (IK result, impulse (K,), singular (K,))."""
    ik = solver.solve(targets)
    imp = np.full(len(targets), np.nan)
    sing = np.zeros(len(targets), dtype=bool)
    if ik.reachable.any():
        rep = model.impulse_report(ik.q[ik.reachable], direction, speed=speed, workpiece_mass=workpiece_mass, restitution=restitution,
                                   vector=False, joints=ik.joints[ik.reachable] if model.closed else None)
        imp[ik.reachable] = rep.impulse
        sing[ik.reachable] = rep.singular
    return ik, imp, sing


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
    d = _direction(model, direction)
    solver = solver or posture_solver(model, _along(policy, d))
    xs, ys = np.asarray(x, float), np.asarray(y, float)
    X, Y = np.meshgrid(xs, ys)
    targets = np.c_[X.ravel(), Y.ravel()] if pl is None else pl.points(X, Y).reshape(-1, 3)
    ik, imp, sing = _evaluate(model, solver, targets, d, speed, workpiece_mass, restitution)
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
    d = _direction(model, direction)
    solver = solver or posture_solver(model, _along(policy, d))
    xs, ys, zs = (np.asarray(a, float) for a in (x, y, z))
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    ik, imp, sing = _evaluate(model, solver, np.c_[X.ravel(), Y.ravel(), Z.ravel()], d, speed, workpiece_mass, restitution)
    shape = X.shape
    return ImpulseVolume(model.name, solver.policy, xs, ys, zs, imp.reshape(shape), ik.reachable.reshape(shape), ik.q.reshape(shape + (model.n,)),
                         d, float(speed), workpiece_mass, float(restitution), sing.reshape(shape))


# ----------------------------------------------------------------------------- geometry


@dataclass
class ImpulseGeometry:
    """Impulse geometry at one posture (paper section 4).

    ``directions`` are unit vectors n (K, m); for each:
    ``walker`` the radius of Walker's dynamic impulse ellipsoid along n, eq. (15);
    ``normalized`` F_imp(n) = (1+e) / (n^T G I*^-1 G^T n), eq. (17)/(18), the belted ellipse;
    ``normalized_workpiece`` the same with the chip's n^T M_c^-1 n added to the denominator.

    Parameters
    ----------
    q : ndarray, shape (n,)
        The posture, rad or m.
    contact_point : ndarray, shape (m,)
        The contact point in the base frame, m.
    directions : ndarray, shape (K, m)
        Unit directions n in the base frame.
    walker : ndarray, shape (K,)
        Walker's ellipsoid radius along each direction, eq. (15).
    normalized : ndarray, shape (K,)
        Normalised impulse per unit contact speed, eq. (17)/(18), kg (N s per m/s).
    normalized_workpiece : ndarray, shape (K,)
        The same with the workpiece's inverse mass added, kg.
    workpiece_mass : float or str
        M_c, kg or a material name.
    restitution : float
        Coefficient of restitution e.
    mobility : ndarray, shape (m, m), optional
        G I*^-1 G^T, the arm's inverse inertia seen at the contact, 1/kg.
    walker_matrix : ndarray, shape (m, m), optional
        G I*^-2 G^T, the matrix of Walker's ellipsoid, eq. (15).
    """

    q: np.ndarray
    contact_point: np.ndarray
    directions: np.ndarray
    walker: np.ndarray
    normalized: np.ndarray
    normalized_workpiece: np.ndarray
    workpiece_mass: float | str
    restitution: float
    mobility: np.ndarray | None = None  # G I*^-1 G^T, (m, m): the arm's inverse inertia at the contact, 1/kg
    walker_matrix: np.ndarray | None = None  # G I*^-2 G^T, (m, m), eq. (15)

    def radii(self, directions) -> dict[str, np.ndarray]:
        """The three radii along unit ``directions``.

        Parameters
        ----------
        directions : array_like, shape (K, m)
            Unit directions in the base frame.

        Returns
        -------
        dict of str to ndarray, shape (K,)
            ``"walker"``, ``"normalized"`` and ``"normalized_workpiece"`` radii.
        """
        d = np.asarray(directions, dtype=float)
        quad = np.einsum("ki,ij,kj->k", d, self.mobility, d)
        with np.errstate(divide="ignore"):
            walker = 1.0 / np.sqrt(np.einsum("ki,ij,kj->k", d, self.walker_matrix, d))
            normalized = (1 + self.restitution) / quad
        return {"walker": walker, "normalized": normalized,
                "normalized_workpiece": (1 + self.restitution) / (quad + workpiece_inverse_mass(self.workpiece_mass))}

    def radius_along(self, n) -> dict[str, float]:
        """The three radii along the sampled direction closest to ``n``.

        Parameters
        ----------
        n : array_like, shape (m,)
            A direction in the base frame.

        Returns
        -------
        dict of str to float
            ``"walker"``, ``"normalized"`` and ``"normalized_workpiece"`` radii.
        """
        n = np.asarray(n, float) / np.linalg.norm(n)
        k = int(np.argmax(self.directions @ n))
        return {"walker": float(self.walker[k]), "normalized": float(self.normalized[k]), "normalized_workpiece": float(self.normalized_workpiece[k])}

    def area(self, which: str = "normalized") -> float:
        """Planar: the area enclosed by the polar curve r(theta) (for comparing postures).

        Parameters
        ----------
        which : {"normalized", "normalized_workpiece", "walker"}
            The curve.

        Returns
        -------
        float
            The enclosed area, in the radius' unit squared.
        """
        r = getattr(self, which)
        th = np.arctan2(self.directions[:, 1], self.directions[:, 0])
        order = np.argsort(th)
        th, r = th[order], r[order]
        th = np.r_[th, th[0] + 2 * math.pi]
        r = np.r_[r, r[0]]
        return float(0.5 * np.sum(0.5 * (r[:-1] ** 2 + r[1:] ** 2) * np.diff(th)))


def sphere_directions(m: int, samples: int) -> np.ndarray:
    """Deterministic, near-uniform unit directions.

    Parameters
    ----------
    m : {2, 3}
        Dimension: a circle (equally spaced angles) or a sphere (Fibonacci points).
    samples : int
        Number of directions.

    Returns
    -------
    ndarray, shape (samples, m)
        Unit vectors.
    """
    if m == 2:
        th = np.linspace(-math.pi, math.pi, samples, endpoint=False)
        return np.c_[np.cos(th), np.sin(th)]
    # a Fibonacci sphere: near-uniform, deterministic
    i = np.arange(samples) + 0.5
    phi = np.arccos(1 - 2 * i / samples)
    th = math.pi * (1 + 5**0.5) * i
    return np.c_[np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)]


def impulse_geometry(model: Model, q, workpiece_mass: float | str = DEFAULT_WORKPIECE, restitution: float = 0.0, samples: int = 360,
                     check_limits: bool = True) -> ImpulseGeometry:
    """Walker's ellipsoid and the normalised impact geometry at posture ``q`` (eqs. 15, 17, 18).

    Parameters
    ----------
    model : Model
        The loaded model.
    q : array_like, shape (n,)
        The posture, rad or m.
    workpiece_mass : float or str, default DEFAULT_WORKPIECE ("soft")
        M_c, kg or a material name (eq. 13).
    restitution : float, default 0.0
        Coefficient of restitution e.
    samples : int, default 360
        Number of directions sampled on the circle or sphere.
    check_limits : bool, default True
        Refuse a posture outside the joint limits (:class:`JointLimitError`); False evaluates it anyway.

    Returns
    -------
    ImpulseGeometry
        The radii along each sampled direction.
    """
    q = np.asarray(q, float)
    G = model.contact_jacobian(q, check_limits=check_limits)
    inertia = model.inertia(q, check_limits=False)
    inv_mc = workpiece_inverse_mass(workpiece_mass)
    e = float(restitution)
    Minv_G = np.linalg.solve(inertia, G.T)  # I*^-1 G^T
    lam_inv = G @ Minv_G  # G I*^-1 G^T, the arm's inverse inertia seen at the contact
    A = Minv_G.T @ Minv_G  # G I*^-2 G^T, eq. (15)
    dirs = sphere_directions(model.task_dim, samples)
    quad = np.einsum("ki,ij,kj->k", dirs, lam_inv, dirs)
    with np.errstate(divide="ignore"):
        walker = 1.0 / np.sqrt(np.einsum("ki,ij,kj->k", dirs, A, dirs))
        normalized = (1 + e) / quad  # eq. (17)
    normalized_wp = (1 + e) / (quad + inv_mc)
    return ImpulseGeometry(q, model.contact_position(q, check_limits=False), dirs, walker, normalized, normalized_wp, workpiece_mass, e, lam_inv, A)


# ----------------------------------------------------------------------------- stroke profiles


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
        """Write one row per sample: time, position, reachable, impulse.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file to write.
        """
        with open(path, "w") as fh:
            fh.write(f"# stroke profile of {self.model}, policy {self.policy.name}, height {self.height} m along {list(self.height_axis)}, "
                     f"s {self.x0}..{self.x1} m along {list(self.axis)} from {list(self.origin)}, "
                     f"speed {self.speed} m/s, period {self.period} s, chip interval {self.chip_interval} s, workpiece {material_label(self.workpiece_mass)}\n")
            fh.write("time_s,x_m,impulse_Ns\n")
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
    solver = solver or posture_solver(model, _along(policy, d))
    targets = o[None, :] + x_chip[:, None] * ax[None, :] + float(height) * hax[None, :]
    ik, imp, _ = _evaluate(model, solver, targets, d, speed, workpiece_mass, restitution)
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
