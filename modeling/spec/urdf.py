"""A serial chain from a URDF file, parsed with yourdfpy.

yourdfpy does the XML work (URDF schema, defaults, origins, inertials); this module walks
the kinematic tree from the root to the tip link (given, or the only leaf) and converts that
path to spec data. What hangs off the path is lumped into the path's links, moving joints
locked (:mod:`~impulsekit.modeling.spec.urdf_tree`), and said in a note. URDF names are kept
as given (any string without control characters). Limits follow the URDF specification
(lower and upper default to 0; a joint with ``lower = upper`` has no usable range and is
said so); a ``<mimic>`` joint on the path that follows a joint of the path is a dependent
joint (:class:`~impulsekit.modeling.spec.types.Mimic`, solved from the joint it follows), one
off the path is locked at ``multiplier * q + offset`` of its locked master. A ``planar`` or
``floating`` joint on the path, or a moving base under the root link (``base``), is expanded
into its components (:mod:`~impulsekit.modeling.spec.bases`). Meshes are never loaded.
"""

from __future__ import annotations

import dataclasses
import io
import logging
import math
import re
from pathlib import Path

import numpy as np

from impulsekit.core import portable
from impulsekit.modeling.spec.bases import check_base_bodies, expand_links, unit
from impulsekit.modeling.spec.checks import MAX_LENGTH, Collector, check_bounded, check_inertia, check_mass, name_list
from impulsekit.modeling.spec.types import Chain, Joint, Link, Mat3, Mimic, Vec3
from impulsekit.modeling.spec.urdf_tree import Tree, build_tree, composite, hanging, leaves, path_to, segments
from impulsekit.modeling.spec.urdf_xml import declare_foreign_prefixes, drop_foreign, is_tree, strict_xml

log = logging.getLogger(__name__)


def rpy_from_matrix(r: np.ndarray) -> tuple[float, float, float]:
    """Inverse of the URDF convention R = Rz(y) Ry(p) Rx(r) (the URDF and MJCF readers share it).

    Parameters
    ----------
    r : ndarray, shape (3, 3)
        A rotation matrix.

    Returns
    -------
    tuple of float
        ``(roll, pitch, yaw)``, rad (yaw 0 at pitch = +-90 deg).
    """
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    if abs(math.cos(pitch)) < 1e-12:
        roll = math.atan2(-r[1, 2], r[1, 1])
        yaw = 0.0
    else:
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
    return (_clean(roll), _clean(pitch), _clean(yaw))


def _clean(v: float) -> float:
    v = float(v)
    return 0.0 if abs(v) < 1e-15 else v


def chain_from_urdf(
    col: Collector, fld: str, path: Path, chain_name: str, tip: str | None, lock: dict[str, float] | None = None,
    base: str = "fixed", base_axis: Vec3 = (0.0, 0.0, 1.0), load=None,
) -> Chain | None:
    """Convert the path root -> tip of a URDF tree (tip: the only leaf if not given) to a :class:`Chain`.

    Links off the path are lumped into the path link they hang from, through fixed joints or
    through moving joints locked at ``lock[joint]`` (default 0) (:mod:`~impulsekit.modeling.spec.urdf_tree`);
    each lumping and locking is recorded with ``col.note``.

    Parameters
    ----------
    col : Collector
        Gathers the problems found (and the notes).
    fld : str
        The field naming the URDF in messages (e.g. ``chain[0].urdf``).
    path : pathlib.Path
        The URDF file.
    chain_name : str
        The chain's name.
    tip : str or None
        The last link of the chain; None: the tree's only leaf.
    lock : dict of str to float, optional
        Postures of the moving joints off the path, rad or m (default 0 each).
    base : {"fixed", "planar", "floating"}, optional
        The joint between the world and the root link (:mod:`~impulsekit.modeling.spec.bases`):
        ``fixed`` (default) keeps the root in place; otherwise the root link, with everything
        welded to it or locked on it, is the chain's first body, moved by a base joint named
        after the type (``floating.x`` ... ``floating.roll``; ``planar.x``, ``planar.y``, ``planar.yaw``).
    base_axis : Vec3, optional
        The normal of a planar base's plane, in the base frame.
    load : callable, optional
        ``load(col, fld, path)`` -> the robot in yourdfpy's classes, or None with a problem
        (default: the URDF file read by yourdfpy; :mod:`~impulsekit.modeling.spec.mjcf` gives
        MuJoCo's compiled model in the same form).

    Returns
    -------
    Chain or None
        The chain (base at the world origin, unrotated), or None when problems were collected.
    """
    robot = (load or _load_robot)(col, fld, path)
    if robot is None:
        return None
    tree, roots = build_tree(robot)
    if tree is None:
        col.add(fld, "a URDF tree with one root link", f"roots {roots}")
        return None
    path_joints = _path_to_tip(col, fld, tree, [lk.name for lk in robot.links], tip)
    if path_joints is None:
        return None
    links_by_name = {lk.name: lk for lk in robot.links}
    mimics = _path_mimics(col, fld, tree, path_joints, chain_name)
    links = [_link(col, fld, j, links_by_name[j.child], (mimics or {}).get(j.name)) for j in path_joints]
    if base != "fixed":  # the root link is the first body, on a moving base joint
        links.insert(0, _root_link(col, fld, links_by_name[tree.root], base, base_axis))
    if any(lk is None for lk in links) or mimics is None:
        return None
    first_note = len(col.notes)
    path_links = {tree.root} | {j.child for j in path_joints}
    on_path = {j.name for j in path_joints if j.type != "fixed"}
    _check_lock(col, fld, tree, lock or {}, on_path)
    links = _lump_branches(col, fld, tree, links, links_by_name, lock or {}, path_links, on_path, moving_root=base != "fixed")  # type: ignore[arg-type]
    ok = links is not None and check_base_bodies(col, fld, links)
    if fld.startswith("chain["):  # a TOML spec may hold several chains: say which one
        col.notes[first_note:] = [f"chain {chain_name!r}: {n}" for n in col.notes[first_note:]]
    if not ok:
        return None
    return Chain(chain_name, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), expand_links(links))


def _root_link(col: Collector, fld: str, root, base: str, axis: Vec3) -> Link | None:
    """The URDF root link as the first body of a chain on a moving base joint named after ``base`` (at the world origin)."""
    lfld = f"{fld}: link {root.name!r}"
    if not _good_name(col, f"{lfld}.name", root.name, "link"):
        return None
    inertial = _inertial(col, lfld, root.inertial)
    if inertial is None:
        return None
    return Link(root.name, Joint(base, base, unit(axis), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), *inertial)  # type: ignore[arg-type]


def chains_from_urdf(
    col: Collector, fld: str, path: Path, chain_name: str, tips: list[str], names: dict[str, str] | None = None,
    lock: dict[str, float] | None = None, frame_links: list[str] | tuple[str, ...] = (),
    base: str = "fixed", base_axis: Vec3 = (0.0, 0.0, 1.0), load=None,
) -> list[Chain] | None:
    """The chains that reach every tip of a URDF tree: one serial chain, or a trunk and branches based on one another.

    The union of the paths from the root to each tip is split into unbranched segments
    (:func:`~impulsekit.modeling.spec.urdf_tree.segments`); each becomes a chain based on the
    last link of the one it hangs from (``Chain.base_chain``), so the trunk's joints move every
    branch. Everything off the union is lumped or locked as for one chain, and a note says
    how the tree was split.

    Parameters
    ----------
    col : Collector
        Gathers the problems found (and the notes).
    fld : str
        The field naming the URDF in messages (e.g. ``chain[0].urdf``).
    path : pathlib.Path
        The URDF file.
    chain_name : str
        The name of the chain that starts at the root (the trunk; every chain when the root
        itself branches is named by the rule below).
    tips : list of str
        Links of the URDF the chains must reach (a tip on the way to another adds nothing);
        empty: the only leaf of a serial URDF.
    names : dict of str to str, optional
        A branch name for a tip (``{name: tip}``); a branch without one is named
        ``<chain_name>_<its last link>`` (characters other than letters, digits, _ and -
        replaced by _).
    lock : dict of str to float, optional
        Postures of the moving joints off the chains, rad or m (default 0 each).
    frame_links : sequence of str, optional
        Links the spec's contact and closure frames name on this chain: tips too (those not
        in the URDF are left for the frame checks to report).
    base, base_axis : optional
        The joint between the world and the root link and a planar base's plane normal, as
        for :func:`chain_from_urdf`; a moving base is supported on one serial chain (a tree
        on a moving base is refused with one line).
    load : callable, optional
        Reads the robot, as for :func:`chain_from_urdf`.

    Returns
    -------
    list of Chain or None
        Parents first (base at the world origin, unrotated, for those on the root); None when
        problems were collected.
    """
    robot = (load or _load_robot)(col, fld, path)
    if robot is None:
        return None
    tree, _ = build_tree(robot)
    by_name = {lk.name: lk for lk in robot.links}
    if tree is not None and not tips and len(leaves(tree, list(by_name))) == 1:
        tips = leaves(tree, list(by_name))  # a serial URDF runs out to its leaf, as without frames
    wanted = list(tips) + [t for t in frame_links if t in by_name]
    segs = segments(tree, wanted) if tree is not None and all(t in by_name for t in tips) else []
    if len(segs) <= 1:  # one path (or a problem chain_from_urdf reports): a serial chain out to the farthest tip
        tip = segs[0].end if segs and len(wanted) > 1 else (tips[0] if tips else wanted[0] if wanted else None)
        ch = chain_from_urdf(col, fld, path, chain_name, tip, lock, base, base_axis, load)
        return None if ch is None else [ch]
    assert tree is not None
    if base != "fixed":
        col.add_text(f"{fld}.base.type", "a fixed base for a URDF tree (a moving base is supported on one serial chain: "
                     "choose tips that give one path, or base the branches on a TOML chain)", repr(base))
        return None
    union = [j for sg in segs for j in sg.joints]
    mimic = next((j for j in union if getattr(j, "mimic", None) is not None and j.type != "fixed"), None)
    if mimic is not None:  # a mimic joint's master may sit on another chain of the split: not supported yet
        col.add_text(f"{fld}: joint {mimic.name!r}.mimic", "no <mimic> joint on a URDF tree's chains (a dependent joint is "
                     "supported on one serial chain: choose tips that give one path, or write the chains in TOML)",
                     f"it follows {mimic.mimic.joint!r}")
        return None
    path_links = {tree.root} | {j.child for j in union}
    on_path = {j.name for j in union if j.type != "fixed"}
    _check_lock(col, fld, tree, lock or {}, on_path)
    seg_names = _segment_names(chain_name, segs, names or {})
    split_note = len(col.notes)  # the split is said first, then what each chain lumped
    chains: list[Chain] = []
    for k, sg in enumerate(segs):
        links = [_link(col, fld, j, by_name[j.child]) for j in sg.joints]
        if any(lk is None for lk in links):
            continue
        moved, up = False, sg.parent
        while up is not None and not moved:
            moved, up = any(j.type != "fixed" for j in segs[up].joints), segs[up].parent
        first_note = len(col.notes)
        lumped = _lump_branches(col, fld, tree, links, by_name, lock or {}, path_links, on_path, root=sg.parent is None, moved=moved)  # type: ignore[arg-type]
        col.notes[first_note:] = [f"chain {seg_names[k]!r}: {n}" for n in col.notes[first_note:]]
        if lumped is not None:
            base = ("", "") if sg.parent is None else (seg_names[sg.parent], segs[sg.parent].end)
            chains.append(Chain(seg_names[k], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), tuple(lumped), *base))
    col.notes.insert(split_note, f"chain {chain_name!r}: the URDF tree out to {name_list(list(dict.fromkeys(wanted)), 8)} derives as {len(segs)} chains: " + "; ".join(
        f"{seg_names[k]!r} {sg.start!r} -> {sg.end!r} ({sum(j.type != 'fixed' for j in sg.joints)} moving joints"
        + (f", on {seg_names[sg.parent]!r})" if sg.parent is not None else ")") for k, sg in enumerate(segs)))
    return chains if len(chains) == len(segs) else None


def _segment_names(chain_name: str, segs: list, names: dict[str, str]) -> list[str]:
    """The trunk keeps ``chain_name``; a branch takes the name given to a tip on it, else ``<chain_name>_<last link>``."""
    by_tip = {tip: name for name, tip in names.items()}
    out: list[str] = []
    trunk = sum(sg.parent is None for sg in segs) == 1
    for sg in segs:
        given = next((by_tip[j.child] for j in sg.joints if j.child in by_tip), None)
        if given is None and trunk and sg.parent is None:
            given = chain_name
        name = given or f"{chain_name}_" + re.sub(r"[^A-Za-z0-9_\-]", "_", sg.end)
        while name in out:
            name += "_"
        out.append(name)
    return out


def robot_name(path: Path, load=None) -> str | None:
    """The ``name`` attribute of a readable URDF's ``<robot>`` element (None if it has none).

    Parameters
    ----------
    path : pathlib.Path
        The URDF file.
    load : callable, optional
        Reads the robot (as for :func:`chain_from_urdf`; default the URDF file itself).

    Returns
    -------
    str or None
        The robot's name.
    """
    robot = (load or _load_robot)(Collector(str(path)), "urdf", path)
    name = getattr(robot, "name", None)
    return name if isinstance(name, str) else None


def xacro_loader(args: dict[str, str] | None = None, package_paths: dict | None = None):
    """A ``load`` for :func:`chain_from_urdf` that expands a ``.xacro`` file first (:mod:`~impulsekit.modeling.spec.xacro_expand`).

    Parameters
    ----------
    args : dict of str to str, optional
        The xacro arguments (``--xacro-arg name:=value``).
    package_paths : dict of str to path, optional
        Package folders for ``$(find pkg)``.

    Returns
    -------
    callable
        ``load(col, fld, path)`` -> the robot, or None with a problem.
    """
    from impulsekit.modeling.spec.xacro_expand import expand_xacro

    def load(col: Collector, fld: str, path: Path):
        text = expand_xacro(col, "xacro", path, args, package_paths)
        if text is None:
            return None
        robot = _load_robot(col, fld, path, text)
        if robot is not None:
            from importlib.metadata import version

            col.readers.insert(len(col.readers) - 1, f"xacro {version('xacro')}")
        return robot

    return load


def _load_robot(col: Collector, fld: str, path: Path, text: bytes | None = None):
    """The parsed ``yourdfpy`` robot (no meshes), or None with a problem (``text``: the URDF already read, e.g. expanded from xacro).

    The XML is parsed strictly here first: yourdfpy falls back to lxml's "recover" mode on
    any XML error, which turns a file cut short or a tag left open into a different robot.
    A DOCTYPE is refused outright (no entity is ever expanded, no DTD or network loaded).
    """
    try:
        import yourdfpy
        from lxml import etree
    except ImportError:  # pragma: no cover - it is a dependency
        col.add(fld, "yourdfpy installed to read URDF", "not installed")
        return None
    if text is None and path.is_dir():
        col.add(fld, "a URDF file", f"{path} (a directory)")
        return None
    if text is None and not path.is_file():
        col.add(fld, "an existing URDF file", f"{path} (no such file)")
        return None
    where = "" if col.source == str(path) else f" ({path})"
    try:
        data = path.read_bytes() if text is None else text
    except OSError as exc:
        col.add_text(f"{fld}{where}", "a readable URDF file", exc.strerror or type(exc).__name__)
        return None
    data, foreign = declare_foreign_prefixes(data)
    root = strict_xml(col, f"{fld}{where}", data, etree)
    if root is None:
        return None
    data = drop_foreign(col, root, foreign, etree) or data
    if not is_tree(col, f"{fld}{where}", root):
        return None
    try:
        robot = yourdfpy.URDF.load(
            io.BytesIO(data), build_scene_graph=False, build_collision_scene_graph=False, load_meshes=False, load_collision_meshes=False
        ).robot
    except Exception as exc:  # yourdfpy raises assorted value errors for bad attribute values
        col.add_text(f"{fld}{where}", "a readable URDF file", f"{type(exc).__name__}: {exc}".splitlines()[0])
        return None
    if any(j.type != "fixed" for j in robot.joints) and all(lk.inertial is None for lk in robot.links):
        # a kinematics-only description (visual and collision only): no dynamics to derive
        col.add_text(f"{fld}{where}", "an <inertial> (mass and inertia) on every moving link", "no <inertial> on any link of the file")
        return None
    from importlib.metadata import version

    col.readers.append(f"urdf (yourdfpy {version('yourdfpy')})")
    return robot


def _path_to_tip(col: Collector, fld: str, tree: Tree, names: list[str], tip: str | None) -> list | None:
    """The URDF joints from the root out to the tip (or the only leaf), or None with a problem."""
    if tip is None:
        ends = leaves(tree, names)
        if len(ends) > 1:
            shown = ", ".join(ends[:8]) + (f", ... ({len(ends) - 8} more)" if len(ends) > 8 else "")
            col.add_text(fld, "a serial URDF, or a tip link to choose the branch (--tip or --contact-link; tip = \"link\" in a chain)",
                         f"a tree with {len(ends)} leaf links: {shown}")
            return None
        tip = ends[0] if ends else tree.root
    if tip not in names:
        col.add(fld, "a link of the URDF: " + name_list(names, 12), tip)
        return None
    path_joints = path_to(tree, tip)
    if not path_joints:
        col.add(fld, f"a URDF with at least one joint between the root {tree.root!r} and the tip", "none")
        return None
    return path_joints


def _path_mimics(col: Collector, fld: str, tree: Tree, path_joints: list, chain: str) -> dict[str, Mimic] | None:
    """The ``<mimic>`` of each moving joint of the path, following a joint of the path (a dependent joint); None with a problem.

    URDF defaults: multiplier 1, offset 0. Refused: a mimic of a missing, fixed or off-path
    joint (the joint it follows would be locked while this one moves), or of itself.
    """
    joints = {j.name: j for js in tree.children.values() for j in js}
    on_path = {j.name for j in path_joints}
    out: dict[str, Mimic] = {}
    ok = True
    for j in path_joints:
        mim = getattr(j, "mimic", None)
        if mim is None or j.type == "fixed":
            continue
        jf, master = f"{fld}: joint {j.name!r}.mimic.joint", joints.get(mim.joint)
        problem = None
        if master is None:
            problem = ("a joint of the URDF to follow", f"{mim.joint!r} (no such joint)")
        elif master.name == j.name:
            problem = ("another joint than itself to follow", repr(mim.joint))
        elif master.type == "fixed":
            problem = ("a moving joint to follow (a fixed joint has no coordinate)", f"{mim.joint!r} (a fixed joint)")
        elif master.name not in on_path:
            problem = ("a joint between the root and the tip to follow (the joints off the chain are locked; "
                       "choose a tip beyond the joint it follows)", f"{mim.joint!r}, a joint off the chain")
        if problem is not None:
            col.add_text(jf, *problem)
            ok = False
            continue
        k = float(mim.multiplier) if mim.multiplier is not None else 1.0
        off = float(mim.offset) if mim.offset is not None else 0.0
        if not (math.isfinite(k) and math.isfinite(off)):
            col.add(f"{fld}: joint {j.name!r}.mimic", "a finite multiplier and offset", [k, off])
            ok = False
            continue
        out[j.name] = Mimic(f"{chain}/{master.name}", k, off)
    return out if ok else None


def _check_lock(col: Collector, fld: str, tree: Tree, lock: dict, on_path: set[str]) -> None:
    """``lock`` names joints of the URDF off the chains' paths."""
    known = {j.name for js in tree.children.values() for j in js}
    for name in sorted(set(lock) - known):
        col.add(f"{fld}.lock.{name}", "a joint of the URDF", "no such joint")
    for name in sorted(set(lock) & on_path):
        col.add(f"{fld}.lock.{name}", "a joint off the chain's path (a joint of the chain moves)", "a joint of the chain")


def _lump_branches(col: Collector, fld: str, tree: Tree, links: list[Link], by_name: dict, lock: dict, path_links: set[str],
                   on_path: set[str], root: bool = True, moved: bool = False, moving_root: bool = False) -> list[Link] | None:
    """Each chain link with every link hanging from it off ``path_links`` lumped in (moving joints locked); None with a problem.

    ``root``: the chain starts at the URDF's root (what hangs from the root is counted too);
    ``moved``: a moving joint is inboard of the chain's first link (a branch of a tree);
    ``moving_root``: ``links[0]`` is the root link on a moving base joint, so what hangs from
    the root is lumped into it, not counted as fixed.
    """
    out: list[Link] = []
    ok = True
    # the root and the chain links before the first moving joint do not move (the base is fixed):
    # what hangs from them is counted, not lumped (nor checked: it enters no equation)
    static = {"links": 0, "locked": 0}
    holders = ([(tree.root, "fixed")] if root and not moving_root else []) + [(lk.name, lk.joint.type) for lk in links]
    for holder, jtype in holders:
        moved = moved or jtype != "fixed"
        br = hanging(tree, path_links, holder, lock, on_path)
        for mj, master in br.mimic_on_path:
            col.add_text(f"{fld}: joint {mj!r}.mimic", "no <mimic> joint off the chain that follows a joint of the chain "
                         "(it cannot be locked while its master moves, and a moving branch off the chain needs a tree: "
                         "choose a tip beyond it, or lock its master in a TOML chain)",
                         f"it follows {master!r}")
            ok = False
        if not moved:
            static["links"] += len(br.lumped)
            static["locked"] += len(br.locked)
            if holder == tree.root:
                continue
            out.append(links[len(out)])
            continue
        lk = links[len(out)]
        parts = [(lk.mass, np.asarray(lk.com, dtype=float), np.asarray(lk.inertia, dtype=float))]
        for name, pose in br.lumped:
            inertial = _inertial(col, f"{fld}: link {name!r}", by_name[name].inertial)
            if inertial is None:
                ok = False
                continue
            m, c, i = inertial
            rot = pose[:3, :3]
            parts.append((m, portable.matmul(rot, c) + pose[:3, 3], portable.chain(rot, i, rot.T)))
        if br.lumped:
            _note_lumped(col, lk.name, br, sum(p[0] for p in parts[1:]))
        mass, com, inertia = composite(parts)
        out.append(Link(lk.name, lk.joint, mass, tuple(_clean(v) for v in com), tuple(tuple(_clean(v) for v in r) for r in inertia)))  # type: ignore[arg-type]
    if static["links"]:
        col.note(f"{_count(static['links'], 'link')} attached to the fixed base (the root {tree.root!r} and the links before the first moving joint) "
                 "do not move: not part of the model" + (f" ({_count(static['locked'], 'joint')} among them locked at 0)" if static["locked"] else ""))
    return out if ok else None


def _count(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


def _note_lumped(col: Collector, link: str, br, mass: float) -> None:
    text = f"link {link!r}: lumped {_count(len(br.lumped), 'attached link')} ({mass:.6g} kg): {name_list([n for n, _ in br.lumped])}"
    if br.locked:
        text += f"; locked {_count(len(br.locked), 'joint')} off the chain: " + name_list([f"{n} = {v:g}" for n, v in br.locked])
    col.note(text)


def _link(col: Collector, fld: str, j, lk, mimic: Mimic | None = None) -> Link | None:
    """A URDF joint (following ``mimic``, if given) and its child link as a spec :class:`Link`, or None with its problems."""
    jt = {"continuous": "revolute", "revolute": "revolute", "prismatic": "prismatic", "fixed": "fixed",
          "planar": "planar", "floating": "floating"}.get(j.type)
    jfld = f"{fld}: joint {j.name!r}"
    if jt is None:
        col.add(f"{jfld}.type", "revolute, continuous, prismatic, fixed, planar or floating", j.type)
        return None
    if not _good_name(col, f"{jfld}.name", j.name, "joint"):
        return None
    joint, ok = _joint(col, jfld, j, jt)
    joint = dataclasses.replace(joint, mimic=mimic)
    lfld = f"{fld}: link {lk.name!r}"
    if not _good_name(col, f"{lfld}.name", lk.name, "link"):
        return None
    inertial = _inertial(col, lfld, lk.inertial)
    if inertial is None or not ok:
        return None
    return Link(lk.name, joint, *inertial)


def _good_name(col: Collector, fld: str, name: str, what: str) -> bool:
    """Any URDF name is kept as given (dots, slashes, spaces...) except an empty one or one with control characters."""
    if not name or any(ord(ch) < 32 or ord(ch) == 127 for ch in name):
        col.add(fld, f"a {what} name without control characters", name)
        return False
    return True


def _joint(col: Collector, jfld: str, j, jt: str) -> tuple[Joint, bool]:
    """The spec joint (origin as xyz/rpy, unit axis, limits); False beside it if the axis is zero."""
    origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
    ok = True
    if not np.all(np.isfinite(origin)):
        col.add_text(f"{jfld}.origin", "finite xyz and rpy", "nan or inf in the <origin>")
        ok, origin = False, np.eye(4)
    elif not check_bounded(col, f"{jfld}.origin.xyz", origin[:3, 3], MAX_LENGTH, "coordinates in m", "MAX_LENGTH"):
        ok, origin = False, np.eye(4)
    xyz = tuple(_clean(v) for v in origin[:3, 3])
    rpy = rpy_from_matrix(origin[:3, :3])
    axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    if not np.all(np.isfinite(axis)):
        col.add(f"{jfld}.axis", "3 finite numbers", [float(a) for a in axis])
        ok, axis = False, np.array([0.0, 0.0, 1.0])
    if jt != "fixed" and portable.norm(axis) < 1e-12:
        col.add(f"{jfld}.axis", "a non-zero axis", [float(a) for a in axis])
        ok, axis = False, np.array([0.0, 0.0, 1.0])
    axis = axis / portable.norm(axis) if jt != "fixed" else np.array([0.0, 0.0, 1.0])
    lower, upper = _range(col, jfld, j)
    effort, velocity = _effort_velocity(col, jfld, j) if jt != "fixed" else (math.inf, math.inf)
    return Joint(j.name, jt, tuple(float(a) for a in axis), xyz, rpy, lower, upper, effort, velocity), ok  # type: ignore[arg-type]


def _range(col: Collector, jfld: str, j) -> tuple[float, float]:
    """``<limit lower= upper=>`` of a revolute or prismatic joint, with the URDF specification's defaults (0 each).

    A continuous joint has no range. A joint whose range is empty (``lower = upper``: both
    missing, or written as 0) has no usable range: it is kept unlimited and said so in a note;
    ``lower > upper`` is a problem.
    """
    if j.type not in ("revolute", "prismatic"):
        return -math.inf, math.inf
    lim = j.limit
    lower = float(lim.lower) if lim is not None and lim.lower is not None else 0.0
    upper = float(lim.upper) if lim is not None and lim.upper is not None else 0.0
    if lower < upper:
        return lower, upper
    if lower > upper:
        col.add(f"{jfld}.limit", "lower <= upper", [lower, upper])
        return -math.inf, math.inf
    how = "no <limit>" if lim is None else "lower = upper = " + f"{lower:g}" + (" (missing: the URDF default 0)" if lim.lower is None or lim.upper is None else "")
    col.note(f"joint {j.name!r}: no usable range ({how}): treated as unlimited")
    return -math.inf, math.inf


def _effort_velocity(col: Collector, jfld: str, j) -> tuple[float, float]:
    """``<limit effort= velocity=>`` of a moving joint (inf when absent; URDF's 0 is read as not given)."""
    out = []
    for key in ("effort", "velocity"):
        v = getattr(j.limit, key, None) if j.limit is not None else None
        if v is None or float(v) == 0.0:
            out.append(math.inf)
        elif not float(v) > 0:
            col.add(f"{jfld}.limit.{key}", f"a positive {key} limit", v)
            out.append(math.inf)
        else:
            out.append(float(v))
    return out[0], out[1]


TINY_INERTIA = 1e-5
"""kg m^2: a link of mass 0 whose inertia is at most this (a placeholder such as Bolt's foot,
5.7e-7) is read as massless, with a notice; a larger one is refused (a mass was forgotten)."""


def _tiny_massless_inertia(col: Collector, lfld: str, inertial) -> bool:
    """Whether a mass-0 link's inertia is a tiny placeholder of a rigid body's shape (noted: the
    link is read as massless); False leaves the inertia to :func:`check_inertia` (refused)."""
    i = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)), dtype=float)
    if not np.all(np.isfinite(i)) or not np.any(i != 0.0) or float(np.max(np.abs(i))) > TINY_INERTIA:
        return False
    probe = Collector(col.source)
    check_inertia(probe, f"{lfld}.inertial.inertia", tuple(tuple(float(v) for v in r) for r in i), 1.0)  # a rigid body's shape
    if probe.problems:  # e.g. the triangle inequality broken: refused as before
        return False
    col.note(f"{lfld}: mass 0 with an inertia of at most {float(np.max(np.abs(i))):.2g} kg m^2 (<= {TINY_INERTIA:g}): "
             "read as massless, its inertia dropped")
    return True


def _inertial(col: Collector, lfld: str, inertial) -> tuple[float, Vec3, Mat3] | None:
    """Mass, centre of mass and inertia in the link frame (zero for no <inertial>), or None with a problem."""
    if inertial is None:
        return 0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3  # type: ignore[return-value]
    mass = float(inertial.mass) if inertial.mass is not None else float("nan")
    # mass 0 (with zero inertia, checked below) is how most URDFs write a massless frame
    if mass == 0.0 and _tiny_massless_inertia(col, lfld, inertial):
        return 0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3  # type: ignore[return-value]
    if mass != 0.0 and not check_mass(col, f"{lfld}.inertial.mass", mass, "a non-negative finite mass in kg (0 for a massless frame)"):
        return None
    o = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
    if not np.all(np.isfinite(o)):
        col.add_text(f"{lfld}.inertial.origin", "finite xyz and rpy", "nan or inf in the <origin>")
        return None
    if not check_bounded(col, f"{lfld}.inertial.origin.xyz", o[:3, 3], MAX_LENGTH, "coordinates in m", "MAX_LENGTH"):
        return None
    i_local = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)), dtype=float)
    if not np.all(np.isfinite(i_local)):
        col.add(f"{lfld}.inertial.inertia", "finite numbers", [[float(v) for v in r] for r in i_local])
        return None
    # URDF gives the inertia in the <inertial> origin's frame; the spec keeps it in the link frame.
    rot = o[:3, :3]
    i_link = portable.chain(rot, i_local, rot.T)
    com = tuple(_clean(v) for v in o[:3, 3])
    inertia = tuple(tuple(_clean(v) for v in row) for row in i_link)
    check_inertia(col, f"{lfld}.inertial.inertia", inertia, mass)  # type: ignore[arg-type]
    return mass, com, inertia  # type: ignore[return-value]
