"""The paper's reproduction at the paper's own points: finding (d) at Fig. 7's postures and
the dual-arm reading of Fig. 10.

Fig. 7's captions put the optimal region at (x, y) = (0.3, -0.3) m and the non-optimal one at
(0.3, -0.1) m: outside the paper's own test workspace (x >= 0.35 m) and, with a straight
wrist and the elbow's 160 deg limit, closer to the shoulder than the hand can come.
:func:`at_paper_points` evaluates finding (d) there under one posture policy, or says why the
policy cannot reach them (the distance range the policy's postures span, when it is a plain
fixed-joint policy).

The paper's text says Fig. 10 shows "dual arm sawing task with hard material" while its
experiment section describes only the single-arm testbed. :func:`dual_stroke_profiles` gives
the dual-arm reading with the bundled ``dual_arm`` (two Table 1 arms on one saw): the left
arm takes the single arm's posture under the policy, the right arm follows from the closure
(as ``impulsekit compare-arms`` does), so the policy means the same for both arms. This module
does not draw; :mod:`impulsekit.studies.paper` writes the files.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from impulsekit.analysis import impulse_geometry, stroke_profile
from impulsekit.core.errors import InputError
from impulsekit.core.halton import halton
from impulsekit.posture import IKResult

PAPER_POINTS = (("optimal", (0.3, -0.3)), ("non-optimal", (0.3, -0.1)))  # Fig. 7 (a), (b)
DUAL_HEIGHTS = (("optimal", -0.3), ("non-optimal", -0.1))  # finding (c) and Fig. 7's heights, m


def geometry_entry(model, q, point, cfg: dict) -> tuple[dict, object]:
    """The Fig. 7 numbers at posture ``q``: radii along the saw and areas of the curves.

    Parameters
    ----------
    model : Model
        The human arm.
    q : array_like, shape (n,)
        The posture, rad.
    point : array_like, shape (2,)
        The contact point, base frame, m.
    cfg : dict
        The study's settings (restitution, saw direction).

    Returns
    -------
    entry : dict
        The JSON entry. Radii are F_imp / |v| along the saw direction, N s per m/s (kg);
        ``walker`` is eq. (15)'s radius.
    geometry : impulsekit.analysis.ImpulseGeometry
        The geometry (soft workpiece).
    """
    g = impulse_geometry(model, q, workpiece_mass="soft", restitution=cfg["restitution"])
    entry = {
        "point": [float(v) for v in point], "q": [float(v) for v in q],
        "along_saw_per_speed": g.radius_along(cfg["direction"]),
        "area_normalized": g.area("normalized"), "area_with_chip": g.area("normalized_workpiece"),
    }
    return entry, g


def geometry_larger(o: dict, n: dict) -> bool:
    """Finding (d)'s test: the optimal posture's geometry is larger.

    Larger along the saw with the chip (eq. 18 plus 1/M_c) and in area (eq. 17).

    Parameters
    ----------
    o : dict
        The optimal posture's :func:`geometry_entry`.
    n : dict
        The non-optimal posture's.

    Returns
    -------
    bool
        Whether both are larger.
    """
    return bool(o["along_saw_per_speed"]["normalized_workpiece"] > n["along_saw_per_speed"]["normalized_workpiece"]
                and o["area_normalized"] > n["area_normalized"])


def policy_reach(model, policy, samples: int = 4096) -> tuple[float, float] | None:
    """The reach of a posture policy from the contact chain's base.

    The (min, max) distance from the contact chain's base to the contact point over the postures
    a fixed-joint/branch policy allows within the joint limits (a Halton sample of the free
    joints, plus the limits' corners for up to 8 free joints).

    Parameters
    ----------
    model : Model
        The model.
    policy : Policy
        The policy.
    samples : int, default 4096
        Halton samples.

    Returns
    -------
    (float, float) or None
        (min, max) distance, m; None for a tool-angle or impulse-optimal policy.
    """
    if policy.tool_angle is not None or policy.optimize is not None:
        return None
    lim = model.joint_limits[: model.n]
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -math.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], math.pi)
    free = policy.free(model.n)
    Q = np.tile(0.5 * (lo + hi), (samples, 1))
    Q[:, free] = lo[free] + (hi[free] - lo[free]) * halton(samples, len(free))
    if len(free) <= 8:  # the extremes of a planar chain's reach sit at the limits: add the corners
        C = np.tile(0.5 * (lo + hi), (2 ** len(free), 1))
        C[:, free] = np.array(list(itertools.product(*[(lo[j], hi[j]) for j in free])))
        Q = np.r_[Q, C]
    for j, v in policy.fixed:
        Q[:, j] = v
    for j, s in policy.branch:
        Q[:, j] = np.where(s * Q[:, j] >= 0, Q[:, j], 0.0)
    tip = model.contact_position(Q)
    base = model.body_positions(Q)[0][:, :, 0]
    d = np.linalg.norm(tip - base, axis=1)
    return float(d.min()), float(d.max())


def at_paper_points(model, solver, cfg: dict) -> tuple[dict, list]:
    """Finding (d) at Fig. 7's two points under ``solver``'s policy.

    Parameters
    ----------
    model : Model
        The human arm.
    solver : PostureSolver
        A :class:`impulsekit.posture.PostureSolver` or anything with its ``solve`` and ``policy``.
    cfg : dict
        The study's settings (restitution, saw direction).

    Returns
    -------
    entry : dict
        The JSON entry (``holds`` None with ``reason`` when a point is out of reach).
    geoms : list of (str, ImpulseGeometry)
        The pairs to draw (empty when not evaluated).
    """
    pts = np.array([p for _, p in PAPER_POINTS], dtype=float)
    sol = solver.solve(pts)
    res: dict = {"posture_policy": solver.policy.name, "points": {lab: list(p) for lab, p in PAPER_POINTS},
                 "distance_from_shoulder": {lab: float(np.hypot(*p)) for lab, p in PAPER_POINTS}}
    if not sol.reachable.all():
        reach = policy_reach(model, solver.policy)
        why = "; ".join(f"{lab} point ({p[0]:g}, {p[1]:g}) m: {sol.reason[k]}" for k, (lab, p) in enumerate(PAPER_POINTS) if not sol.reachable[k])
        if reach is not None:
            why += (f"; the policy's postures keep the contact {reach[0]:.3f}..{reach[1]:.3f} m from the shoulder, the points are "
                    + " and ".join(f"{d:.3f}" for d in res["distance_from_shoulder"].values()) + " m away")
        res |= {"holds": None, "reason": why, "reach_m": list(reach) if reach else None}
        return res, []
    geoms, entries = [], {}
    for k, (lab, p) in enumerate(PAPER_POINTS):
        entries[lab], g = geometry_entry(model, sol.q[k], p, cfg)
        geoms.append((f"({'ab'[k]}) {lab} region (x, y) = ({p[0]:g}, {p[1]:g})", g))
    res |= {"geometry": entries, "holds": geometry_larger(entries["optimal"], entries["non-optimal"])}
    return res, geoms


def paper_points_measure(r: dict) -> str:
    """One line for the table: the numbers behind (d) at the paper's points, or why not evaluated.

    Parameters
    ----------
    r : dict
        The entry of :func:`at_paper_points`.

    Returns
    -------
    str
        The line.
    """
    if r["holds"] is None:
        return f"not reachable under {r['posture_policy']}: {r['reason']}"
    o, n = r["geometry"]["optimal"], r["geometry"]["non-optimal"]
    ao, an = o["along_saw_per_speed"], n["along_saw_per_speed"]
    return (f"{r['posture_policy']}: along the saw {ao['normalized_workpiece']:.3f} vs {an['normalized_workpiece']:.3f} kg with the chip, "
            f"{ao['normalized']:.3f} vs {an['normalized']:.3f} without, Walker radius {ao['walker']:.3f} vs {an['walker']:.3f}, "
            f"area of the eq. (17) geometry {o['area_normalized']:.3f} vs {n['area_normalized']:.3f}")


class CachedSolver:
    """A posture solver that remembers its answers.

    Several strokes through the same points (single arm soft, hard, and the dual arm's left arm)
    solve them once.

    Parameters
    ----------
    solver : PostureSolver
        The solver to remember (anything with its ``solve`` and ``policy``).
    """

    def __init__(self, solver):
        self.solver, self.policy, self._memo = solver, solver.policy, {}

    def solve(self, targets) -> IKResult:
        """The postures at ``targets``, solved once per distinct array.

        Parameters
        ----------
        targets : array_like, shape (K, d) or (d,)
            Contact points, base frame, m.

        Returns
        -------
        IKResult
            The wrapped solver's answer (the same object for the same targets).
        """
        T = np.ascontiguousarray(np.atleast_2d(np.asarray(targets, dtype=float)))
        key = (T.shape, T.tobytes())
        if key not in self._memo:
            self._memo[key] = self.solver.solve(T)
        return self._memo[key]


class LeftArmSolver:
    """Postures of a closed chain whose independent joints are a single arm's.

    The single arm's policy places the left arm, the closure assembles the rest (NaN and a
    reason where not).

    Parameters
    ----------
    closed_model : Model
        The closed chain (the dual arm).
    single_solver : PostureSolver
        The single arm's solver (anything with its ``solve`` and ``policy``).
    """

    def __init__(self, closed_model, single_solver):
        self.model, self.single, self.policy = closed_model, single_solver, single_solver.policy

    def solve(self, targets) -> IKResult:
        """The closed chain's postures at ``targets``.

        Parameters
        ----------
        targets : array_like, shape (K, d)
            Contact points, base frame, m.

        Returns
        -------
        IKResult
            Independent joints ``q`` (K, n) and every joint ``joints`` (K, n_joints), rad; NaN and a
            reason where the single arm cannot reach or the closure does not assemble within the
            dependent joints' limits.
        """
        sol = self.single.solve(targets)
        K, N = len(sol.reachable), self.model.n_joints
        joints = np.full((K, N), np.nan)
        ok = sol.reachable.copy()
        reasons = list(sol.reason)
        if ok.any():
            asm = self.model.assemble(sol.q[ok])
            idx = np.flatnonzero(ok)
            joints[idx[asm.assembled]] = asm.joints[asm.assembled]
            for k in idx[~asm.assembled]:
                reasons[k] = "the closure does not assemble within the dependent joints' limits"
            ok[idx[~asm.assembled]] = False
        q = np.where(ok[:, None], sol.q, np.nan)
        return IKResult(q, ok, reasons, joints=joints)


def dual_stroke_profiles(dual, single, solver, cfg: dict, material: str = "hard") -> dict:
    """Fig. 10's dual-arm reading: stroke profiles of ``dual`` and of ``single`` (the same left-arm postures).

    At :data:`DUAL_HEIGHTS`, at ``cfg``'s speed over ``cfg["x"]``.

    Parameters
    ----------
    dual : Model
        The dual arm (a closed chain whose independent joints are the left arm's).
    single : Model
        The single arm.
    solver : PostureSolver
        Places the single arm (a :class:`CachedSolver` shares its work with the other strokes).
    cfg : dict
        The study's settings (speed, stroke x range, restitution).
    material : str, default "hard"
        The workpiece.

    Returns
    -------
    dict
        ``{"dual": {label: StrokeProfile}, "single": {...}}``.

    Raises
    ------
    InputError
        If the dual arm's independent joints are not the single arm's (as ``left/...``).
    """
    if list(dual.independent) != [j.replace("arm/", "left/", 1) for j in single.joints]:
        raise InputError(f"{dual.name}: expected the left arm's joints {single.joints} (as left/...) as the independent set, "
                         f"got {list(dual.independent)}")
    left = LeftArmSolver(dual, solver)
    out: dict = {"dual": {}, "single": {}}
    for label, y in DUAL_HEIGHTS:
        for key, model, s in (("dual", dual, left), ("single", single, solver)):
            out[key][label] = stroke_profile(model, y, *cfg["x"], speed=cfg["speed"], workpiece_mass=material,
                                             restitution=cfg["restitution"], solver=s)
    return out


def compare_profiles(opt, non) -> dict:
    """Optimal against non-optimal stroke over the x positions both reach (mean F_imp per chip).

    Parameters
    ----------
    opt : StrokeProfile
        The optimal stroke's profile.
    non : StrokeProfile
        The non-optimal stroke's profile.

    Returns
    -------
    dict
        ``common_chips``, ``chips``, ``x_range`` (m), ``optimal_mean`` and ``nonoptimal_mean`` (N s)
        and ``optimal_over_nonoptimal`` (NaN when no chip is reached by both).
    """
    sel = opt.cutting & non.cutting & opt.reachable & non.reachable
    res = {"common_chips": int(sel.sum()), "chips": int(opt.cutting.sum())}
    if not sel.any():
        return res | {"optimal_mean": math.nan, "nonoptimal_mean": math.nan, "optimal_over_nonoptimal": math.nan}
    a, b = float(np.mean(opt.impulse[sel])), float(np.mean(non.impulse[sel]))
    return res | {"x_range": [float(np.min(opt.position[sel])), float(np.max(opt.position[sel]))],
                  "optimal_mean": a, "nonoptimal_mean": b, "optimal_over_nonoptimal": a / b}
