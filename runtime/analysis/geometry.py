"""Impulse geometry at one posture (eqs. 15-18): the effective mass and the impulse along every
direction, the ellipse or ellipsoid of the contact inertia, and its axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impulsekit.core.errors import InputError
from impulsekit.model import DEFAULT_WORKPIECE, Model, workpiece_inverse_mass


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
        """The three radii along ``n``, in closed form (not the nearest sampled direction).

        Parameters
        ----------
        n : array_like, shape (m,)
            A direction in the base frame (normalised here).

        Returns
        -------
        dict of str to float
            ``"walker"`` (eq. 15), ``"normalized"`` (eq. 17) and ``"normalized_workpiece"``
            (eq. 18 with 1 / M_c) radii along ``n``: ``(1+e) / (n^T G I*^-1 G^T n)`` and so on.
        """
        n = np.asarray(n, float).reshape(-1)
        n = n / np.linalg.norm(n)
        return {k: float(v[0]) for k, v in self.radii(n[None, :]).items()}

    def axes(self, which: str = "normalized") -> tuple[np.ndarray, np.ndarray]:
        """The principal axes of a surface and its radii along them, in closed form (eqs. 15-18).

        The normalised surfaces' axes are the eigenvectors of G I*^-1 G^T (radius
        ``(1+e) / lambda``, with ``1 / M_c`` added to ``lambda`` for the workpiece's), Walker's
        those of G I*^-2 G^T (radius ``1 / sqrt(lambda)``).

        Parameters
        ----------
        which : {"normalized", "normalized_workpiece", "walker"}
            The surface.

        Returns
        -------
        directions : ndarray, shape (m, m)
            Unit axes, one a row, from the largest radius to the smallest.
        radii : ndarray, shape (m,)
            The radius along each (inf along a direction the arm cannot move in).

        Raises
        ------
        InputError
            ``which`` is none of the three.
        """
        if which not in ("normalized", "normalized_workpiece", "walker"):
            raise InputError(f"which: expected 'normalized', 'normalized_workpiece' or 'walker', got {which!r}")
        lam, vec = np.linalg.eigh(self.walker_matrix if which == "walker" else self.mobility)
        lam = np.maximum(lam, 0.0)  # round-off below zero on a singular direction
        with np.errstate(divide="ignore"):
            if which == "walker":
                radii = 1.0 / np.sqrt(lam)
            else:
                radii = (1 + self.restitution) / (lam + (workpiece_inverse_mass(self.workpiece_mass) if which == "normalized_workpiece" else 0.0))
        order = np.argsort(-radii, kind="stable")
        return vec[:, order].T, radii[order]

    def area(self, which: str = "normalized") -> float:
        """Planar: the area enclosed by the polar curve r(theta), in closed form (for comparing postures).

        With ``a``, ``b`` the eigenvalues of the 2 x 2 matrix behind the curve, the normalised
        curves r = (1+e) / (n^T Lambda n + c) enclose ``pi (1+e)^2 (a' + b') / (2 (a' b')^(3/2))``
        with ``a' = a + c``, ``b' = b + c`` (c = 1 / M_c for the workpiece's, else 0), and
        Walker's ellipse r = 1 / sqrt(n^T A n) encloses ``pi / sqrt(det A)``.

        Parameters
        ----------
        which : {"normalized", "normalized_workpiece", "walker"}
            The curve.

        Returns
        -------
        float
            The enclosed area, in the radius' unit squared (inf when the arm cannot move along
            some direction and the curve is unbounded).

        Raises
        ------
        InputError
            The geometry is not planar, or ``which`` is none of the three.
        """
        if self.mobility.shape != (2, 2):
            raise InputError("area: the polar curve's area is of a planar geometry (a spatial one is a surface)")
        if which not in ("normalized", "normalized_workpiece", "walker"):
            raise InputError(f"which: expected 'normalized', 'normalized_workpiece' or 'walker', got {which!r}")
        lam = np.maximum(np.linalg.eigvalsh(self.walker_matrix if which == "walker" else self.mobility), 0.0)
        if which == "walker":
            det = float(lam[0] * lam[1])
            return math.pi / math.sqrt(det) if det > 0 else math.inf
        c = workpiece_inverse_mass(self.workpiece_mass) if which == "normalized_workpiece" else 0.0
        a, b = float(lam[0]) + c, float(lam[1]) + c
        if not a * b > 0:
            return math.inf
        return math.pi * (1 + self.restitution) ** 2 * (a + b) / (2 * (a * b) ** 1.5)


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
