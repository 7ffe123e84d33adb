"""A serial chain from a URDF file, parsed with yourdfpy.

yourdfpy does the XML work (URDF schema, defaults, origins, inertials); this module only
walks the kinematic tree from the root along one path and converts it to spec data.
Meshes are never loaded.
"""

from __future__ import annotations

import io
import logging
import math
from pathlib import Path

import numpy as np
from impulsekit.modeling.spec.checks import MAX_LENGTH, Collector, check_bounded, check_inertia, check_mass
from impulsekit.modeling.spec.types import PART_RE, Chain, Joint, Link, Mat3, Vec3

log = logging.getLogger(__name__)


def _rpy_from_matrix(r: np.ndarray) -> tuple[float, float, float]:
    """Inverse of the URDF convention R = Rz(y) Ry(p) Rx(r)."""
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


def chain_from_urdf(col: Collector, fld: str, path: Path, chain_name: str, tip: str | None) -> Chain | None:
    """Convert the path root -> tip of a URDF tree (tip: the only leaf if not given).

    Parameters
    ----------
    col : Collector
        Gathers the problems found.
    fld : str
        The field naming the URDF in messages (e.g. ``chain[0].urdf``).
    path : pathlib.Path
        The URDF file.
    chain_name : str
        The chain's name.
    tip : str or None
        The last link of the chain; None: the tree's only leaf.

    Returns
    -------
    Chain or None
        The chain (base at the world origin, unrotated), or None when problems were collected.
    """
    robot = _load_robot(col, fld, path)
    if robot is None:
        return None
    path_joints = _path_to_tip(col, fld, robot, tip)
    if path_joints is None:
        return None
    links_by_name = {lk.name: lk for lk in robot.links}
    links = [_link(col, fld, j, links_by_name[j.child]) for j in path_joints]
    if any(lk is None for lk in links):
        return None
    return Chain(chain_name, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), tuple(links))  # type: ignore[arg-type]


def robot_name(path: Path) -> str | None:
    """The ``name`` attribute of a readable URDF's ``<robot>`` element (None if it has none).

    Parameters
    ----------
    path : pathlib.Path
        The URDF file.

    Returns
    -------
    str or None
        The robot's name.
    """
    robot = _load_robot(Collector(str(path)), "urdf", path)
    name = getattr(robot, "name", None)
    return name if isinstance(name, str) else None


def _load_robot(col: Collector, fld: str, path: Path):
    """The parsed ``yourdfpy`` robot (no meshes), or None with a problem.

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
    if path.is_dir():
        col.add(fld, "a URDF file", f"{path} (a directory)")
        return None
    if not path.is_file():
        col.add(fld, "an existing URDF file", f"{path} (no such file)")
        return None
    where = "" if col.source == str(path) else f" ({path})"
    try:
        data = path.read_bytes()
    except OSError as exc:
        col.add_text(f"{fld}{where}", "a readable URDF file", exc.strerror or type(exc).__name__)
        return None
    root = _strict_xml(col, f"{fld}{where}", data, etree)
    if root is None:
        return None
    try:
        return yourdfpy.URDF.load(
            io.BytesIO(data), build_scene_graph=False, build_collision_scene_graph=False, load_meshes=False, load_collision_meshes=False
        ).robot
    except Exception as exc:  # yourdfpy raises assorted value errors for bad attribute values
        col.add_text(f"{fld}{where}", "a readable URDF file", f"{type(exc).__name__}: {exc}".splitlines()[0])
        return None


def _strict_xml(col: Collector, fld: str, data: bytes, etree):
    """The root element of well-formed XML with a <robot name="..."> root and no DOCTYPE, or None with a problem."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False, huge_tree=False)
    try:
        tree = etree.fromstring(data, parser).getroottree()
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno else "?"
        msg = (exc.msg or str(exc)).splitlines()[0]
        col.add_text(f"{fld}: line {line}", "well-formed XML", msg)
        return None
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        col.add_text(fld, "a URDF without a DOCTYPE (entity declarations are refused: nothing is expanded)", "a DOCTYPE")
        return None
    root = tree.getroot()
    if root.tag != "robot" or root.get("name") is None:  # an empty name falls back to the file name (URDF_NAME_RULE)
        col.add_text(f"{fld}: line {root.sourceline}", "a <robot name=\"...\"> root element", f"<{root.tag}>" if root.tag != "robot" else "no name")
        return None
    return root


def _path_to_tip(col: Collector, fld: str, robot, tip: str | None) -> list | None:
    """The URDF joints from the one root link out to the tip (or the only leaf), or None with a problem."""
    children: dict[str, list] = {}
    child_links = set()
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
        child_links.add(j.child)
    roots = [lk.name for lk in robot.links if lk.name not in child_links]
    if len(roots) != 1:
        col.add(fld, "a URDF tree with one root link", f"roots {roots}")
        return None
    path_joints = []
    cur = roots[0]
    while children.get(cur):
        nxt = children[cur]
        if len(nxt) > 1:
            if tip is None:
                col.add(f"{fld}", "a serial URDF, or tip = \"link\" in the chain to choose a branch", f"link {cur!r} branches into {[j.child for j in nxt]}")
                return None
            # Keep the branch that leads to the tip.
            nxt = [j for j in nxt if _reaches(children, j.child, tip)]
            if not nxt:
                col.add(f"{fld}", f"tip {tip!r} to be a link of the URDF", "no such link")
                return None
        j = nxt[0]
        path_joints.append(j)
        cur = j.child
        if tip is not None and cur == tip:
            break
    if tip is not None and cur != tip:
        col.add(f"{fld}", f"tip {tip!r} to be a link of the URDF", "no such link")
        return None
    if not path_joints:
        col.add(fld, "a URDF with at least one joint", "none")
        return None
    return path_joints


def _link(col: Collector, fld: str, j, lk) -> Link | None:
    """A URDF joint and its child link as a spec :class:`Link`, or None with its problems."""
    jt = {"continuous": "revolute", "revolute": "revolute", "prismatic": "prismatic", "fixed": "fixed"}.get(j.type)
    jfld = f"{fld}: joint {j.name!r}"
    if jt is None:
        col.add(f"{jfld}.type", "revolute, continuous, prismatic or fixed", j.type)
        return None
    if not PART_RE.match(j.name):
        col.add(f"{jfld}.name", "a plain joint name", j.name)
        return None
    joint, ok = _joint(col, jfld, j, jt)
    lfld = f"{fld}: link {lk.name!r}"
    if not PART_RE.match(lk.name):
        col.add(f"{lfld}.name", "a plain link name", lk.name)
        return None
    inertial = _inertial(col, lfld, lk.inertial)
    if inertial is None or not ok:
        return None
    return Link(lk.name, joint, *inertial)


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
    rpy = _rpy_from_matrix(origin[:3, :3])
    axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    if not np.all(np.isfinite(axis)):
        col.add(f"{jfld}.axis", "3 finite numbers", [float(a) for a in axis])
        ok, axis = False, np.array([0.0, 0.0, 1.0])
    if jt != "fixed" and np.linalg.norm(axis) < 1e-12:
        col.add(f"{jfld}.axis", "a non-zero axis", [float(a) for a in axis])
        ok, axis = False, np.array([0.0, 0.0, 1.0])
    axis = axis / np.linalg.norm(axis) if jt != "fixed" else np.array([0.0, 0.0, 1.0])
    lower, upper = -math.inf, math.inf
    if j.type in ("revolute", "prismatic") and j.limit is not None:
        if j.limit.lower is not None and j.limit.upper is not None and j.limit.lower < j.limit.upper:
            lower, upper = float(j.limit.lower), float(j.limit.upper)
    effort, velocity = _effort_velocity(col, jfld, j) if jt != "fixed" else (math.inf, math.inf)
    return Joint(j.name, jt, tuple(float(a) for a in axis), xyz, rpy, lower, upper, effort, velocity), ok  # type: ignore[arg-type]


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


def _inertial(col: Collector, lfld: str, inertial) -> tuple[float, Vec3, Mat3] | None:
    """Mass, centre of mass and inertia in the link frame (zero for no <inertial>), or None with a problem."""
    if inertial is None:
        return 0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3  # type: ignore[return-value]
    mass = float(inertial.mass) if inertial.mass is not None else float("nan")
    if not check_mass(col, f"{lfld}.inertial.mass", mass, "a positive finite mass in kg (omit <inertial> for a massless frame)"):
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
    i_link = rot @ i_local @ rot.T
    com = tuple(_clean(v) for v in o[:3, 3])
    inertia = tuple(tuple(_clean(v) for v in row) for row in i_link)
    check_inertia(col, f"{lfld}.inertial.inertia", inertia, mass)  # type: ignore[arg-type]
    return mass, com, inertia  # type: ignore[return-value]


def _reaches(children: dict[str, list], start: str, tip: str) -> bool:
    stack = [start]
    while stack:
        cur = stack.pop()
        if cur == tip:
            return True
        stack.extend(j.child for j in children.get(cur, []))
    return False
