"""Chains from an MJCF file (MuJoCo's XML), read with MuJoCo's own compiler.

MuJoCo (the ``mujoco`` package, the optional extra ``impulsekit[mjcf]``) parses the file
(``<include>``, ``<default>`` classes and ``childclass``, ``euler``/``quat``/``axisangle``/
``xyaxes`` orientations, ``angle="degree"``, ``autolimits``, ``fullinertia``/``diaginertia``,
inertia inferred from geoms) and compiles it; this module translates the compiled model
(``mjModel``: body poses, inertias about the centre of mass in its principal frame, joint
positions, axes, ranges, armature) into the classes of yourdfpy, so that the URDF chain
builder (:mod:`~impulsekit.modeling.spec.urdf`) walks it as it walks a URDF: the chain runs
from the world body out to the tip, what hangs off it is lumped or locked, trees split.

What each MJCF feature becomes:

* a body: a link with the body's frame (a body with no joint: a fixed joint to its parent);
* a ``hinge``/``slide`` joint: a revolute (``continuous`` when unlimited) or prismatic joint
  at the joint's ``pos`` about its ``axis``; a ``ref`` is folded into the joint's placement
  so the coordinate is MuJoCo's ``qpos``; several joints in one body: a massless link per
  joint (``<body>:<joint>``), then a fixed joint back to the body's frame, so frames on the
  body are in MuJoCo's body frame;
* a ``freejoint`` on a body of the world: a floating base (``--base fixed`` welds it); a
  ``ball`` joint or a free joint deeper in the tree: refused, naming it;
* ``range`` (with ``limited``/``autolimits``): the joint's limits; ``actuatorfrcrange``,
  an actuator's ``forcerange`` times its gear, and a motor's ``ctrlrange`` times gain and
  gear: the effort limit (the smallest that applies);
* ``armature``: the joint's armature, in I* (:mod:`~impulsekit.modeling.spec.armature`);
  ``damping`` and ``frictionloss``: kept in the manifest, not in the impact model;
* ``<equality><joint>`` with a linear ``polycoef``: a mimic joint (a nonlinear one is
  refused, naming it); ``<connect>``/``<weld>`` between two bodies: a point or weld closure
  (an MJCF file given alone; in a TOML spec write the ``[[closure]]``); a disabled one
  (``active="false"``) is left out, said so;
* ``gravcomp``: reported, not applied (the model's gravity is the physical load);
* meshes, textures, materials, actuators (beyond their effort), tendons, sensors: not part of
  the model, listed in ``ArmSpec.skipped``. A mesh geom is dropped before compiling unless its
  body takes its inertia from its geoms and moves: then a missing mesh file is refused.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from impulsekit.modeling.spec.checks import Collector, name_list
from impulsekit.modeling.spec.types import Chain, Vec3

MUJOCO_EXTRA = "the mujoco package (pip install 'impulsekit[mjcf]') to read MJCF"


@dataclass
class MjcfRobot:
    """What :func:`read_mjcf` took from a compiled MJCF model.

    Parameters
    ----------
    robot : yourdfpy.Robot
        The kinematic tree in yourdfpy's classes (root link ``world``).
    model_name : str
        ``<mujoco model=...>``.
    gravity : Vec3
        ``<option gravity>``, m/s^2.
    joints : dict of str to dict
        Per joint: ``armature``, ``damping``, ``frictionloss``.
    closures : list of dict
        ``[[closure]]`` tables (``chain`` left as ``""``) from ``<connect>``/``<weld>``.
    skipped : list of str
        What the model does not use.
    notes : list of str
        What reading did that the user should know (gravcomp, inactive equalities).
    reader : str
        ``mjcf (mujoco X)``.
    """

    robot: object
    model_name: str
    gravity: Vec3
    joints: dict[str, dict] = field(default_factory=dict)
    closures: list[dict] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    reader: str = ""


_CACHE: dict[tuple, tuple] = {}


def _pose(pos, quat=None, rot=None) -> np.ndarray:
    t = np.eye(4)
    if rot is not None:
        t[:3, :3] = rot
    elif quat is not None:
        r = np.zeros(9)
        import mujoco

        mujoco.mju_quat2Mat(r, np.asarray(quat, dtype=float))
        t[:3, :3] = r.reshape(3, 3)
    t[:3, 3] = pos
    return t


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _mesh_found(spec, mesh) -> bool:
    f = Path(mesh.file)
    cands = [f] if f.is_absolute() else []
    base = Path(spec.modelfiledir or ".")
    meshdir = Path(spec.meshdir or "")
    cands += [base / meshdir / f.name, base / meshdir / f, f.parent / meshdir / f.name]
    return any(c.is_file() for c in cands)



def _delete(spec, element) -> None:
    """Remove ``element`` from ``spec``: ``MjSpec.delete(element)`` in newer MuJoCo 3 releases (3.17 here),
    the element's own ``delete()`` in older ones (3.3)."""
    if hasattr(spec, "delete"):
        spec.delete(element)
    else:
        element.delete()


def _strip(col: Collector, fld: str, spec, skipped: list[str]) -> bool:
    """Drop what the dynamics do not need before MuJoCo compiles (meshes, textures, materials); False with a problem."""
    import mujoco

    ifg = int(spec.compiler.inertiafromgeom)  # 0 false, 1 true, 2 auto (from geoms unless an <inertial> is given)
    meshes = {m.name: m for m in spec.meshes}
    needed: set[str] = set()
    dropped = 0
    ok = True
    for body in spec.bodies[1:]:
        from_geoms = ifg == 1 or (ifg == 2 and not body.explicitinertial)
        moves, b = False, body
        while b is not None and b.name != "world" and not moves:
            moves = bool(b.joints) or b.first_joint() is not None
            b = b.parent
        for g in list(body.geoms):
            if g.type not in (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_HFIELD, mujoco.mjtGeom.mjGEOM_SDF):
                continue
            mesh = meshes.get(g.meshname)
            if from_geoms and moves:
                if mesh is not None and not _mesh_found(spec, mesh):
                    col.add_text(f"{fld}: body {body.name!r}", "an <inertial>, or the mesh files of its geoms (its inertia comes "
                                 "from its geoms and it moves)", f"mesh {g.meshname!r}: no file {mesh.file!r}")
                    ok = False
                needed.add(g.meshname)
                continue
            _delete(spec, g)
            dropped += 1
    unused = [m for m in spec.meshes if m.name not in needed]
    for m in unused:
        _delete(spec, m)
    for m in spec.materials:
        m.textures = [""] * len(m.textures)
    n_tex = len(spec.textures)
    for t in list(spec.textures):
        _delete(spec, t)
    for sk in list(spec.skins):
        _delete(spec, sk)
    if dropped or unused:
        skipped.append(f"{dropped} mesh geom(s) and {len(unused)} mesh asset(s) (their bodies' inertia is given, or they do not move)")
    if n_tex:
        skipped.append(f"{n_tex} texture(s)")
    return ok


def read_mjcf(col: Collector, fld: str, path: Path, base: str = "fixed", tip: str | None = None) -> MjcfRobot | None:
    """MuJoCo's compiled model of ``path`` as yourdfpy classes, or None with a problem.

    Parameters
    ----------
    col : Collector
        Gathers the problems.
    fld : str
        The field naming the file in messages.
    path : pathlib.Path
        The MJCF file (a robot, or a scene that includes it with ``<include>``).
    base : {"auto", "fixed", "planar", "floating"}, optional
        The joint between the world and the body of the world carrying ``tip``: ``auto`` as
        the file says (a ``freejoint`` floating, else fixed); ``fixed`` welds a freejoint;
        ``planar`` or ``floating`` moves a body of the world that has no joint.
    tip : str, optional
        The body the chain runs to (picks the world's body a moving base applies to).

    Returns
    -------
    MjcfRobot or None
        The tree and what else the model holds.
    """
    if path.is_dir():
        col.add(fld, "an MJCF file", f"{path} (a directory)")
        return None
    if not path.is_file():
        col.add(fld, "an existing MJCF file", f"{path} (no such file)")
        return None
    try:
        import mujoco
    except ImportError:
        col.add_text(fld, MUJOCO_EXTRA, "mujoco is not installed")
        return None
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size, base, tip)
    if key not in _CACHE:
        sub = Collector(col.source)
        _CACHE.clear()  # one file at a time: a TOML spec reads each chain's file a few times in a row
        _CACHE[key] = (_read(sub, fld, path, base, tip, mujoco), sub)
    out, sub = _CACHE[key]
    col.problems.extend(sub.problems)
    return out


def _first_line(exc: Exception) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return " ".join(lines[:2]) if lines else type(exc).__name__


def _read(col: Collector, fld: str, path: Path, base: str, tip: str | None, mujoco) -> MjcfRobot | None:
    import yourdfpy

    where = "" if col.source == str(path) else f" ({path})"
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # mujoco raises ValueError with the parser's message
        col.add_text(f"{fld}{where}", "a readable MJCF file", _first_line(exc))
        return None
    skipped: list[str] = []
    if not _strip(col, f"{fld}{where}", spec, skipped):
        return None
    try:
        m = spec.compile()
    except Exception as exc:
        col.add_text(f"{fld}{where}", "an MJCF model MuJoCo compiles", _first_line(exc))
        return None
    name = lambda obj, i: mujoco.mj_id2name(m, obj, i) or ""  # noqa: E731
    bname = [name(mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(m.nbody)]
    bname[0] = "world"
    jname = [name(mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(m.njnt)]
    notes: list[str] = []
    effort = _efforts(m, jname, skipped)
    mimic, closures = _equalities(col, f"{fld}{where}", m, bname, jname, notes, skipped, mujoco)
    links = [yourdfpy.Link(name="world")]
    joints = []
    on_world = None  # the body of the world that carries the tip (a moving base applies to it)
    if tip in bname:
        b = bname.index(tip)
        while b and m.body_parentid[b] != 0:
            b = m.body_parentid[b]
        on_world = b or None
    ok = True
    jdata: dict[str, dict] = {}
    for b in range(1, m.nbody):
        inertial = yourdfpy.Inertial(origin=_pose(m.body_ipos[b], m.body_iquat[b]), mass=float(m.body_mass[b]),
                                     inertia=np.diag(m.body_inertia[b].astype(float)))
        if m.body_gravcomp[b] != 0:
            notes.append(f"body {bname[b]!r}: gravcomp = {m.body_gravcomp[b]:g} in the MJCF (MuJoCo cancels that part of its weight); "
                         "the model keeps the full gravity, the physical load on the joints")
        parent, origin = bname[m.body_parentid[b]], _pose(m.body_pos[b], m.body_quat[b])
        adr, num = int(m.body_jntadr[b]), int(m.body_jntnum[b])
        js = list(range(adr, adr + num)) if num > 0 else []
        types = [int(m.jnt_type[j]) for j in js]
        if mujoco.mjtJoint.mjJNT_BALL in types:
            j = js[types.index(mujoco.mjtJoint.mjJNT_BALL)]
            col.add_text(f"{fld}{where}: joint {jname[j]!r}", "hinge, slide or a freejoint on a body of the world", "a ball joint")
            ok = False
            continue
        if mujoco.mjtJoint.mjJNT_FREE in types:
            j = js[0]
            if m.body_parentid[b] != 0 or num != 1:
                col.add_text(f"{fld}{where}: joint {jname[j]!r}", "a freejoint only on a body of the world (a floating base)",
                             f"a free joint on body {bname[b]!r}, inside the tree")
                ok = False
                continue
            if base == "planar" and (on_world is None or b == on_world):
                col.add_text(f"{fld}{where}: --base", "fixed or floating for a body with a freejoint", "planar")
                ok = False
                continue
            kind = "fixed" if base == "fixed" or (on_world is not None and b != on_world) else "floating"
            if kind == "fixed":
                notes.append(f"body {bname[b]!r}: its freejoint {jname[j]!r} welded to the world" + (" (--base fixed)" if base == "fixed" else ""))
            joints.append(yourdfpy.Joint(name=jname[j], type=kind, parent=parent, child=bname[b], origin=origin))
            links.append(yourdfpy.Link(name=bname[b], inertial=inertial))
            continue
        if not js:
            kind = base if base in ("planar", "floating") and b == on_world and m.body_parentid[b] == 0 else "fixed"
            joints.append(yourdfpy.Joint(name=f"{bname[b]}:{kind}", type=kind, parent=parent, child=bname[b], origin=origin,
                                         axis=np.array([0.0, 0.0, 1.0])))
            links.append(yourdfpy.Link(name=bname[b], inertial=inertial))
            continue
        if base in ("planar", "floating") and b == on_world and m.body_parentid[b] == 0:
            col.add_text(f"{fld}{where}: --base", "a body of the world without joints to put on a moving base",
                         f"body {bname[b]!r} has joint(s) {name_list([jname[j] for j in js])}")
            ok = False
            continue
        prev_pos = None
        for k, j in enumerate(js):
            pos, axis = m.jnt_pos[j].astype(float), m.jnt_axis[j].astype(float)
            ref = float(m.qpos0[m.jnt_qposadr[j]])
            step = origin @ _pose(pos) if k == 0 else _pose(pos - prev_pos)
            hinge = types[k] == mujoco.mjtJoint.mjJNT_HINGE
            # MuJoCo turns the body by qpos - qpos0 (the joint's ref): folded into the placement
            fold = _pose(np.zeros(3), rot=_axis_rotation(axis, -ref)) if hinge else _pose(-ref * axis)
            step = step @ fold
            last = k == len(js) - 1
            child = bname[b] if last and not pos.any() else f"{bname[b]}:{jname[j]}"
            lim = None
            limited = bool(m.jnt_limited[j])
            lo, hi = (float(m.jnt_range[j][0]), float(m.jnt_range[j][1])) if limited else (None, None)
            jt = ("revolute" if limited else "continuous") if hinge else "prismatic"
            lim = yourdfpy.Limit(effort=effort.get(j), velocity=None, lower=lo, upper=hi)
            mim = mimic.get(j)
            joints.append(yourdfpy.Joint(name=jname[j], type=jt, parent=parent, child=child, origin=step, axis=axis, limit=lim,
                                         mimic=mim))
            dof = int(m.jnt_dofadr[j])
            jdata[jname[j]] = {"armature": float(m.dof_armature[dof]), "damping": float(m.dof_damping[dof]),
                               "frictionloss": float(m.dof_frictionloss[dof])}
            if child != bname[b]:
                links.append(yourdfpy.Link(name=child))
            parent, prev_pos = child, pos
        if parent != bname[b]:  # back to MuJoCo's body frame
            joints.append(yourdfpy.Joint(name=f"{bname[b]}:frame", type="fixed", parent=parent, child=bname[b], origin=_pose(-prev_pos)))
        links.append(yourdfpy.Link(name=bname[b], inertial=inertial))
    if not ok:
        return None
    if m.nsensor:
        skipped.append(f"{m.nsensor} sensor(s)")
    if m.ntendon:
        skipped.append(f"{m.ntendon} tendon(s)")
    for i in range(m.nbody):
        if m.body_mocapid[i] >= 0:
            skipped.append(f"mocap body {bname[i]!r} (taken where the file places it)")
    model_name = spec.modelname or path.stem
    robot = yourdfpy.Robot(name=model_name, links=links, joints=joints)
    return MjcfRobot(robot, model_name, tuple(float(v) for v in m.opt.gravity), jdata, closures, skipped, notes,
                     f"mjcf (mujoco {mujoco.__version__})")


def _efforts(m, jname: list[str], skipped: list[str]) -> dict[int, float]:
    """The effort limit of each joint: its actuatorfrcrange, an actuator's forcerange x gear, a motor's ctrlrange x gain x gear (the smallest)."""
    import mujoco

    limits: dict[int, list[float]] = {}
    for j in range(m.njnt):
        if m.jnt_actfrclimited[j]:
            limits.setdefault(j, []).append(float(np.max(np.abs(m.jnt_actfrcrange[j]))))
    other = []
    for a in range(m.nu):
        if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            other.append(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"actuator{a}")
            continue
        j, gear = int(m.actuator_trnid[a][0]), abs(float(m.actuator_gear[a][0]))
        if m.actuator_forcelimited[a]:
            limits.setdefault(j, []).append(gear * float(np.max(np.abs(m.actuator_forcerange[a]))))
        motor = (m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
                 and m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE)
        if motor and m.actuator_ctrllimited[a]:
            limits.setdefault(j, []).append(gear * abs(float(m.actuator_gainprm[a][0])) * float(np.max(np.abs(m.actuator_ctrlrange[a]))))
    if other:
        skipped.append(f"{len(other)} actuator(s) not on one joint (tendon, site or body transmission): {name_list(other)}")
    return {j: min(v) for j, v in limits.items() if v and min(v) > 0}


def _equalities(col: Collector, fld: str, m, bname: list[str], jname: list[str], notes: list[str], skipped: list[str], mujoco):
    """Linear joint equalities as mimics (joint index -> yourdfpy.Mimic), connect/weld as closure tables; nonlinear refused."""
    import yourdfpy

    mimic: dict[int, object] = {}
    closures: list[dict] = []
    for e in range(m.neq):
        ename = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, e) or f"equality {e}"
        t, o1, o2, data = int(m.eq_type[e]), int(m.eq_obj1id[e]), int(m.eq_obj2id[e]), m.eq_data[e].astype(float)
        if not m.eq_active0[e]:
            notes.append(f"{ename}: inactive (active=\"false\"): left out")
            continue
        if t == mujoco.mjtEq.mjEQ_JOINT:
            what = f"{ename} (joint {jname[o1]!r}" + (f" = f(joint {jname[o2]!r}))" if o2 >= 0 else ")")
            if np.any(data[2:5] != 0):
                col.add_text(f"{fld}: {what}.polycoef", "a linear polycoef (a2 = a3 = a4 = 0: a mimic joint)",
                             "a nonlinear coupling " + " ".join(f"{v:g}" for v in data[:5]))
                continue
            if o2 < 0:
                col.add_text(f"{fld}: {what}", "a joint equality between two joints (a mimic joint)", "one joint held at a constant")
                continue
            # MuJoCo: q1 - q1_0 = a0 + a1 (q2 - q2_0), with qpos0 (ref) of each
            q10, q20 = float(m.qpos0[m.jnt_qposadr[o1]]), float(m.qpos0[m.jnt_qposadr[o2]])
            mimic[o1] = yourdfpy.Mimic(joint=jname[o2], multiplier=float(data[1]), offset=float(data[0] + q10 - data[1] * q20))
        elif t in (mujoco.mjtEq.mjEQ_CONNECT, mujoco.mjtEq.mjEQ_WELD):
            if m.eq_objtype[e] != mujoco.mjtObj.mjOBJ_BODY:
                col.add_text(f"{fld}: {ename}", "a connect or weld between two bodies (body1, body2)", "one given by sites")
                continue
            if o1 == 0 or o2 == 0:
                col.add_text(f"{fld}: {ename}", "a connect or weld between two bodies of the model (a closure)", "one to the world body")
                continue
            if t == mujoco.mjtEq.mjEQ_CONNECT:  # the anchor on body1 and where it is on body2 at qpos0
                closures.append({"type": "point", "a": {"link": bname[o1], "xyz": list(data[0:3])},
                                 "b": {"link": bname[o2], "xyz": list(data[3:6])}})
            else:  # body2's anchor point and frame = body1's relpose
                from impulsekit.modeling.spec.urdf import rpy_from_matrix

                rel = _pose(data[3:6], data[6:10])
                closures.append({"type": "weld", "a": {"link": bname[o1], "xyz": list(rel[:3, 3]), "rpy": list(rpy_from_matrix(rel[:3, :3]))},
                                 "b": {"link": bname[o2], "xyz": list(data[0:3])}})
        else:
            skipped.append(f"{ename} (a tendon or flex equality: not part of the model)")
    return mimic, closures


def mjcf_chains(col: Collector, fld: str, path: Path, chain_name: str, tips: list[str], names: dict[str, str] | None,
                lock: dict[str, float] | None, frame_links, base: str, base_axis: Vec3) -> tuple[list[Chain] | None, MjcfRobot | None]:
    """The chains of an MJCF file reaching ``tips``, as :func:`~impulsekit.modeling.spec.urdf.chains_from_urdf` makes them from a URDF,
    with each joint's armature, damping and frictionloss.

    Parameters
    ----------
    col : Collector
        Gathers the problems and notes.
    fld : str
        The field naming the file in messages.
    path : pathlib.Path
        The MJCF file.
    chain_name : str
        The trunk chain's name.
    tips : list of str
        Bodies the chains must reach.
    names : dict of str to str or None
        A branch name for a tip.
    lock : dict of str to float or None
        Postures of the joints off the chains (default 0, MuJoCo's qpos0 for a joint without ``ref``).
    frame_links : sequence of str
        Bodies the spec's frames name on this chain.
    base : {"fixed", "planar", "floating"}
        The joint between the world and the world's body that carries the chain.
    base_axis : Vec3
        A planar base's plane normal.

    Returns
    -------
    chains : list of Chain or None
        The chains, or None with problems.
    robot : MjcfRobot or None
        What was read (closures, skipped items, notes, reader).
    """
    from impulsekit.modeling.spec.urdf import chains_from_urdf

    tip = tips[0] if tips else next((t for t in frame_links), None)
    mj = read_mjcf(col, fld, path, base, tip)
    if mj is None:
        return None, None
    if base == "planar":
        for j in mj.robot.joints:
            if j.type == "planar":
                j.axis = np.asarray(base_axis, dtype=float)
    chs = chains_from_urdf(col, fld, path, chain_name, tips, names, lock, frame_links, "fixed", base_axis,
                           load=lambda c, f, p: mj.robot)
    if chs is None:
        return None, mj
    out = []
    for ch in chs:
        links = []
        for lk in ch.links:
            d = mj.joints.get(lk.joint.name)
            if d is not None and lk.joint.moving:
                lk = dataclasses.replace(lk, joint=dataclasses.replace(lk.joint, **d))
            links.append(lk)
        out.append(dataclasses.replace(ch, links=tuple(links)))
    return out, mj
