"""Posture policies and inverse kinematics of the contact point.

A redundant arm reaches a contact point in many postures; the paper does not say which one
its maps use (DESIGN.md section 4). A :class:`Policy` makes that choice explicit and named:

* fixed joints (``fix:arm/wrist=0`` -- a straight wrist),
* a fixed tool angle for planar arms (``tool:0`` -- the saw held horizontal),
* branch conditions (``branch:arm/elbow>=0`` -- an elbow that flexes one way, as a human's),
* the impulse-optimal posture (``impulse_optimal``, or ``impulse_optimal:NX/NY`` for another
  saw direction than +x): F_imp maximised over the joints the other terms leave free, with
  the contact pinned (:class:`impulsekit.optimize.ImpulseOptimalPostures`, IPOPT),
* and always the spec's joint limits.

Inverse kinematics is solved by damped Newton iterations on the residual
``[x(q) - target; policy rows]``, built once per policy in casadi from the generated
contact functions and evaluated for all targets and seeds in bulk. Among the converged
solutions that satisfy the limits and the branch conditions the one nearest the middle of
the joint ranges is taken; a target with none is unreachable (NaN plus a mask in maps, an
:class:`~impulsekit.core.errors.UnreachableError` for a single point).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from impulsekit.core.errors import InputError, UnreachableError
from impulsekit.core.halton import halton

TOL = 1e-10  # residual norm accepted as converged, m (and rad)
ITERATIONS = 40


@dataclass(frozen=True)
class Policy:
    """How a posture is chosen for a contact point.

    Attributes
    ----------
    name : short name used in titles and summaries
    fixed : (joint index, value) pairs
    tool_angle : planar arms: absolute angle of the contact link, rad (None: free)
    branch : (joint index, sign) pairs, each requiring ``sign * q[joint] >= 0``
    optimize : a contact direction n: the posture maximises F_imp along n over the joints
        left free (the ``impulse_optimal`` policy); None: the conditions above determine it
    """

    name: str
    fixed: tuple[tuple[int, float], ...] = ()
    tool_angle: float | None = None
    branch: tuple[tuple[int, int], ...] = ()
    description: str = field(default="", compare=False)
    optimize: tuple[float, ...] | None = None

    def free(self, n: int) -> list[int]:
        fixed = {i for i, _ in self.fixed}
        return [i for i in range(n) if i not in fixed]


def presets(model) -> dict[str, Policy]:
    """Named policies for planar arms of three or more joints (the paper's kind)."""
    out: dict[str, Policy] = {}
    chain = model.spec.get("contact", {}).get("chain", "")
    on_chain = [i for i, j in enumerate(model.joints) if j.split("/", 1)[0] == chain] or list(range(model.n_joints))
    if model.planar and len(on_chain) >= 3:
        wrist, elbow = on_chain[-1], on_chain[-2]
        jw, je = model.joints[wrist], model.joints[elbow]
        out["straight_wrist"] = Policy(
            "straight_wrist", fixed=((wrist, 0.0),), branch=((elbow, 1),),
            description=f"straight wrist ({jw} = 0), elbow flexing one way ({je} >= 0), within joint limits",
        )
        out["horizontal_tool"] = Policy(
            "horizontal_tool", tool_angle=0.0, branch=((elbow, 1),),
            description=f"tool (contact link) held horizontal, elbow flexing one way ({je} >= 0), within joint limits",
        )
    x = (1.0,) + (0.0,) * (model.task_dim - 1)
    out["impulse_optimal"] = Policy(
        "impulse_optimal", optimize=x,
        description="the posture maximising F_imp along +x with the contact pinned, within joint limits (screened candidates polished by IPOPT)",
    )
    return out


def default_policy(model) -> Policy:
    p = presets(model)
    if "straight_wrist" in p:
        return p["straight_wrist"]
    if model.n == model.task_dim:
        return Policy("limits_only", description="non-redundant arm: any solution within the joint limits")
    raise InputError(
        f"{model.name}: no default posture policy for a {model.n}-joint {'planar' if model.planar else 'spatial'} arm; "
        "give --policy (e.g. fix:JOINT=VALUE,branch:JOINT>=0)"
    )


_TERM = re.compile(r"^(fix|tool|branch|impulse_optimal):(.+)$")


def parse_policy(model, text: str | Policy | None) -> Policy:
    """A policy from a preset name or terms ``fix:JOINT=V``, ``tool:ANGLE``, ``branch:JOINT>=0|<=0``,
    ``impulse_optimal[:NX/NY[/NZ]]``, comma-separated."""
    if isinstance(text, Policy):
        return text
    if text is None or text == "":
        return default_policy(model)
    pre = presets(model)
    if text in pre:
        return pre[text]
    fixed, branch, tool, optimize = [], [], None, None
    for term in [t.strip() for t in text.split(",") if t.strip()]:
        if term == "impulse_optimal":
            term = "impulse_optimal:" + "/".join(["1"] + ["0"] * (model.task_dim - 1))
        m = _TERM.match(term)
        if not m:
            names = ", ".join(pre) or "none"
            raise InputError(f"policy: expected a preset ({names}) or terms fix:JOINT=VALUE, tool:ANGLE, branch:JOINT>=0, "
                             f"impulse_optimal[:NX/NY], got {term!r}")
        kind, body = m.groups()
        if kind == "impulse_optimal":
            d = [_float(v, term) for v in body.split("/")]
            if len(d) != model.task_dim or math.sqrt(sum(v * v for v in d)) < 1e-12:
                raise InputError(f"policy: expected a non-zero direction of {model.task_dim} components in {term!r}")
            optimize = tuple(d)
        elif kind == "tool":
            if not model.planar:
                raise InputError("policy: tool:ANGLE is for planar models")
            tool = _float(body, term)
        elif kind == "fix":
            name, _, val = body.partition("=")
            fixed.append((_joint(model, name, term), _float(val, term)))
        else:
            mm = re.match(r"^(.+?)(>=|<=)0$", body)
            if not mm:
                raise InputError(f"policy: expected branch:JOINT>=0 or branch:JOINT<=0, got {term!r}")
            branch.append((_joint(model, mm.group(1), term), 1 if mm.group(2) == ">=" else -1))
    return Policy(text, tuple(fixed), tool, tuple(branch), description=text, optimize=optimize)


def _float(s: str, term: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise InputError(f"policy: expected a number in {term!r}, got {s!r}") from None
    if not math.isfinite(v):
        raise InputError(f"policy: expected a finite number in {term!r}, got {s!r}")
    return v


def _joint(model, name: str, term: str) -> int:
    name = name.strip()
    for i, j in enumerate(model.joints):
        if name in (j, j.split("/", 1)[-1]):
            return i
    raise InputError(f"policy: expected a joint of {model.name} ({', '.join(model.joints)}) in {term!r}, got {name!r}")


# ----------------------------------------------------------------------------- solver


class _Newton:
    """One damped Newton step for the policy's square system, mapped over targets."""

    def __init__(self, model, policy: Policy):
        # over every joint: a closed chain's closure rows join the contact rows
        n, m = model.n_joints, model.task_dim
        free = policy.free(n)
        closure_rows = int(model.function("closure").size_out(0)[0]) if model.closed else 0
        rows = m + (1 if policy.tool_angle is not None else 0) + closure_rows
        if len(free) != rows:
            raise InputError(
                f"policy {policy.name!r}: {len(free)} free joints for {rows} conditions on {model.name}; "
                f"fix {len(free) - rows} more joint(s)" if len(free) > rows else
                f"policy {policy.name!r}: {len(free)} free joints cannot meet {rows} conditions on {model.name}"
            )
        self.free = free
        u = ca.SX.sym("u", len(free))
        t = ca.SX.sym("t", m)
        q = ca.SX.zeros(n)
        for i, v in policy.fixed:
            q[i] = v
        for k, i in enumerate(free):
            q[i] = u[k]
        r = model.function("contact_position")(q) - t
        if policy.tool_angle is not None:
            r = ca.vertcat(r, model.function("contact_orientation")(q) - policy.tool_angle)
        if closure_rows:
            r = ca.vertcat(r, model.function("closure")(q)[0])
        J = ca.jacobian(r, u)
        step = ca.solve(J, r)
        scale = ca.fmin(1.0, 0.5 / (ca.norm_inf(step) + 1e-300))  # at most 0.5 rad (or m) per step
        self.step = ca.Function("ik_step", [u, t], [u - scale * step, ca.norm_2(r)], ["u", "t"], ["u_next", "residual"])
        self.qfun = ca.Function("ik_q", [u], [q])
        self._maps: dict[int, ca.Function] = {}

    def run(self, u0: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """u0 (K, f), targets (K, m) -> (u (K, f), residual (K,))."""
        K = u0.shape[0]
        if K not in self._maps:
            self._maps[K] = self.step.map(K)
        f = self._maps[K]
        u = ca.DM(u0.T)
        t = ca.DM(targets.T)
        res = None
        for _ in range(ITERATIONS):
            u, res = f(u, t)
        return np.asarray(u.full()).T, np.asarray(res.full()).ravel()


def _wrap_into_limits(q: np.ndarray, types, limits: np.ndarray) -> np.ndarray:
    """Revolute joints: the representative q + 2 pi k inside the limits if one exists, else in (-pi, pi]."""
    q = q.copy()
    for j, t in enumerate(types):
        if t != "revolute":
            continue
        lo, hi = limits[j]
        col = np.mod(q[:, j] + math.pi, 2 * math.pi) - math.pi
        if math.isfinite(lo):
            k = np.ceil((lo - col) / (2 * math.pi))
            cand = col + 2 * math.pi * k
            col = np.where(cand <= hi + 1e-12, cand, col)
        q[:, j] = col
    return q


@dataclass
class IKResult:
    q: np.ndarray  # (K, n) postures (the independent joints), NaN where unreachable
    reachable: np.ndarray  # (K,) bool
    reason: list[str]  # per target, "" when reachable
    joints: np.ndarray | None = None  # (K, N) every joint (a closed chain's assembly); None: q

    def __post_init__(self):
        if self.joints is None:
            self.joints = self.q


class PostureSolver:
    """Inverse kinematics of the contact point under a policy, for one target or many."""

    def __init__(self, model, policy: Policy | str | None = None, seeds: int = 8):
        self.model = model
        self.policy = parse_policy(model, policy)
        self._optimal = None
        if self.policy.optimize is not None:
            # the impulse-optimal policy: an optimisation per contact point, not a square system
            from impulsekit.optimize import ImpulseOptimalPostures

            self._optimal = ImpulseOptimalPostures(model, self.policy)
            self.newton = None
            self.seeds = None
            return
        self.newton = _Newton(model, self.policy)
        lim = model.joint_limits[self.newton.free]
        lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -math.pi)
        hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], math.pi)
        # deterministic seeds spread over the free joints' ranges (a Halton set)
        h = halton(seeds, len(self.newton.free))
        self.seeds = lo + (hi - lo) * (0.05 + 0.9 * h)

    def solve(self, targets) -> IKResult:
        model, n = self.model, self.model.n_joints
        T = np.atleast_2d(np.asarray(targets, dtype=float))
        if T.shape[1] != model.task_dim or not np.all(np.isfinite(T)):
            raise InputError(f"target: expected finite points with {model.task_dim} coordinates, got shape {np.shape(targets)}")
        if self._optimal is not None:
            return self._optimal.solve(T)
        K, S = T.shape[0], self.seeds.shape[0]
        u0 = np.repeat(self.seeds, K, axis=0)  # seed-major
        tt = np.tile(T, (S, 1))
        u, res = self.newton.run(u0, tt)
        q = np.asarray(self.newton.qfun.map(K * S)(ca.DM(u.T)).full()).T
        q = _wrap_into_limits(q, model.all_joint_types, model.joint_limits)
        conv = np.isfinite(res) & (res < TOL) & np.all(np.isfinite(q), axis=1)
        lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
        inlim = np.all((q >= lo - 1e-9) & (q <= hi + 1e-9), axis=1)
        br = np.ones(K * S, dtype=bool)
        for j, sgn in self.policy.branch:
            br &= sgn * q[:, j] >= -1e-12
        ok = conv & inlim & br
        mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
        span = np.where(np.isfinite(lo) & np.isfinite(hi), hi - lo, 2 * math.pi)
        cost = np.where(ok, np.sum(((q - mid) / span) ** 2, axis=1), np.inf).reshape(S, K)
        best = np.argmin(cost, axis=0)
        qs = q.reshape(S, K, n)[best, np.arange(K)]
        reach = np.isfinite(cost[best, np.arange(K)])
        qs[~reach] = np.nan
        reasons = []
        convK = conv.reshape(S, K)
        limK = (conv & inlim).reshape(S, K)
        for k in range(K):
            if reach[k]:
                reasons.append("")
            elif not convK[:, k].any():
                reasons.append("outside the reach of the arm under this policy")
            elif not limK[:, k].any():
                bad = sorted({model.joints[j] for s in range(S) if convK[s, k] for j in np.nonzero((q[s * K + k] < lo - 1e-9) | (q[s * K + k] > hi + 1e-9))[0]})
                reasons.append("every solution violates the joint limits of " + ", ".join(bad))
            else:
                reasons.append("no solution on the policy's branch (" + ", ".join(f"{model.joints[j]} {'>=' if s > 0 else '<='} 0" for j, s in self.policy.branch) + ")")
        return IKResult(qs[:, model.independent_index], reach, reasons, joints=qs)

    def posture(self, target) -> np.ndarray:
        """The posture reaching one target, or :class:`UnreachableError`."""
        r = self.solve(np.asarray(target, dtype=float)[None, :])
        if not r.reachable[0]:
            pt = ", ".join(f"{v:g}" for v in np.asarray(target, dtype=float))
            raise UnreachableError(f"point ({pt}) m is not reachable by {self.model.name} under policy {self.policy.name}: {r.reason[0]}")
        return r.q[0]
