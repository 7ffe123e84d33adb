"""Brute-force references for the posture optimiser: the best F_imp over a dense posture grid
under the same constraints, and with the contact pinned (closed form plus a fine sweep).

Independent of the NLP: eq. (19) from the generated G and I* at every posture, the best one kept.

* Box / polygon regions (:func:`grid_optimum`): a planar arm whose first joint turns about z
  at the origin is the same arm, rotated, for every value of that joint; so G I*^-1 G^T is
  computed once per *shape* (q2, q3) and the first joint is swept by rotating the contact
  point and the direction instead (the internal-impulse magnitudes are rotation-invariant too).
* A pinned contact point (:func:`pinned_optimum`): the wrist angle is swept finely and the
  shoulder and elbow follow in closed form (both branches of the two-link sub-problem).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

import impulsekit as ik

SPEED = 0.6


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def rot(t):
    c, s = np.cos(t), np.sin(t)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def _check_base_invariance(model):
    assert model.planar and model.n == 3 and all(t == "revolute" for t in model.joint_types)
    origins, _ = model.body_positions(np.zeros(3))
    np.testing.assert_allclose(origins[:, 1], 0.0, atol=1e-15)  # the first joint turns about the origin
    q = np.array([0.3, 0.7, -0.4])
    a = 0.9
    np.testing.assert_allclose(model.contact_position(q + [a, 0, 0]), rot(a) @ model.contact_position(q), atol=1e-14)
    np.testing.assert_allclose(model.inertia(q + [a, 0, 0]), model.inertia(q), atol=1e-14)


@lru_cache(maxsize=8)
def _shapes(model_name: str, lim2: tuple, lim3: tuple, n2: int, n3: int, internal: tuple):
    model = ik.load(model_name)
    _check_base_invariance(model)
    q2, q3 = np.linspace(*lim2, n2), np.linspace(*lim3, n3)
    Q2, Q3 = np.meshgrid(q2, q3, indexing="ij")
    Q = np.c_[np.zeros(Q2.size), Q2.ravel(), Q3.ravel()]
    G = model.contact_jacobian(Q)
    lam_inv = G @ np.linalg.solve(model.inertia(Q), np.swapaxes(G, 1, 2))  # G I*^-1 G^T, (S, 2, 2)
    out = {"Q": Q, "lam_inv": lam_inv, "c0": model.contact_position(Q), "theta0": Q[:, 1] + Q[:, 2], "T": {}}
    for j in internal:
        # the internal impulse is linear in the external one: F_int_j = T_j F~ (T_j from two directions)
        cols = []
        for e in np.eye(2):
            fi = model.evaluate("internal_impulse", q=Q, direction=e, velocity=SPEED * e, object_velocity=np.zeros(2), restitution=0.0,
                                workpiece_inverse_mass=0.0)["internal_force"][:, :, j]
            F = model.impulse(Q, e, speed=SPEED, workpiece_mass=math.inf)
            cols.append(-fi / F[:, None])
        out["T"][j] = np.stack(cols, axis=-1)
    return out


def grid_optimum(model, direction="x", mass=0.35, box=None, polygon=None, limits=None, tool=None, internal=(), n=(360, 100, 90)):
    """Best F_imp over a dense posture grid under the same constraints; (F, q, resolution)."""
    lim = np.array(model.limits if limits is None else limits, float)
    n1, n2, n3 = n
    ints = tuple(j for j, _ in internal)
    sh = _shapes(model.name, tuple(lim[1]), tuple(lim[2]), n2, n3, ints)
    inv = 0.0 if math.isinf(mass) else 1.0 / mass
    full = lim[0, 1] - lim[0, 0] >= 2 * math.pi - 1e-9
    q1s = np.linspace(-math.pi, math.pi, n1, endpoint=False) if full else np.linspace(lim[0, 0], lim[0, 1], n1)
    tied = direction == "tool"
    nvec = None if tied else np.asarray(direction if not isinstance(direction, str) else (1.0, 0.0), float)
    nvec = None if tied else nvec / np.linalg.norm(nvec)
    best = (-np.inf, None, None)
    vals = np.full((n1, len(sh["Q"])), np.nan)
    for a0 in range(0, n1, 60):
        q1 = q1s[a0:a0 + 60]
        R = rot(q1)  # (b, 2, 2)
        c = np.einsum("bij,sj->bsi", R, sh["c0"])
        if tied:  # n = the tool axis: in the shape's frame it does not depend on q1
            nn = np.broadcast_to(np.stack([np.cos(sh["theta0"]), np.sin(sh["theta0"])], -1), (len(q1), len(sh["Q"]), 2))
        else:
            nn = np.broadcast_to(np.einsum("bji,j->bi", R, nvec)[:, None, :], (len(q1), len(sh["Q"]), 2))
        mob = np.einsum("bsi,sij,bsj->bs", nn, sh["lam_inv"], nn)
        F = SPEED / (mob + inv)
        ok = np.ones(F.shape, dtype=bool)
        if box is not None:
            ok &= (c[..., 0] >= box[0]) & (c[..., 0] <= box[1]) & (c[..., 1] >= box[2]) & (c[..., 1] <= box[3])
        if polygon is not None:
            ok &= polygon.contains(c.reshape(-1, 2)).reshape(ok.shape)
        if tool is not None:
            th = wrap(q1[:, None] + sh["theta0"][None, :] - 0.5 * (tool[0] + tool[1]))
            ok &= np.abs(th) <= 0.5 * (tool[1] - tool[0])
        for j, L in internal:
            ok &= F * np.linalg.norm(np.einsum("sij,bsj->bsi", sh["T"][j], nn), axis=-1) <= L
        Fm = np.where(ok, F, np.nan)
        vals[a0:a0 + len(q1)] = Fm
        if np.isfinite(Fm).any():
            b, s = np.unravel_index(np.nanargmax(Fm), Fm.shape)
            if Fm[b, s] > best[0]:
                best = (float(Fm[b, s]), np.r_[q1[b], sh["Q"][s, 1:]], (a0 + b, s))
    if best[1] is None:
        return -np.inf, None, 0.0
    # resolution: the largest change of F_imp to a grid neighbour of the best posture
    b, s = best[2]
    i2, i3 = np.unravel_index(s, (n2, n3))
    q0 = best[1]
    h = np.array([q1s[1] - q1s[0], (lim[1, 1] - lim[1, 0]) / (n2 - 1), (lim[2, 1] - lim[2, 0]) / (n3 - 1)])
    nb = np.array([q0 + h * np.array(d) for d in np.ndindex(3, 3, 3)]) - h
    d = "tool" if tied else nvec
    # the neighbours of a best posture at a limit lie past it: the physics there is what counts
    if tied:
        th = nb.sum(axis=1)
        Fn = np.array([model.impulse(qq, (math.cos(t), math.sin(t)), speed=SPEED, workpiece_mass=mass, check_limits=False) for qq, t in zip(nb, th)])
    else:
        Fn = model.impulse(nb, d, speed=SPEED, workpiece_mass=mass, check_limits=False)
    return best[0], best[1], float(np.max(np.abs(Fn - best[0])))


def pinned_optimum(model, p, direction=(1.0, 0.0), mass=0.35, limits=None, samples=4001):
    """Best F_imp with the contact at p: the wrist swept, shoulder and elbow in closed form.

    Returns (F, q, resolution): resolution is the largest change of F_imp from the best sample
    to its neighbours along the sweep (the optimum may lie between samples, or beyond the last
    feasible one where a joint reaches its limit).
    """
    lim = np.array(model.limits if limits is None else limits, float)
    q3 = np.linspace(lim[2, 0], lim[2, 1], samples)
    origins, _ = model.body_positions(np.zeros(3))
    j2 = origins[:, 2]
    d = model.contact_position(np.c_[np.zeros(samples), np.zeros(samples), q3]) - j2
    a, b = np.linalg.norm(j2), np.linalg.norm(d, axis=1)
    K = (p @ p - a * a - b * b) / (2 * a * b)
    best = (-np.inf, None, 0.0)
    for sgn in (1, -1):
        q2 = sgn * np.arccos(np.clip(K, -1, 1)) - np.arctan2(d[:, 1], d[:, 0]) + math.atan2(j2[1], j2[0])
        c0 = j2 + np.einsum("sij,sj->si", rot(q2), d)
        q1 = math.atan2(p[1], p[0]) - np.arctan2(c0[:, 1], c0[:, 0])
        Q = np.c_[q1, q2, q3]
        for j in range(3):  # into the limits (a full-turn joint: its representative there)
            lo, hi = lim[j]
            col = wrap(Q[:, j])
            if hi - lo >= 2 * math.pi - 1e-9:
                col = lo + np.mod(col - lo, 2 * math.pi)
            Q[:, j] = np.where((col >= lo - 1e-12) & (col <= hi + 1e-12), col, np.nan)
        ok = (np.abs(K) <= 1) & np.all(np.isfinite(Q), axis=1)
        if not ok.any():
            continue
        np.testing.assert_allclose(model.contact_position(Q[ok]), np.broadcast_to(p, (ok.sum(), 2)), atol=1e-9)
        F = np.full(samples, np.nan)
        F[ok] = model.impulse(Q[ok], direction, speed=SPEED, workpiece_mass=mass)
        k = int(np.nanargmax(F))
        if F[k] > best[0]:
            nb = [F[i] for i in (k - 1, k + 1) if 0 <= i < samples and np.isfinite(F[i])]
            best = (float(F[k]), Q[k], max((abs(F[k] - f) for f in nb), default=0.0))
    return best
