"""Checks on spec data, and the collector that gathers every problem of a file at once.

Physics, not only types (cf. drake ``RotationalInertia::IsPhysicallyValid``): a positive
finite mass, an inertia that is positive semi-definite and satisfies the triangle inequality
(a point mass, zero moments, and a slender rod, one zero moment, are physical),
joint axes and gravity in the plane of a planar model; and the references between parts:
unique link and joint names in a chain, frames that name an existing chain and link.
Physical plausibility bounds (``MAX_LENGTH``, ``MIN_MASS``, ``MAX_MASS``, ``MAX_INERTIA``, ``MAX_GRAVITY``)
are generous enough for every real robot (and a crane) and catch what a typo or an export in
the wrong unit produces: a joint offset of 1e308 m would derive and give NaN impulses.
Nothing here reads a file; :mod:`~impulsekit.modeling.spec.parse` and
:mod:`~impulsekit.modeling.spec.urdf` call these as they convert.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from impulsekit.core.angles import rpy_matrix
from impulsekit.core.errors import Problem, SpecError
from impulsekit.modeling.spec.types import Chain, Frame, Mat3, Vec3

MAX_LENGTH = 100.0
"""Largest coordinate of a position in a spec (joint origin, centre of mass, base, contact and
closure frames), m: a length of more than 100 m is an error in the unit, not an arm."""

MAX_MASS = 1e5
"""Largest link mass, kg (100 t)."""

MIN_GYRATION = 1e-9
"""Smallest radius of gyration, m, of the mass a tip revolute joint turns about its axis
(:func:`check_moved_mass`): below it the joint moves no inertia."""

MIN_MASS = 1e-9
"""Smallest positive link mass, kg (a microgram): a smaller one is an error in the unit, and a
subnormal one (1e-320) derives to NaN. A URDF's massless frame is written as mass 0."""

MAX_INERTIA = 1e9
"""Largest principal moment of inertia of a link about its centre of mass, kg m^2 (100 t at 100 m)."""

MAX_GRAVITY = 1e3
"""Largest gravity component, m/s^2 (about 100 g)."""


class Collector:
    """Collects problems for one file.

    Parameters
    ----------
    source : str
        The file's name, the ``source`` of every problem.
    """

    def __init__(self, source: str):
        self.source = source
        self.problems: list[Problem] = []
        self.notes: list[str] = []
        self.readers: list[str] = []  # which reader read each description file (ArmSpec.reader)
        self.skipped: list[str] = []  # what a description holds that the model does not use (ArmSpec.skipped)

    def note(self, text: str) -> None:
        """Record what the reading did that is not a problem (a lumped link, a locked joint).

        Derive reports these notes.

        Parameters
        ----------
        text : str
            One line saying what was done.
        """
        self.notes.append(text)

    def add(self, fld: str, expected: str, got: Any) -> None:
        """Record that field ``fld`` should hold ``expected`` but holds the value ``got``.

        Parameters
        ----------
        fld : str
            The field (e.g. ``chain[0].link[2].mass``).
        expected : str
            What it should hold, in words.
        got : object
            The value found; quoted in the message (``nothing`` for None, ``a table`` for a dict,
            the length of a long list).
        """
        self.problems.append(Problem(self.source, fld, expected, _show(got)))

    def add_text(self, fld: str, expected: str, got: str) -> None:
        """Like :meth:`add` with ``got`` already in words (not a value to quote).

        Parameters
        ----------
        fld : str
            The field.
        expected : str
            What it should hold, in words.
        got : str
            What it holds, in words.
        """
        self.problems.append(Problem(self.source, fld, expected, got))

    def raise_if_any(self) -> None:
        """Raise every collected problem at once, if there is one.

        Raises
        ------
        SpecError
            Carrying every problem collected.
        """
        if self.problems:
            raise SpecError(self.problems)


def _show(x: Any) -> str:
    if x is None:
        return "nothing"
    if isinstance(x, str):
        return repr(x) if x else "''"
    if isinstance(x, (list, tuple)) and len(x) > 12:
        return f"a list of {len(x)} items"
    return repr(x) if not isinstance(x, dict) else "a table"


def is_number(x: Any) -> bool:
    """An int or float, not a bool (and no int too large for a float).

    Parameters
    ----------
    x : object
        The value.

    Returns
    -------
    bool
        True when ``x`` is a number.
    """
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    return isinstance(x, float) or abs(x) <= 2**1023


def check_mass(col: Collector, fld: str, mass: Any, expected: str = "a positive finite mass in kg") -> bool:
    """A positive finite number of kilograms, from ``MIN_MASS`` to ``MAX_MASS``; False (and a problem) otherwise.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The field.
    mass : object
        The value, kg.
    expected : str, optional
        The problem's "expected" text when the value is not a positive finite number.

    Returns
    -------
    bool
        True when the mass is valid.
    """
    if not is_number(mass) or not math.isfinite(mass) or mass <= 0:
        col.add(fld, expected, mass)
        return False
    if mass > MAX_MASS:
        col.add(fld, f"a mass of at most {MAX_MASS:g} kg (the plausibility bound MAX_MASS)", mass)
        return False
    if mass < MIN_MASS:
        col.add(fld, f"a mass of at least {MIN_MASS:g} kg (the plausibility bound MIN_MASS)", mass)
        return False
    return True


def check_moved_mass(col: Collector, chains: list[Chain]) -> None:
    """Every moving joint moves some mass: its outboard links (and the chains based on them) are not all massless.

    A joint that moves only massless links (a URDF's massless frames at the tip of a chain) has a
    zero row and column in the inertia matrix: the matrix is singular and no impulse is defined.
    So does a revolute joint with no moving joint outboard whose outboard mass lies on its axis
    with no inertia about it (a point mass on the wrist's axis); its moment of inertia about the
    axis is posture-independent and checked against ``MIN_GYRATION``. The checks are skipped for
    closed chains and mimic joints (the caller's choice: the closure moves a joint with the rest).

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    chains : list of Chain
        The model's chains (expanded), in file order; a branch's ``base_chain`` comes earlier.
    """
    carried: dict[tuple[str, str], list[Chain]] = {}
    for ch in chains:
        if ch.base_chain:
            carried.setdefault((ch.base_chain, ch.base_link), []).append(ch)
    many = len(chains) > 1

    def mass_from(ch: Chain, k: int, seen: frozenset) -> float:
        total = 0.0
        for lk in ch.links[k:]:
            total += lk.mass
            for branch in carried.get((ch.name, lk.name), []):
                if branch.name not in seen:  # a cycle is reported by check_tree
                    total += mass_from(branch, 0, seen | {branch.name})
        return total

    for ch in chains:
        moving = [k for k, lk in enumerate(ch.links) if lk.joint.moving]
        for k in moving:
            lk = ch.links[k]
            name = f"{ch.name}/{lk.joint.name}" if many else lk.joint.name
            mass = mass_from(ch, k, frozenset({ch.name}))
            if not mass > 0.0:
                col.add_text(f"joint {name!r}", "some mass or inertia moved by it (a link with mass outboard of it)",
                             "none: only massless links outboard (its inertia matrix would be singular)")
                break  # the joints further out move less: the first one names the place
            tip = k == moving[-1] and not any((ch.name, o.name) in carried for o in ch.links[k:])
            if tip and lk.joint.type == "revolute" and _moment_about_axis(ch.links[k:]) <= mass * MIN_GYRATION**2:
                col.add_text(f"joint {name!r}", "some mass or inertia moved by it (mass off its axis, or inertia about it)",
                             "none: its outboard mass lies on its axis with no inertia about it (its inertia matrix would be singular)")


def _moment_about_axis(links) -> float:
    """The moment of inertia, kg m^2, of ``links`` (a revolute joint's child, then links on fixed joints) about its axis."""
    axis = np.asarray(links[0].joint.axis, dtype=float)
    axis = axis / (np.linalg.norm(axis) or 1.0)
    rot, pos, total = np.eye(3), np.zeros(3), 0.0
    for i, lk in enumerate(links):
        if i:  # a fixed joint: its frame, in the child frame of the revolute joint
            pos = pos + rot @ np.asarray(lk.joint.xyz, dtype=float)
            rot = rot @ np.asarray(rpy_matrix(lk.joint.rpy), dtype=float)
        com = pos + rot @ np.asarray(lk.com, dtype=float)
        inertia = rot @ np.asarray(lk.inertia, dtype=float) @ rot.T
        total += float(axis @ inertia @ axis) + lk.mass * float(np.sum(np.cross(axis, com) ** 2))
    return total


def check_bounded(col: Collector, fld: str, values: Any, bound: float, what: str, name: str) -> bool:
    """Every component finite and within ``+-bound``; False (and one problem naming the bound) otherwise.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The field.
    values : iterable of float
        The components.
    bound : float
        The largest magnitude allowed, in the values' unit.
    what : str
        What the values are, for the message.
    name : str
        The bound's name (e.g. ``MAX_LENGTH``), for the message.

    Returns
    -------
    bool
        True when every component is finite and within the bound.
    """
    vals = [float(v) for v in values]
    if not all(math.isfinite(v) for v in vals):
        col.add(fld, f"{len(vals)} finite numbers", vals)
        return False
    if any(abs(v) > bound for v in vals):
        col.add(fld, f"{what} within +-{bound:g} (the plausibility bound {name})", vals)
        return False
    return True


def _eig_sym3(m: Mat3) -> list[float]:
    """Eigenvalues of a symmetric 3x3 matrix (closed form, no numpy needed here)."""
    a, b, c = m[0][0], m[1][1], m[2][2]
    d, e, f = m[0][1], m[0][2], m[1][2]
    p1 = d * d + e * e + f * f
    if p1 == 0.0:
        return sorted([a, b, c])
    q = (a + b + c) / 3.0
    p2 = (a - q) ** 2 + (b - q) ** 2 + (c - q) ** 2 + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    bm = [[(m[i][j] - (q if i == j else 0.0)) / p for j in range(3)] for i in range(3)]
    det = (
        bm[0][0] * (bm[1][1] * bm[2][2] - bm[1][2] * bm[2][1])
        - bm[0][1] * (bm[1][0] * bm[2][2] - bm[1][2] * bm[2][0])
        + bm[0][2] * (bm[1][0] * bm[2][1] - bm[1][1] * bm[2][0])
    )
    r = max(-1.0, min(1.0, det / 2.0))
    phi = math.acos(r) / 3.0
    e1 = q + 2 * p * math.cos(phi)
    e3 = q + 2 * p * math.cos(phi + 2 * math.pi / 3)
    return sorted([e1, 3 * q - e1 - e3, e3])


def check_inertia(col: Collector, fld: str, inertia: Mat3, mass: float) -> None:
    """Physical validity (cf. drake RotationalInertia::IsPhysicallyValid): principal moments >= 0, triangle inequality.

    Positive semi-definite is enough: a point mass has moments (0, 0, 0) about its centre of
    mass and a slender rod (0, I, I); both satisfy Ia + Ib >= Ic. A negative moment, or one
    moment larger than the sum of the other two, is no rigid body. A massless link must have
    zero inertia; entries are bounded by ``MAX_INERTIA``.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The field.
    inertia : Mat3
        The inertia about the centre of mass, 3x3 nested tuples, kg m^2.
    mass : float
        The link's mass, kg.
    """
    if mass == 0.0:
        if any(v != 0.0 for row in inertia for v in row):
            col.add(fld, "zero inertia for a massless link", [list(r) for r in inertia])
        return
    if any(abs(v) > MAX_INERTIA for row in inertia for v in row):  # checked before the eigenvalues can overflow
        col.add(fld, f"entries of at most {MAX_INERTIA:g} kg m^2 (the plausibility bound MAX_INERTIA)", [list(r) for r in inertia])
        return
    ev = _eig_sym3(inertia)
    scale = max(abs(v) for v in ev) or 1.0
    tol = 1e-9 * scale
    if ev[0] < -tol:
        col.add(fld, "a positive semi-definite inertia (all principal moments >= 0)", f"principal moments {[round(v, 12) for v in ev]}")
        return
    if ev[0] + ev[1] < ev[2] - tol:
        col.add(fld, "principal moments satisfying the triangle inequality (Ia + Ib >= Ic)", f"principal moments {[round(v, 12) for v in ev]}")


def check_planar(col: Collector, chains: list[Chain], gravity: Vec3 | None) -> None:
    """A planar model moves in the xy-plane: revolute axes along z, prismatic axes in the plane.

    Also: in-plane gravity, and base and joint rotations ``[0, 0, yaw]``.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    chains : list of Chain
        The model's chains.
    gravity : Vec3 or None
        The gravity vector, m/s^2, or None.
    """
    tol = 1e-12
    if gravity is not None and abs(gravity[2]) > tol:
        col.add("gravity", "an in-plane gravity [gx, gy, 0] for a planar model", list(gravity))
    for i, ch in enumerate(chains):
        if abs(ch.base_rpy[0]) > tol or abs(ch.base_rpy[1]) > tol:
            col.add(f"chain[{i}].base.rpy", "[0, 0, yaw] for a planar model", list(ch.base_rpy))
        for k, lk in enumerate(ch.links):
            j = lk.joint
            fld = f"chain[{i}].link[{k}].joint"
            if abs(j.rpy[0]) > tol or abs(j.rpy[1]) > tol:
                col.add(f"{fld}.rpy", "[0, 0, yaw] for a planar model", list(j.rpy))
            if j.type == "revolute" and (abs(j.axis[0]) > tol or abs(j.axis[1]) > tol):
                col.add(f"{fld}.axis", "an axis along z ([0, 0, 1] or [0, 0, -1]) for a planar model", list(j.axis))
            if j.type == "prismatic" and abs(j.axis[2]) > tol:
                col.add(f"{fld}.axis", "an in-plane axis [ax, ay, 0] for a planar model", list(j.axis))


def check_chain_names(col: Collector, fld: str, ch: Chain) -> None:
    """Each link name and each joint name used once in a chain.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The chain's field (e.g. ``chain[0]``).
    ch : Chain
        The chain.
    """
    seen_l: set[str] = set()
    seen_j: set[str] = set()
    for k, lk in enumerate(ch.links):
        if lk.name in seen_l:
            col.add(f"{fld}.link[{k}].name", "a link name used once in the chain", lk.name)
        if lk.joint.name in seen_j:
            col.add(f"{fld}.link[{k}].joint.name", "a joint name used once in the chain", lk.joint.name)
        seen_l.add(lk.name)
        seen_j.add(lk.joint.name)


def check_frame(col: Collector, fld: str, fr: Frame | None, chains: list[Chain], broken: Iterable[str] = ()) -> None:
    """A frame names one of the chains and a link of it (frames on ``broken`` chains, already reported, are skipped).

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The frame's field (e.g. ``contact``).
    fr : Frame or None
        The frame; None is skipped.
    chains : list of Chain
        The model's chains (none at all is reported once elsewhere, so skipped here).
    broken : iterable of str, optional
        Names of chains whose problems are already reported.
    """
    by_name = {c.name: c for c in chains}
    if fr is None or fr.chain in broken or not by_name:  # no chain at all is reported once, as such
        return
    ch = by_name.get(fr.chain)
    if ch is None:
        col.add(f"{fld}.chain", ("one of the chains: " + ", ".join(by_name)) if by_name else "a chain", fr.chain)
    elif fr.link not in {lk.name for lk in ch.links}:
        col.add(f"{fld}.link", f"a link of chain {fr.chain!r}: " + ", ".join(lk.name for lk in ch.links), fr.link)


def name_list(items: list[str], most: int = 6) -> str:
    """``"a, b, c"``, or the first ``most`` and how many more, for a message.

    Parameters
    ----------
    items : list of str
        The names.
    most : int, default 6
        How many to spell out.

    Returns
    -------
    str
        The text.
    """
    return ", ".join(items[:most]) + (f", ... ({len(items) - most} more)" if len(items) > most else "")
