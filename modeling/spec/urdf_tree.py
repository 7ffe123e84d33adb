"""The kinematic tree of a URDF: the path from the root to a tip, and what hangs off it.

A URDF is a tree; a chain is one path of it, from the root link to a tip link. Every other
link is attached to a link of that path (or to the root) through a subtree of joints:

* a link attached through **fixed** joints only is welded to the path link; its mass is
  lumped into that link (composite rigid body: the masses add, the centre of mass is their
  mean, the inertias move to it by the parallel-axis theorem, all in the path link's frame);
* a **moving** joint off the path (revolute, continuous, prismatic, also planar and floating)
  is locked at a posture, 0 unless stated (a ``<mimic>`` joint at ``multiplier * q + offset``
  of the joint it follows), and what lies beyond it is lumped the same way.

Nothing is dropped: every lumped link and every locked joint is reported through
:meth:`impulsekit.modeling.spec.checks.Collector.note`. Links welded to the root do not move
(the base is fixed) and are only counted. Pinocchio's URDF reader merges fixed joints into
the parent body in the same way, and ``pinocchio.buildReducedModel`` locks joints the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impulsekit.core import portable

LOCKABLE = ("revolute", "continuous", "prismatic", "planar", "floating")


@dataclass
class Tree:
    """Children of each link (URDF joints, file order), the joint above each link, and the root.

    Parameters
    ----------
    children : dict of str to list
        For each link name, the yourdfpy joints whose parent it is, in file order (links
        without children are absent).
    parent : dict of str to object
        For each link name except the root, the yourdfpy joint above it.
    root : str
        The name of the root link (the one link that is no joint's child).
    """

    children: dict[str, list]
    parent: dict[str, object]
    root: str


def build_tree(robot) -> tuple[Tree | None, list[str]]:
    """The tree of a parsed yourdfpy robot.

    Parameters
    ----------
    robot : yourdfpy.Robot
        The parsed URDF robot (its ``joints`` and ``links``).

    Returns
    -------
    tree : Tree or None
        The tree; None if there is not exactly one root.
    roots : list of str
        The root links found (links that are no joint's child), in file order.
    """
    children: dict[str, list] = {}
    parent: dict[str, object] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
        parent[j.child] = j
    roots = [lk.name for lk in robot.links if lk.name not in parent]
    if len(roots) != 1:
        return None, roots
    return Tree(children, parent, roots[0]), roots


def path_to(tree: Tree, tip: str) -> list:
    """The URDF joints from the root out to ``tip``, root side first.

    Parameters
    ----------
    tree : Tree
        The URDF's tree.
    tip : str
        A link of the tree.

    Returns
    -------
    list
        The yourdfpy joints on the path, root side first; empty when ``tip`` is the root.
    """
    out = []
    cur = tip
    while cur in tree.parent:
        j = tree.parent[cur]
        out.append(j)
        cur = j.parent
    return out[::-1]


def leaves(tree: Tree, links: list[str]) -> list[str]:
    """The links without children, in file order.

    Parameters
    ----------
    tree : Tree
        The URDF's tree.
    links : list of str
        The link names to consider, in file order.

    Returns
    -------
    list of str
        Those of ``links`` that are no joint's parent, in the same order.
    """
    return [name for name in links if not tree.children.get(name)]


def _axis_motion(jtype: str, axis, q: float) -> np.ndarray:
    """The 4x4 motion of a joint of ``jtype`` about/along the unit ``axis`` by ``q`` (rad or m)."""
    t = np.eye(4)
    a = np.asarray(axis if axis is not None else (1.0, 0.0, 0.0), dtype=float)
    n = portable.norm(a)
    if q == 0.0 or n == 0.0:
        return t
    a = a / n
    if jtype in ("revolute", "continuous"):
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        t[:3, :3] = np.eye(3) + math.sin(q) * k + (1 - math.cos(q)) * portable.matmul(k, k)  # Rodrigues
    elif jtype == "prismatic":
        t[:3, 3] = q * a
    return t


@dataclass
class Branch:
    """The off-path links that hang from one path link: their poses in its frame and the joints locked.

    Parameters
    ----------
    link : str
        The path link they hang from.
    lumped : list of tuple of (str, ndarray)
        ``(URDF link name, 4x4 pose of that link in the path link's frame)`` for each link to
        lump into ``link``.
    locked : list of tuple of (str, float)
        ``(URDF joint name, the value it is locked at)``, rad or m, for each moving joint of
        the branch.
    mimic_on_path : list of tuple of (str, str)
        ``(mimic joint off the path, the path joint it follows)``: such a joint cannot be
        locked while its master moves.
    """

    link: str
    lumped: list[tuple[str, np.ndarray]]  # (URDF link name, 4x4 pose of that link in the path link's frame)
    locked: list[tuple[str, float]]  # (URDF joint name, the value it is locked at)
    mimic_on_path: list[tuple[str, str]]  # (mimic joint off the path, the path joint it follows)


def hanging(tree: Tree, path_links: set[str], link: str, lock: dict[str, float], on_path: set[str]) -> Branch:
    """Every link attached to ``link`` off the path, each with its pose in ``link``'s frame (moving joints locked).

    Parameters
    ----------
    tree : Tree
        The URDF's tree.
    path_links : set of str
        The links of the path (root included): subtrees starting at one of them are not
        followed.
    link : str
        The path link whose off-path subtrees are walked.
    lock : dict of str to float
        A joint name to the value to lock it at, rad or m (default 0; a mimic joint follows
        its master's locked value, ``multiplier * q + offset``).
    on_path : set of str
        The names of the path's moving joints (a mimic joint following one of them is
        reported in ``Branch.mimic_on_path``, locked at its own value).

    Returns
    -------
    Branch
        The links hanging off ``link``, breadth first, with their 4x4 poses in ``link``'s
        frame, and every moving joint met, with the value it is locked at.
    """
    br = Branch(link, [], [], [])
    values: dict[str, float] = {}
    by_name = {j.name: j for js in tree.children.values() for j in js}

    def value(j) -> float:
        if j.name in values:
            return values[j.name]
        mim = getattr(j, "mimic", None)
        if j.name in lock or mim is None or mim.joint not in by_name or mim.joint in on_path:
            v = float(lock.get(j.name, 0.0))
        else:
            v = float(mim.multiplier if mim.multiplier is not None else 1.0) * value(by_name[mim.joint]) + float(mim.offset or 0.0)
        values[j.name] = v
        return v

    stack = [(j, np.eye(4)) for j in tree.children.get(link, []) if j.child not in path_links]
    while stack:
        j, pose = stack.pop(0)
        origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        t = portable.matmul(pose, origin)
        if j.type in LOCKABLE:
            mim = getattr(j, "mimic", None)
            if mim is not None and mim.joint in on_path:
                br.mimic_on_path.append((j.name, mim.joint))
            q = value(j)
            br.locked.append((j.name, q))
            t = portable.matmul(t, _axis_motion(j.type, j.axis, q))
        br.lumped.append((j.child, t))
        stack.extend((c, t) for c in tree.children.get(j.child, []))
    return br


def composite(parts: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """One rigid body from several in one frame (composite rigid body, parallel-axis theorem).

    I = sum_i I_i + m_i (|r_i|^2 E - r_i r_i^T), r_i = c_i - c (parallel axes).

    Parameters
    ----------
    parts : list of tuple of (float, ndarray, ndarray)
        ``[(mass, com (3,), inertia about com (3, 3)), ...]``: kg, m, kg m^2, all in one frame.

    Returns
    -------
    mass : float
        The total mass, kg.
    com : ndarray, shape (3,)
        The centre of mass c, m, in the same frame (zero when the total mass is 0).
    inertia : ndarray, shape (3, 3)
        The inertia about c, kg m^2, in the same frame (symmetrised; zero when the total mass
        is 0).
    """
    total = sum(m for m, _, _ in parts)
    if total == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    c = sum(m * np.asarray(ci) for m, ci, _ in parts) / total
    inertia = np.zeros((3, 3))
    for m, ci, ii in parts:
        r = np.asarray(ci) - c
        inertia += np.asarray(ii) + m * (portable.dot(r, r) * np.eye(3) - np.outer(r, r))
    return float(total), c, 0.5 * (inertia + inertia.T)


@dataclass
class Segment:
    """An unbranched run of a URDF tree: the joints from a branching link (or the root) out to the next branching link or tip.

    Parameters
    ----------
    joints : list
        The yourdfpy joints, root side first (the first one's parent is where the segment starts).
    parent : int or None
        The index (in :func:`segments`' list) of the segment whose last link this one starts
        on; None: it starts on the root link.
    """

    joints: list
    parent: int | None

    @property
    def start(self) -> str:
        """The link the segment hangs from."""
        return self.joints[0].parent

    @property
    def end(self) -> str:
        """The segment's last link."""
        return self.joints[-1].child


def segments(tree: Tree, tips: list[str]) -> list[Segment]:
    """Split the union of the paths from the root to each tip into unbranched segments, parents first.

    A segment runs from the root or a link where the union branches out to the next such
    link or a tip at the end of a path; a tip inside a segment (on the way to another tip)
    does not end it.

    Parameters
    ----------
    tree : Tree
        The URDF's tree.
    tips : list of str
        Links of the tree (the root alone adds nothing).

    Returns
    -------
    list of Segment
        Breadth first, children in the URDF's file order, so a segment comes after its parent.
    """
    kept = {j.child for t in tips for j in path_to(tree, t)}
    kids = {link: [j for j in js if j.child in kept] for link, js in tree.children.items()}
    out: list[Segment] = []
    stack: list[tuple[str, int | None]] = [(tree.root, None)]
    while stack:
        start, parent = stack.pop(0)
        for j in kids.get(start, []):
            run = [j]
            while len(kids.get(run[-1].child, [])) == 1:
                run.append(kids[run[-1].child][0])
            out.append(Segment(run, parent))
            stack.append((run[-1].child, len(out) - 1))
    return out
