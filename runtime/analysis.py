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
from impulsekit.optimize import policy as _impulse_optimal  # noqa: F401  (registers the impulse_optimal policy)
from impulsekit.planes import Plane, intervals, parse_plane, stroke_axes, up_direction  # noqa: F401  (intervals: for the studies)
from impulsekit.posture import Policy, PostureSolver

D_SAW = 1e-3
"""Distance between two adjacent teeth of the saw, m (paper, after eq. 9)."""


def material_label(mass: float | str) -> str:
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
        """The contact points of the grid, (ny, nx, task_dim), m."""
        X, Y = np.meshgrid(self.x, self.y)
        return self.plane.points(X, Y) if self.plane is not None else np.stack([X, Y], axis=-1)

    def axis_labels(self) -> tuple[str, str]:
        if self.plane is None:
            return "x [m]", "y [m]"
        f = lambda a: ", ".join(f"{v:.3g}" for v in a)  # noqa: E731
        return f"u [m], along [{f(self.plane.u)}]", f"v [m], along [{f(self.plane.v)}]"

    def mean(self, where: np.ndarray | None = None) -> float:
        sel = self.reachable if where is None else (self.reachable & where)
        return float(np.mean(self.impulse[sel])) if sel.any() else math.nan

    def region(self, name: str) -> np.ndarray:
        """Boolean grid mask: "upper" (y > 0), "lower" (y < 0) or "all"."""
        Y = np.broadcast_to(self.y[:, None], self.impulse.shape)
        if name == "upper":
            return Y > 0
        if name == "lower":
            return Y < 0
        if name == "all":
            return np.ones_like(Y, dtype=bool)
        raise InputError(f"region: expected upper, lower or all, got {name!r}")

    def argmax(self, where: np.ndarray | None = None) -> tuple[float, float, float]:
        """(x, y, impulse) of the largest reachable value (inside ``where``)."""
        sel = self.reachable if where is None else (self.reachable & where)
        if not sel.any():
            raise InputError("impulse map: no reachable point in the region")
        vals = np.where(sel, self.impulse, -np.inf)
        i, j = np.unravel_index(np.argmax(vals), vals.shape)
        return float(self.x[j]), float(self.y[i]), float(self.impulse[i, j])

    def rows_fully_reachable(self) -> np.ndarray:
        return np.all(self.reachable, axis=1)

    def best_stroke(self) -> tuple[float, float]:
        """(y, mean impulse) of the best horizontal stroke reachable over the whole x range."""
        full = self.rows_fully_reachable()
        if not full.any():
            raise InputError("impulse map: no stroke height is reachable over the whole x range")
        means = np.where(full, np.mean(np.where(self.reachable, self.impulse, 0.0), axis=1), -np.inf)
        i = int(np.argmax(means))
        return float(self.y[i]), float(means[i])

    def to_csv(self, path) -> None:
        """One row per grid point: x, y, reachable, impulse, joints."""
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
    """Grid coordinates lo, lo + step, ..., hi, m, rounded to the decimals of lo, hi and step
    (``-0.31``, not ``-0.31000000000000005``)."""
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
    x, y : (nx,), (ny,) grid coordinates, m: the task-space x, y of a planar model, or the
        in-plane coordinates u, v of ``plane`` for a spatial one.
    direction : (task_dim,) saw direction n (default +x), normalised by the model.
    plane : spatial models only (required there): ``"xy"``, ``"xz"``, ``"yz"``,
        ``"NX,NY,NZ:PX,PY,PZ"`` or a :class:`~impulsekit.planes.Plane`; the in-plane axes are
        documented in :mod:`impulsekit.planes`.
    """
    pl = _plane(model, plane)
    d = _direction(model, direction)
    solver = solver or PostureSolver(model, _along(policy, d))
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
        return float(np.mean(self.impulse[self.reachable])) if self.reachable.any() else math.nan

    def argmax(self) -> tuple[float, float, float, float]:
        """(x, y, z, impulse) of the largest reachable value."""
        if not self.reachable.any():
            raise InputError("impulse volume: no reachable point")
        k, i, j = np.unravel_index(np.argmax(np.where(self.reachable, self.impulse, -np.inf)), self.impulse.shape)
        return float(self.x[j]), float(self.y[i]), float(self.z[k]), float(self.impulse[k, i, j])

    def slice(self, k: int) -> ImpulseMap:
        pl = Plane(f"z = {self.z[k]:.6g} m", np.array([0.0, 0.0, float(self.z[k])]), np.eye(3)[0], np.eye(3)[1])
        return ImpulseMap(self.model, self.policy, self.x, self.y, self.impulse[k], self.reachable[k], self.postures[k], self.direction,
                          self.speed, self.workpiece_mass, self.restitution, self.singular[k], pl)

    def to_csv(self, path) -> None:
        """One row per grid point: x, y, z, reachable, impulse, joints."""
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
    """F_imp at every point of the 3-D grid ``x`` (nx,), ``y`` (ny,), ``z`` (nz,), m (spatial models)."""
    if model.task_dim != 3:
        raise InputError(f"{model.name}: a 3-D grid is for spatial models; a planar model's map is 2-D (impulse_map)")
    d = _direction(model, direction)
    solver = solver or PostureSolver(model, _along(policy, d))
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
        """The three radii along unit ``directions`` (K, m): walker, normalized, normalized_workpiece."""
        d = np.asarray(directions, dtype=float)
        quad = np.einsum("ki,ij,kj->k", d, self.mobility, d)
        with np.errstate(divide="ignore"):
            walker = 1.0 / np.sqrt(np.einsum("ki,ij,kj->k", d, self.walker_matrix, d))
            normalized = (1 + self.restitution) / quad
        return {"walker": walker, "normalized": normalized,
                "normalized_workpiece": (1 + self.restitution) / (quad + workpiece_inverse_mass(self.workpiece_mass))}

    def radius_along(self, n) -> dict[str, float]:
        n = np.asarray(n, float) / np.linalg.norm(n)
        k = int(np.argmax(self.directions @ n))
        return {"walker": float(self.walker[k]), "normalized": float(self.normalized[k]), "normalized_workpiece": float(self.normalized_workpiece[k])}

    def area(self, which: str = "normalized") -> float:
        """Planar: the area enclosed by the polar curve r(theta) (for comparing postures)."""
        r = getattr(self, which)
        th = np.arctan2(self.directions[:, 1], self.directions[:, 0])
        order = np.argsort(th)
        th, r = th[order], r[order]
        th = np.r_[th, th[0] + 2 * math.pi]
        r = np.r_[r, r[0]]
        return float(0.5 * np.sum(0.5 * (r[:-1] ** 2 + r[1:] ** 2) * np.diff(th)))


def sphere_directions(m: int, samples: int) -> np.ndarray:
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
    """Walker's ellipsoid and the normalised impact geometry at posture ``q`` (within the joint limits unless ``check_limits=False``)."""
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
        return ~np.isnan(self.position)

    def mean(self) -> float:
        sel = self.cutting & self.reachable
        return float(np.mean(self.impulse[sel])) if sel.any() else math.nan

    def fully_reachable(self) -> bool:
        return bool(np.all(self.reachable[self.cutting]))

    def to_csv(self, path) -> None:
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
    height : float
        Height of the stroke, m along ``height_axis``.
    x0, x1 : float
        Start and end of the cutting stroke, m along ``axis`` from ``origin``.
    origin : (task_dim,), m
        Default the base frame's origin.
    axis, height_axis : (task_dim,)
        Unit vectors (normalised here) of the stroke and its height. Defaults (see
        :func:`impulsekit.planes.stroke_axes`): height along -gravity, the stroke along +x made
        orthogonal to it; for the paper's planar arms (gravity -y) these are +x and +y.
        The saw moves along ``axis`` from x0 to x1; its direction n is that motion's.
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
    solver = solver or PostureSolver(model, _along(policy, d))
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
