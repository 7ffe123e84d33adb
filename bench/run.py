"""Benchmarks of the serial pipeline, measured side by side in one run.

    .venv/bin/python bench/run.py            # full run (about 1 minute), rewrites bench/reports/pipeline.md
    .venv/bin/python bench/run.py --quick    # short run (fewer repeats), also rewrites it

1. ``impulsekit derive`` wall time (a subprocess, ``--quiet``, into a temporary ``--out``)
   for the planar human arm, a UR5-like and a Panda-like arm (bench/urdf/).
2. Size of the generated ``impulse`` function (casadi instruction count) against the same
   formula built by hand directly in casadi SX, with a general ``ca.solve`` and with a
   hand-written LDL^T solve.
3. Batch impulse evaluation of the bundled human arm from Python (``ik.load(...).impulse``
   on N postures) against a Python loop over Pinocchio (crba + frame Jacobian + Cholesky).

Every comparison first checks that the contenders compute the same numbers. A missed target
is reported as MISSED and the exit status stays 0; a disagreement between contenders (the
benchmark would compare different things) exits with status 1.
"""

from __future__ import annotations

import argparse
import math
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
URDF = BENCH / "urdf"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from harness import machine, mark  # noqa: E402,F401  (bench/harness.py; mark and machine are re-exported to the scripts that import this one)

import impulsekit as ik  # noqa: E402

# ----------------------------------------------------------------------------- the arms


@dataclass(frozen=True)
class Arm:
    key: str
    label: str
    spec: Path  # what `impulsekit derive` reads
    derive_args: tuple[str, ...]  # contact options for a URDF
    derive_target_s: float
    contact_link: str | None = None
    contact_xyz: tuple[float, float, float] | None = None


ARMS = [
    Arm("human_arm", "planar human arm (3 DOF, TOML)", ROOT / "modeling/specs/human_arm.toml", (), 2.0),
    Arm(
        "ur5_like", "UR5-like (6 DOF, URDF)", URDF / "ur5_like.urdf",
        ("--contact-link", "wrist_3_link", "--contact-xyz", "0,0.0823,0"), 10.0, "wrist_3_link", (0.0, 0.0823, 0.0),
    ),
    Arm(
        "panda_like", "Panda-like (7 DOF, URDF)", URDF / "panda_like.urdf",
        ("--contact-link", "panda_link7", "--contact-xyz", "0,0,0.107"), 40.0, "panda_link7", (0.0, 0.0, 0.107),
    ),
]

IMPULSE_INPUTS = ["q", "direction", "speed", "restitution", "workpiece_inverse_mass"]
IMPULSE_OUTPUTS = ["impulse", "mobility"]


@dataclass
class Report:
    derive: list[dict] = field(default_factory=list)
    size: list[dict] = field(default_factory=list)
    batch: dict = field(default_factory=dict)
    diagnostics: list[tuple[str, str]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- 1. derive


def impulsekit_exe() -> list[str]:
    exe = Path(sys.executable).with_name("impulsekit")
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("impulsekit")
    if found:
        return [found]
    return [sys.executable, "-m", "impulsekit.cli"]


def bench_derive(rep: Report, tmp: Path, repeats: int) -> dict[str, Path]:
    """Wall time of `impulsekit derive SPEC --quiet --out DIR`, arms interleaved, `repeats` rounds."""
    exe = impulsekit_exe()
    times: dict[str, list[float]] = {a.key: [] for a in ARMS}
    failed: dict[str, str] = {}
    out_dirs: dict[str, Path] = {}
    for r in range(repeats):
        for arm in ARMS:
            if arm.key in failed:
                continue
            out = tmp / f"derive{r}" / arm.key
            cmd = [*exe, "derive", str(arm.spec), "--quiet", "--out", str(out), *arm.derive_args]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
            dt = time.perf_counter() - t0
            if proc.returncode != 0:
                failed[arm.key] = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
                continue
            times[arm.key].append(dt)
            out_dirs[arm.key] = out
            log(f"  derive {arm.key}: {dt:.2f} s")
    for arm in ARMS:
        t = times[arm.key]
        row = {"arm": arm, "target": arm.derive_target_s, "runs": len(t)}
        if arm.key in failed:
            row.update(median=math.nan, best=math.nan, ok=False, note=f"derive failed: {failed[arm.key]}")
            rep.errors.append(f"derive {arm.key} failed: {failed[arm.key]}")
        else:
            med = statistics.median(t)
            row.update(median=med, best=min(t), ok=med <= arm.derive_target_s, note="")
        rep.derive.append(row)
    return out_dirs


# ----------------------------------------------------------------------------- 2. hand-built impulse


def _clean(m: np.ndarray) -> np.ndarray:
    """Numbers as a careful hand would write them: |x| < 1e-12 -> 0, +-1 exact."""
    m = np.array(m, dtype=float)
    m[np.abs(m) < 1e-12] = 0.0
    m[np.abs(np.abs(m) - 1.0) < 1e-12] = np.sign(m[np.abs(np.abs(m) - 1.0) < 1e-12])
    return m


def rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return _clean(rz @ ry @ rx)


def axis_rotation(axis: np.ndarray, c: ca.SX, s: ca.SX) -> ca.SX:
    """Rodrigues R = I + s K + (1 - c) K^2, written entry by entry without zero terms."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]], dtype=float)
    k2 = k @ k
    out = ca.SX.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            e = ca.SX(1.0 if i == j else 0.0)
            if k[i, j] != 0:
                e = e + k[i, j] * s
            if k2[i, j] != 0:
                e = e + k2[i, j] * (1 - c)
            out[i, j] = e
    return out


@dataclass
class UrdfJoint:
    name: str
    type: str
    xyz: np.ndarray
    rot: np.ndarray
    axis: np.ndarray
    child: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # about the com, link axes


def read_urdf_chain(path: Path) -> list[UrdfJoint]:
    """The joints root -> leaf of a serial URDF, read with the standard library only."""
    root = ET.parse(path).getroot()
    links = {lk.get("name"): lk for lk in root.findall("link")}
    joints = root.findall("joint")
    by_parent = {j.find("parent").get("link"): j for j in joints}
    children = {j.find("child").get("link") for j in joints}
    (cur,) = [n for n in links if n not in children]

    def vec(el, attr, default):
        return np.array([float(v) for v in el.get(attr).split()]) if el is not None and el.get(attr) else np.array(default, dtype=float)

    chain = []
    while cur in by_parent:
        j = by_parent[cur]
        org = j.find("origin")
        child = j.find("child").get("link")
        lk = links[child]
        inl = lk.find("inertial")
        mass, com, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
        if inl is not None:
            mass = float(inl.find("mass").get("value"))
            io = inl.find("origin")
            com = vec(io, "xyz", [0, 0, 0])
            ri = rpy_matrix(vec(io, "rpy", [0, 0, 0]))
            a = {k: float(inl.find("inertia").get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
            i_local = np.array([[a["ixx"], a["ixy"], a["ixz"]], [a["ixy"], a["iyy"], a["iyz"]], [a["ixz"], a["iyz"], a["izz"]]])
            inertia = ri @ i_local @ ri.T
        axis = vec(j.find("axis"), "xyz", [1, 0, 0])
        chain.append(
            UrdfJoint(j.get("name"), j.get("type"), vec(org, "xyz", [0, 0, 0]), rpy_matrix(vec(org, "rpy", [0, 0, 0])),
                      axis / np.linalg.norm(axis), child, mass, com, inertia)
        )
        cur = child
    return chain


def _impulse_functions(tag: str, q: ca.SX, istar: ca.SX, g: ca.SX) -> dict[str, ca.Function]:
    """impulse = (1+e) speed / (n^T G I*^-1 G^T n + 1/M_c), n = d/|d|: general solve and LDL^T."""
    n = q.shape[0]
    m = g.shape[0]
    d = ca.SX.sym("direction", m)
    speed, e, inv_mc = ca.SX.sym("speed"), ca.SX.sym("restitution"), ca.SX.sym("workpiece_inverse_mass")
    nh = d / ca.norm_2(d)
    w = ca.mtimes(g.T, nh)  # G^T n
    # general: x = I*^-1 G^T n by casadi's solve
    mob_solve = ca.dot(w, ca.solve(istar, w))
    # hand-written LDL^T: I* = L D L^T, y = L^-1 w, n^T G I*^-1 G^T n = sum y_i^2 / D_i
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for j in range(n):
        D[j] = istar[j, j] - sum((L[j][k] ** 2 * D[k] for k in range(j)), ca.SX(0))
        for i in range(j + 1, n):
            L[i][j] = (istar[i, j] - sum((L[i][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))) / D[j]
    y = []
    for i in range(n):
        y.append(w[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0)))
    mob_ldl = sum((y[i] ** 2 / D[i] for i in range(n)), ca.SX(0))
    out = {}
    for kind, mob in (("solve", mob_solve), ("ldl", mob_ldl)):
        imp = (1 + e) * speed / (mob + inv_mc)
        out[kind] = ca.Function(f"{tag}_hand_{kind}", [q, d, speed, e, inv_mc], [imp, mob], IMPULSE_INPUTS, IMPULSE_OUTPUTS, {"cse": True})
    return out


def hand_planar(spec_path: Path) -> dict[str, ca.Function]:
    """The human arm by hand: cumulative angles, COMs and contact in SX, J by ca.jacobian."""
    spec = tomllib.loads(spec_path.read_text())
    (chain,) = spec["chain"]
    links = chain["link"]
    n = len(links)
    q = ca.SX.sym("q", n)

    def rot(a):
        return ca.vertcat(ca.horzcat(ca.cos(a), -ca.sin(a)), ca.horzcat(ca.sin(a), ca.cos(a)))

    p = ca.SX.zeros(2)
    angle = ca.SX(0)
    istar = ca.SX.zeros(n, n)
    frames = {}
    for i, lk in enumerate(links):
        jt = lk["joint"]
        p = p + ca.mtimes(rot(angle), ca.DM(jt.get("xyz", [0, 0, 0])[:2]))
        angle = angle + q[i]  # q1, q1+q2, q1+q2+q3
        r = rot(angle)
        frames[lk["name"]] = (p, r)
        com = p + ca.mtimes(r, ca.DM(lk["com"][:2]))
        jc = ca.jacobian(com, q)
        jw = ca.DM([[1.0] * (i + 1) + [0.0] * (n - i - 1)])
        izz = lk["inertia"][2] if len(lk["inertia"]) == 3 else lk["inertia"][0]
        istar += lk["mass"] * ca.mtimes(jc.T, jc) + izz * ca.mtimes(jw.T, jw)
    pc, rc = frames[spec["contact"]["link"]]
    contact = pc + ca.mtimes(rc, ca.DM(spec["contact"]["xyz"][:2]))
    return _impulse_functions("planar", q, istar, ca.jacobian(contact, q))


def hand_spatial(urdf: Path, contact_link: str, contact_xyz) -> dict[str, ca.Function]:
    """A URDF arm by hand: SX homogeneous transforms from the URDF origins and axis rotations."""
    chain = read_urdf_chain(urdf)
    moving = [j for j in chain if j.type in ("revolute", "continuous", "prismatic")]
    n = len(moving)
    q = ca.SX.sym("q", n)
    R = ca.SX.eye(3)
    p = ca.SX.zeros(3)
    istar = ca.SX.zeros(n, n)
    jw_cols: list[ca.SX] = []
    frames = {}
    k = 0
    for j in chain:
        p = p + ca.mtimes(R, ca.DM(j.xyz))
        R = ca.mtimes(R, ca.DM(j.rot))
        if j.type in ("revolute", "continuous"):
            jw_cols.append(ca.mtimes(R, ca.DM(j.axis)))  # world joint axis
            R = ca.mtimes(R, axis_rotation(j.axis, ca.cos(q[k]), ca.sin(q[k])))
            k += 1
        elif j.type == "prismatic":
            jw_cols.append(ca.SX.zeros(3))
            p = p + ca.mtimes(R, ca.DM(j.axis)) * q[k]
            k += 1
        frames[j.child] = (p, R)
        if j.mass > 0:
            com = p + ca.mtimes(R, ca.DM(j.com))
            jc = ca.jacobian(com, q)
            jw = ca.horzcat(*jw_cols, ca.SX.zeros(3, n - len(jw_cols)))
            iw = ca.mtimes([R, ca.DM(j.inertia), R.T])
            istar += j.mass * ca.mtimes(jc.T, jc) + ca.mtimes([jw.T, iw, jw])
    pc, rc = frames[contact_link]
    contact = pc + ca.mtimes(rc, ca.DM(contact_xyz))
    return _impulse_functions("spatial", q, istar, ca.jacobian(contact, q))


def _skew(v: ca.SX) -> ca.SX:
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def crba_spatial(urdf: Path, contact_link: str, contact_xyz) -> dict[str, ca.Function]:
    """A URDF arm by the composite-rigid-body algorithm, by hand in SX, everything in world coordinates.

    Joint k's motion subspace S_k = (a; o x a) for a revolute joint (world axis a through the
    point o), (0; a) for a prismatic one; a body's spatial inertia about the world origin
    [[I_c + m [c]^T [c], m [c]], [m [c]^T, m 1]] (c its world centre of mass, I_c its world
    rotational inertia); composite inertias C_k summed from the tip, I*_ij = S_i^T C_j S_j for
    i <= j (Featherstone, Rigid Body Dynamics Algorithms, sec. 6.2); the contact Jacobian column by
    column (a x (p - o), or a). Then the LDL^T of :func:`_impulse_functions`.
    """
    chain = read_urdf_chain(urdf)
    n = sum(j.type in ("revolute", "continuous", "prismatic") for j in chain)
    q = ca.SX.sym("q", n)
    R, p = ca.SX.eye(3), ca.SX.zeros(3)
    S, cols, bodies, frames = [], [], [ca.SX.zeros(6, 6) for _ in range(n)], {}
    k = 0
    for j in chain:
        p = p + ca.mtimes(R, ca.DM(j.xyz))
        R = ca.mtimes(R, ca.DM(j.rot))
        if j.type in ("revolute", "continuous", "prismatic"):
            a = ca.mtimes(R, ca.DM(j.axis))
            if j.type == "prismatic":
                S.append(ca.vertcat(ca.SX.zeros(3), a))
                cols.append(lambda pc, a=a: a)
                p = p + a * q[k]
            else:
                S.append(ca.vertcat(a, ca.cross(p, a)))
                cols.append(lambda pc, a=a, o=p: ca.cross(a, pc - o))
                R = ca.mtimes(R, axis_rotation(j.axis, ca.cos(q[k]), ca.sin(q[k])))
            k += 1
        frames[j.child] = (p, R)
        if j.mass > 0 and k > 0:  # carried by joints 1..k
            cx = _skew(p + ca.mtimes(R, ca.DM(j.com)))
            ic = ca.mtimes([R, ca.DM(j.inertia), R.T])
            bodies[k - 1] += ca.blockcat([[ic + j.mass * ca.mtimes(cx.T, cx), j.mass * cx], [j.mass * cx.T, j.mass * ca.SX.eye(3)]])
    istar = ca.SX.zeros(n, n)
    composite = ca.SX.zeros(6, 6)
    for jj in reversed(range(n)):
        composite = composite + bodies[jj]
        force = ca.mtimes(composite, S[jj])
        for ii in range(jj + 1):
            istar[ii, jj] = istar[jj, ii] = ca.dot(S[ii], force)
    pc, rc = frames[contact_link]
    contact = pc + ca.mtimes(rc, ca.DM(contact_xyz))
    return _impulse_functions("crba", q, istar, ca.horzcat(*[c(contact) for c in cols]))


def random_postures(model, count: int, rng: np.random.Generator) -> np.ndarray:
    lim = np.where(np.isfinite(model.limits), model.limits, np.array([-math.pi, math.pi]))
    return rng.uniform(lim[:, 0], lim[:, 1], size=(count, model.n))


OPS = {getattr(ca, k): k[3:].lower() for k in dir(ca) if k.startswith("OP_")}


def op_profile(f: ca.Function) -> dict:
    """Instruction counts by operation, and how many constants are loaded both as c and as -c."""
    counts: dict[str, int] = {}
    consts = set()
    for k in range(f.n_instructions()):
        op = OPS.get(f.instruction_id(k), str(f.instruction_id(k)))
        counts[op] = counts.get(op, 0) + 1
        if f.instruction_id(k) == ca.OP_CONST:
            consts.add(f.instruction_constant(k))
    counts["negated_pairs"] = sum(1 for c in consts if c < 0 and -c in consts)
    return counts


def bench_size(rep: Report, out_dirs: dict[str, Path]) -> None:
    rng = np.random.default_rng(20240607)
    for arm in ARMS:
        if arm.key not in out_dirs:
            continue
        model = ik.load(out_dirs[arm.key])
        ours = model.function("impulse")
        names = ([ours.name_in(i) for i in range(ours.n_in())], [ours.name_out(i) for i in range(ours.n_out())])
        if names != (IMPULSE_INPUTS, IMPULSE_OUTPUTS):
            rep.errors.append(f"{arm.key}: generated impulse has inputs/outputs {names}, expected {(IMPULSE_INPUTS, IMPULSE_OUTPUTS)}")
        t0 = time.perf_counter()
        hand = hand_planar(arm.spec) if arm.spec.suffix == ".toml" else hand_spatial(arm.spec, arm.contact_link, arm.contact_xyz)
        t_hand = time.perf_counter() - t0
        # same quantity: both outputs agree at random postures, directions, masses, restitutions
        worst = 0.0
        for qv in random_postures(model, 25, rng):
            d = rng.normal(size=model.task_dim)
            args = dict(q=qv, direction=d, speed=rng.uniform(0.1, 2.0), restitution=rng.uniform(0, 1), workpiece_inverse_mass=rng.uniform(0, 3))
            ref = ours(**args)
            for f in hand.values():
                got = f(**args)
                for o in IMPULSE_OUTPUTS:
                    a, b = float(ref[o]), float(got[o])
                    worst = max(worst, abs(a - b) / max(abs(a), 1e-300))
        agree = worst <= 1e-9
        if not agree:
            rep.errors.append(f"{arm.key}: generated and hand-built impulse disagree (max relative difference {worst:.2e})")
        row = dict(
            arm=arm, ours=int(ours.n_instructions()), solve=int(hand["solve"].n_instructions()), ldl=int(hand["ldl"].n_instructions()),
            agree=agree, worst=worst, hand_build_s=t_hand, ops_ours=op_profile(ours), ops_ldl=op_profile(hand["ldl"]),
        )
        row["ok"] = agree and row["ours"] <= row["solve"]
        row["ok_ldl"] = agree and row["ours"] <= row["ldl"]
        rep.size.append(row)
        log(f"  size {arm.key}: ours {row['ours']}, hand solve {row['solve']}, hand LDL^T {row['ldl']} (max rel diff {worst:.1e})")


# ----------------------------------------------------------------------------- 3. batch impulse


def pinocchio_impulse(urdf: Path):
    """F_imp per posture with Pinocchio: crba + frame Jacobian + Cholesky, the same formula."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    fid = model.getFrameId("saw_tip")
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def impulse(q: np.ndarray, n: np.ndarray, speed: float, inv_mc: float, e: float = 0.0) -> float:
        pin.crba(model, data, q)
        w = pin.computeFrameJacobian(model, data, q, fid, world)[:2].T @ n  # G^T n (linear rows x, y)
        pin.cholesky.decompose(model, data)
        x = pin.cholesky.solve(model, data, w.copy())  # I*^-1 G^T n
        return (1.0 + e) * speed / (float(w @ x) + inv_mc)

    return impulse, pin.__version__


def bench_batch(rep: Report, repeats: int, n_batch: int, n_loop: int) -> None:
    model = ik.load("human_arm")
    rng = np.random.default_rng(7)
    Q = random_postures(model, n_batch, rng)
    direction, speed, mass = (1.0, 0.0), 0.6, 0.35
    pin_imp, pin_version = pinocchio_impulse(URDF / "human_arm.urdf")
    n = np.array(direction)
    # the same quantity: agree within 1e-9 at a few postures (and with restitution)
    worst = 0.0
    for qv in Q[:8]:
        for e in (0.0, 0.5):
            a = model.impulse(qv, direction, speed=speed, workpiece_mass=mass, restitution=e)
            b = pin_imp(qv, n, speed, 1.0 / mass, e)
            worst = max(worst, abs(a - b))
    agree = worst <= 1e-9
    if not agree:
        rep.errors.append(f"human_arm: runtime and Pinocchio impulse disagree by {worst:.2e} N s")
    # warm up both (builds and caches the mapped casadi function)
    model.impulse(Q[: min(n_batch, 20000)], direction, speed=speed, workpiece_mass=mass)
    [pin_imp(qv, n, speed, 1 / mass) for qv in Q[:200]]
    t_ours, t_pin = [], []
    Ql = Q[:n_loop]
    for _ in range(repeats):  # interleaved: machine noise hits both
        t0 = time.perf_counter()
        out = model.impulse(Q, direction, speed=speed, workpiece_mass=mass)
        t_ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = [pin_imp(qv, n, speed, 1 / mass) for qv in Ql]
        t_pin.append(time.perf_counter() - t0)
    batch_worst = float(np.max(np.abs(out[:n_loop] - np.array(ref))))
    if batch_worst > 1e-9:
        agree = False
        rep.errors.append(f"human_arm: batch runtime and Pinocchio loop disagree by {batch_worst:.2e} N s")
    ours_rate = n_batch / min(t_ours)
    pin_rate = n_loop / min(t_pin)
    rep.batch = dict(
        n_batch=n_batch, n_loop=n_loop, repeats=repeats, ours_rate=ours_rate, ours_median=n_batch / statistics.median(t_ours),
        pin_rate=pin_rate, pin_median=n_loop / statistics.median(t_pin), ratio=ours_rate / pin_rate,
        agree=agree, worst=max(worst, batch_worst), pin_version=pin_version,
    )
    rep.batch["ok_rate"] = ours_rate >= 1e6
    rep.batch["ok_ratio"] = agree and ours_rate >= 3 * pin_rate
    log(f"  batch: ours {ours_rate:,.0f}/s, pinocchio loop {pin_rate:,.0f}/s, ratio {ours_rate / pin_rate:.1f}x")
    breakdown(rep, model, Q, direction, speed, mass, repeats)


def breakdown(rep: Report, model, Q: np.ndarray, direction, speed: float, mass: float, repeats: int) -> None:
    """Where the batch time goes: numpy <-> casadi DM conversion versus the mapped evaluation.

    Measured as the runtime does it: the postures in chunks of ``impulsekit.model.CHUNK``, one
    mapped casadi call per chunk.
    """
    from impulsekit.model import CHUNK

    f = model.function("impulse")
    N = min(Q.shape[0], 24 * CHUNK)
    N -= N % CHUNK
    chunks = [np.ascontiguousarray(Q[i : i + CHUNK].T) for i in range(0, N, CHUNK)]
    fm = f.map(CHUNK, "serial")
    small = [ca.DM(np.array(direction)), ca.DM(speed), ca.DM(0.0), ca.DM(1.0 / mass)]

    def best(fn) -> float:
        ts = []
        for _ in range(max(3, repeats)):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return min(ts)

    dms = [ca.DM(c) for c in chunks]
    res = [fm(d, *small) for d in dms]
    t_in = best(lambda: [ca.DM(c) for c in chunks])
    t_eval = best(lambda: [fm(d, *small) for d in dms])
    t_out = best(lambda: [[o.full() for o in r] for r in res])
    ns = lambda t: f"{t / N * 1e9:.0f} ns/posture"  # noqa: E731
    total = 1.0 / rep.batch["ours_rate"]
    rep.diagnostics.append(("whole `Model.impulse` call on the batch (best round above)", f"{total * 1e9:.0f} ns/posture"))
    rep.diagnostics.append((f"numpy -> casadi DM of the postures ({CHUNK}-posture chunks, as the runtime does)", ns(t_in)))
    rep.diagnostics.append(("mapped `impulse` evaluation in casadi's SX virtual machine (DM in, DM out)", ns(t_eval)))
    rep.diagnostics.append(("casadi DM -> numpy of the two outputs", ns(t_out)))

    def zero_copy(fmap: ca.Function):
        """Evaluate fmap chunk by chunk through casadi's Function.buffer(): numpy memory in and out, no DM."""
        buf, trigger = fmap.buffer()
        const = [np.asfortranarray(np.tile(np.asarray(direction, dtype=float)[:, None], (1, CHUNK))).reshape(-1, order="F")]
        const += [np.full(CHUNK, v) for v in (speed, 0.0, 1.0 / mass)]
        for i, a in enumerate(const, start=1):
            buf.set_arg(i, memoryview(a))
        imp, mob = np.empty(N), np.empty(N)
        qs = [np.asfortranarray(c).reshape(-1, order="F") for c in chunks]

        def run(keep=(buf, const, qs, imp, mob)):  # the buffer holds raw pointers: keep the arrays alive
            for k, qc in enumerate(qs):
                buf.set_arg(0, memoryview(qc))
                buf.set_res(0, memoryview(imp[k * CHUNK : (k + 1) * CHUNK]))
                buf.set_res(1, memoryview(mob[k * CHUNK : (k + 1) * CHUNK]))
                trigger()

        run()
        return run, imp

    run_vm, imp_vm = zero_copy(fm)
    t_buf = best(run_vm)
    ok = np.allclose(imp_vm, np.concatenate([np.asarray(r[0]).ravel() for r in res]), rtol=1e-12, atol=0)
    rep.diagnostics.append(
        ("(alternative) the same VM evaluation through casadi's zero-copy `Function.buffer()` on numpy arrays" + ("" if ok else " [VALUES DIFFER]"), ns(t_buf))
    )
    rep.diagnostics.append(("`impulse` instructions / VM time per instruction (from the zero-copy run)", f"{f.n_instructions()} / {t_buf / N / f.n_instructions() * 1e9:.1f} ns"))
    if shutil.which("gcc") or shutil.which("cc"):
        try:
            ins = [f.sx_in(i) for i in range(f.n_in())]
            fj = ca.Function("impulse_jit", ins, f.call(ins), {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"], "verbose": False}})
            fjm = fj.map(CHUNK, "serial")
            t_jit = best(lambda: [fjm(d, *small) for d in dms])
            run_jit, imp_jit = zero_copy(fjm)
            t_jit_buf = best(run_jit)
            ok = np.allclose(imp_jit, imp_vm, rtol=1e-12, atol=0)
            rep.diagnostics.append(("(alternative) mapped evaluation with `impulse` jit-compiled to C (gcc -O2), DM in and out", ns(t_jit)))
            rep.diagnostics.append(("(alternative) jit-compiled and through `Function.buffer()`" + ("" if ok else " [VALUES DIFFER]"), ns(t_jit_buf)))
        except Exception as exc:  # a missing or failing compiler only drops this diagnostic
            rep.diagnostics.append(("jit-compiled `impulse`", f"not measured ({type(exc).__name__}: {str(exc).splitlines()[0][:80]})"))


# ----------------------------------------------------------------------------- report




def versions(rep: Report) -> str:
    import sympy

    pin = rep.batch.get("pin_version", "n/a")
    return f"Python {platform.python_version()}, casadi {ca.__version__}, sympy {sympy.__version__}, numpy {np.__version__}, pinocchio {pin}"




def render(rep: Report, args, mach: str, elapsed: float) -> str:
    cmd = ".venv/bin/python bench/run.py" + (" --quick" if args.quick else "")
    L = []
    L.append("# Benchmarks of the serial pipeline")
    L.append("")
    L.append("Generated by `bench/run.py` (do not edit by hand). Reproduce from the repository root with")
    L.append("")
    L.append("```")
    L.append(".venv/bin/python bench/run.py          # full run, rewrites this file")
    L.append(".venv/bin/python bench/run.py --quick  # short run (fewer repeats)")
    L.append("```")
    L.append("")
    L.append(f"This file: `{cmd}`, {time.strftime('%Y-%m-%d %H:%M:%S')}, whole run {elapsed:.0f} s.")
    L.append("")
    L.append(f"- Machine: {mach}.")
    L.append(f"- Software: {versions(rep)}.")
    L.append("- The URDF arms `bench/urdf/ur5_like.urdf` and `bench/urdf/panda_like.urdf` are **\"-like\" approximations written for")
    L.append("  this benchmark**, not the manufacturers' models: published UR5 kinematics (DH d1=0.089159, a2=-0.425, a3=-0.39225,")
    L.append("  d4=0.10915, d5=0.09465, d6=0.0823) and masses with solid-cylinder inertias; the standard Franka Panda joint origins,")
    L.append("  axes and limits with masses and centres of mass close to the published identified ones and cylinder-like inertias.")
    L.append("  No meshes, every joint revolute with limits. Contact at the flange: UR5-like `wrist_3_link` + (0, 0.0823, 0),")
    L.append("  Panda-like `panda_link7` + (0, 0, 0.107). `bench/urdf/human_arm.urdf` is the paper's human arm for Pinocchio.")
    L.append("")
    if rep.errors:
        L.append("**Benchmark errors (the comparison is not valid where listed):**")
        L.append("")
        L.extend(f"- {e}" for e in rep.errors)
        L.append("")
    L.append("## Summary")
    L.append("")
    L.append("| # | benchmark | measured | target | result |")
    L.append("|---|---|---|---|---|")
    for r in rep.derive:
        meas = f"{r['median']:.2f} s" if math.isfinite(r["median"]) else r["note"]
        L.append(f"| 1 | `impulsekit derive` {r['arm'].label} | {meas} | <= {r['target']:g} s | {mark(r['ok'])} |")
    for r in rep.size:
        L.append(
            f"| 2 | `impulse` instructions, {r['arm'].label} | {r['ours']} (hand: {r['solve']} general solve, {r['ldl']} LDL^T) "
            f"| <= hand build (general solve) | {mark(r['ok'])} |"
        )
    for r in rep.size:
        L.append(f"| 2' | `impulse` instructions vs hand LDL^T, {r['arm'].label} | {r['ours']} vs {r['ldl']} | <= hand build (LDL^T) | {mark(r['ok_ldl'])} |")
    b = rep.batch
    if b:
        L.append(f"| 3 | batch impulse, human arm, N = {b['n_batch']:,} | {b['ours_rate']:,.0f} postures/s (best of {b['repeats']}; median {b['ours_median']:,.0f}) | >= 1,000,000 /s | {mark(b['ok_rate'])} |")
        L.append(f"| 3 | ... versus a Python loop over Pinocchio | {b['ratio']:.1f}x ({b['pin_rate']:,.0f} /s) | >= 3x | {mark(b['ok_ratio'])} |")
    L.append("")
    L.append("## 1. `impulsekit derive` wall time")
    L.append("")
    L.append("Each arm derived as a subprocess, `impulsekit derive SPEC --quiet --out TMPDIR [--contact-link L --contact-xyz X,Y,Z]`,")
    L.append("the arms interleaved round by round; the wall time includes the interpreter start and the imports. Median and best of the runs.")
    L.append("")
    L.append("| arm | spec | runs | median | best | target | result |")
    L.append("|---|---|---|---|---|---|---|")
    for r in rep.derive:
        a = r["arm"]
        spec = a.spec.relative_to(ROOT).as_posix() + ("  " + " ".join(a.derive_args) if a.derive_args else "")
        med = f"{r['median']:.2f} s" if math.isfinite(r["median"]) else "failed"
        best = f"{r['best']:.2f} s" if math.isfinite(r["best"]) else "failed"
        L.append(f"| {a.label} | `{spec}` | {r['runs']} | {med} | {best} | <= {r['target']:g} s | {mark(r['ok'])} |")
    L.append("")
    L.append("## 2. Size of the generated `impulse` function")
    L.append("")
    L.append("`ik.load(dir).function(\"impulse\").n_instructions()` for the model just derived, against the same formula built")
    L.append("directly in casadi SX in the same run: forward kinematics of the centres of mass and the contact (planar: cumulative")
    L.append("angles; URDF: SX transforms from the URDF origins and Rodrigues axis rotations), `I* = sum m Jc^T Jc + Jw^T R I R^T Jw`")
    L.append("with `Jc = ca.jacobian`, `G = ca.jacobian(contact, q)`, `impulse = (1+e) speed / (n^T G I*^-1 G^T n + 1/M_c)`,")
    L.append("`n = d/|d|`, once with `ca.solve` and once with a hand-written LDL^T (`sum y_i^2 / D_i`, `y = L^-1 G^T n`); each a")
    L.append("`ca.Function` with `{\"cse\": True}` and the generated function's inputs and outputs. All three agree to the listed")
    L.append("relative difference at 25 random postures, directions, workpiece masses and restitutions.")
    L.append("")
    L.append("| arm | ours | hand, `ca.solve` | hand, LDL^T | ours / hand LDL^T | max rel. diff | <= hand (solve) | <= hand (LDL^T) |")
    L.append("|---|---|---|---|---|---|---|---|")
    for r in rep.size:
        L.append(
            f"| {r['arm'].label} | {r['ours']} | {r['solve']} | {r['ldl']} | {r['ours'] / r['ldl']:.2f} | {r['worst']:.1e} "
            f"| {mark(r['ok'])} | {mark(r['ok_ldl'])} |"
        )
    L.append("")
    L.append("Instruction mix, ours / hand LDL^T (diagnostic, no target; `negated pairs`: constants loaded both as c and as -c):")
    L.append("")
    cols = ["const", "negated_pairs", "add", "sub", "mul", "sq", "div", "sin", "cos", "sqrt"]
    L.append("| arm | " + " | ".join(c.replace("_", " ") for c in cols) + " |")
    L.append("|---" * (len(cols) + 1) + "|")
    for r in rep.size:
        a, h = r["ops_ours"], r["ops_ldl"]
        L.append(f"| {r['arm'].label} | " + " | ".join(f"{a.get(c, 0)} / {h.get(c, 0)}" for c in cols) + " |")
    L.append("")
    L.append("## 3. Batch impulse evaluation, human arm")
    L.append("")
    if b:
        L.append(f"`ik.load(\"human_arm\").impulse(Q, (1, 0), speed=0.6, workpiece_mass=0.35)` with Q of shape ({b['n_batch']:,}, 3),")
        L.append("postures uniform within the joint limits, versus a Python loop over Pinocchio on the first")
        L.append(f"{b['n_loop']:,} of them: per posture `pin.crba`, `pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)` (linear rows x, y),")
        L.append("`pin.cholesky.decompose` / `pin.cholesky.solve` (the fastest of the Cholesky options tried), then the same formula.")
        L.append(f"{b['repeats']} rounds, the two contenders interleaved; best round reported (median in parentheses). Runtime and Pinocchio")
        L.append(f"agree to {b['worst']:.1e} N s (checked at 8 postures with e = 0 and 0.5, and over the whole loop; required <= 1e-9).")
        L.append("")
        L.append("| contender | postures/s (best) | (median) | target | result |")
        L.append("|---|---|---|---|---|")
        L.append(f"| `Model.impulse` batch (casadi map) | {b['ours_rate']:,.0f} | ({b['ours_median']:,.0f}) | >= 1,000,000 /s | {mark(b['ok_rate'])} |")
        L.append(f"| Python loop over Pinocchio {b['pin_version']} | {b['pin_rate']:,.0f} | ({b['pin_median']:,.0f}) | | |")
        L.append(f"| ratio | {b['ratio']:.1f}x | | >= 3x | {mark(b['ok_ratio'])} |")
        L.append("")
    if rep.diagnostics:
        L.append("Where the batch time goes (diagnostic, no target; each step timed on its own over the first")
        L.append("24 chunks of the same postures, best of as many rounds, so the steps need not add up exactly to the whole call):")
        L.append("")
        L.append("| step | time |")
        L.append("|---|---|")
        L.extend(f"| {k} | {v} |" for k, v in rep.diagnostics)
        L.append("")
    return "\n".join(L)


def print_table(rep: Report) -> None:
    rows = [("#", "benchmark", "measured", "target", "result")]
    for r in rep.derive:
        meas = f"{r['median']:.2f} s (best {r['best']:.2f})" if math.isfinite(r["median"]) else "failed"
        rows.append(("1", f"derive {r['arm'].key}", meas, f"<= {r['target']:g} s", "PASS" if r["ok"] else "MISSED"))
    for r in rep.size:
        rows.append(("2", f"impulse instr. {r['arm'].key}", f"{r['ours']} (hand {r['solve']} / LDL {r['ldl']})", "<= hand (solve)", "PASS" if r["ok"] else "MISSED"))
        rows.append(("2'", f"impulse instr. {r['arm'].key}", f"{r['ours']} vs {r['ldl']}", "<= hand (LDL^T)", "PASS" if r["ok_ldl"] else "MISSED"))
    b = rep.batch
    if b:
        rows.append(("3", f"batch impulse N={b['n_batch']}", f"{b['ours_rate']:,.0f} /s", ">= 1,000,000 /s", "PASS" if b["ok_rate"] else "MISSED"))
        rows.append(("3", "vs Pinocchio loop", f"{b['ratio']:.1f}x ({b['pin_rate']:,.0f} /s)", ">= 3x", "PASS" if b["ok_ratio"] else "MISSED"))
    w = [max(len(r[i]) for r in rows) for i in range(5)]
    for i, r in enumerate(rows):
        print("  ".join(c.ljust(w[k]) for k, c in enumerate(r)))
        if i == 0:
            print("  ".join("-" * w[k] for k in range(5)))
    for k, v in rep.diagnostics:
        print(f"  diagnostic: {k}: {v}")
    for e in rep.errors:
        print(f"ERROR: {e}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="fewer repeats (about 20 s); same sizes")
    p.add_argument("--readme", default=str(BENCH / "reports" / "pipeline.md"), help="where to write the results (default bench/reports/pipeline.md)")
    p.add_argument("--no-readme", action="store_true", help="print the table only")
    args = p.parse_args(argv)
    derive_repeats, batch_repeats, n_batch, n_loop = (1, 3, 200_000, 5_000) if args.quick else (5, 7, 400_000, 20_000)
    t_start = time.perf_counter()
    mach = machine()
    rep = Report()
    with tempfile.TemporaryDirectory(prefix="impulsekit-bench-") as tmp:
        log(f"1. derive ({derive_repeats} round(s))")
        out_dirs = bench_derive(rep, Path(tmp), derive_repeats)
        log("2. impulse function size")
        bench_size(rep, out_dirs)
    log("3. batch impulse")
    bench_batch(rep, batch_repeats, n_batch, n_loop)
    elapsed = time.perf_counter() - t_start
    print_table(rep)
    if not args.no_readme:
        Path(args.readme).write_text(render(rep, args, mach, elapsed) + "\n")
        log(f"wrote {args.readme}")
    return 1 if rep.errors else 0


if __name__ == "__main__":
    sys.exit(main())
