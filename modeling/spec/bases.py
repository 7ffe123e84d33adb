"""Moving bases: the ``planar`` and ``floating`` joint types, expanded into revolute and prismatic components.

A ``planar`` joint (x, y, yaw) moves its child in the plane normal to its axis (the URDF
specification's planar joint): a prismatic component along each of two in-plane unit
vectors u, w of the joint frame (u, w, axis right-handed), then a revolute component about
the axis. A ``floating`` joint (position and orientation) is three prismatic components
along the joint frame's x, y and z axes, then three revolute components in the ZYX Euler
order (yaw about z, pitch about the new y, roll about the newest x), so that the child's pose
in the joint frame is ``Trans(x, y, z) Rz(yaw) Ry(pitch) Rx(roll)``: the position and the
URDF roll-pitch-yaw orientation ``rpy = (roll, pitch, yaw)`` of the child.

**Singularity.** The ZYX angles are singular at pitch = +-90 deg: there the yaw and roll
axes coincide, the map from the angle rates to the angular velocity loses rank, and the
inertia matrix I* of a floating-base model is singular, so I*^-1 in the impulse (eq. 12) is
undefined, and near it the impulse loses accuracy (against Pinocchio's quaternion model,
Solo's leg: relative error 1e-11 at d = 1e-3 rad from it, 3e-8 at 1e-5, 4e-5 at 1e-6;
roughly 1e-17 / d^2). The pitch component
therefore gets the range ``[-PITCH_BOUND, PITCH_BOUND]`` (+-(90 deg - 1e-3 rad)), which
still reaches every orientation (yaw and roll unlimited): the posture tools keep to it, and
evaluating a posture outside it is refused with the joint-limit error. A chain's ``limits``
table may move the range, but not onto a singularity (:func:`check_pitch_ranges`). The
planar base has no singularity.

The components are ordinary joints of the chain, joined by massless frames; the kinematics
and the dynamics need no change. They are named ``<joint>.x``, ``<joint>.y``, ``<joint>.z``,
``<joint>.yaw``, ``<joint>.pitch``, ``<joint>.roll`` (planar: ``.x``, ``.y``, ``.yaw``), so a
user sees one base joint with its components; the massless frames carry the same names,
the last component carries the original child link. Base coordinates are unlimited unless
the chain's ``limits`` table gives a range to a component.
"""

from __future__ import annotations

import math
from typing import Any

from impulsekit.core.angles import EULER_PITCH_MARGIN, rpy_matrix
from impulsekit.modeling.spec.checks import Collector
from impulsekit.modeling.spec.types import Joint, Link, Vec3

COMPOSITE_TYPES = ("planar", "floating")
"""Joint types that expand into several components (moving bases)."""

BASE_TYPES = ("fixed",) + COMPOSITE_TYPES
"""What a chain's base may be: ``base = { type = ... }`` in TOML, ``--base`` for a URDF."""

FLOATING_COMPONENTS = ("x", "y", "z", "yaw", "pitch", "roll")
"""The components of a floating joint, in order: position along x, y, z, then ZYX Euler angles, m and rad."""

PLANAR_COMPONENTS = ("x", "y", "yaw")
"""The components of a planar joint, in order: position along the two in-plane axes, then the angle about the normal."""

ZERO_INERTIA = ((0.0, 0.0, 0.0),) * 3

PITCH_MARGIN = EULER_PITCH_MARGIN
"""Closest a floating joint's pitch may come to +-90 deg (a ZYX Euler singularity), rad."""

PITCH_BOUND = math.pi / 2 - PITCH_MARGIN
"""The default range of a floating joint's pitch is [-PITCH_BOUND, PITCH_BOUND], rad."""


def unit(v) -> tuple[float, float, float]:
    """``v`` scaled to length 1 (the spec layer's axes and normals).

    Parameters
    ----------
    v : sequence of float
        A non-zero 3-vector (the callers check it is not zero).

    Returns
    -------
    tuple of float
        The unit vector along ``v``.
    """
    n = math.sqrt(sum(a * a for a in v))
    return tuple(a / n for a in v)  # type: ignore[return-value]


def _cross(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def plane_axes(normal: Vec3) -> tuple[Vec3, Vec3]:
    """Two unit in-plane axes (u, w) of the plane normal to ``normal``, with (u, w, normal) right-handed.

    ``normal = (0, 0, 1)`` gives ``u = (1, 0, 0)``, ``w = (0, 1, 0)``: the joint frame's x and y.

    Parameters
    ----------
    normal : Vec3
        The plane's normal (need not be unit; non-zero), joint frame.

    Returns
    -------
    u, w : Vec3
        Unit vectors, joint frame.
    """
    a = unit(normal)
    # the coordinate axis least aligned with a, projected onto the plane
    ref = (1.0, 0.0, 0.0) if abs(a[0]) < 0.9 else (0.0, 1.0, 0.0)
    w = unit(_cross(a, ref))
    u = _cross(w, a)
    return u, w


def components(joint: Joint) -> list[tuple[str, str, Vec3]]:
    """The ``(suffix, type, axis)`` of each component of a planar or floating joint, in order.

    Parameters
    ----------
    joint : Joint
        A joint of type ``planar`` (its ``axis`` the plane's normal) or ``floating``.

    Returns
    -------
    list of tuple of (str, str, Vec3)
        Suffix (``x``, ``y``, ...), ``prismatic`` or ``revolute``, and the unit axis in the
        joint frame.
    """
    ex, ey, ez = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    if joint.type == "floating":
        types = ("prismatic",) * 3 + ("revolute",) * 3
        return list(zip(FLOATING_COMPONENTS, types, (ex, ey, ez, ez, ey, ex)))
    if joint.type == "planar":
        u, w = plane_axes(joint.axis)
        return list(zip(PLANAR_COMPONENTS, ("prismatic", "prismatic", "revolute"), (u, w, unit(joint.axis))))
    raise ValueError(f"not a composite joint type: {joint.type!r}")


def expand_link(link: Link) -> list[Link]:
    """A link whose joint is planar or floating as its chain of components (other links unchanged).

    The first component sits at the joint's origin (``xyz``, ``rpy``); each later one at the
    previous component's frame; all but the last carry a massless frame named after the
    component, the last carries ``link``. The components are unlimited (effort and velocity
    too), except a floating joint's pitch: ``[-PITCH_BOUND, PITCH_BOUND]``.

    Parameters
    ----------
    link : Link
        A link of a chain, its joint of any type.

    Returns
    -------
    list of Link
        ``[link]`` for a revolute, prismatic or fixed joint; the components otherwise.
    """
    j = link.joint
    if j.type not in COMPOSITE_TYPES:
        return [link]
    comps = components(j)
    out = []
    for k, (suffix, jtype, axis) in enumerate(comps):
        first, last = k == 0, k == len(comps) - 1
        lo, hi = (-PITCH_BOUND, PITCH_BOUND) if suffix == "pitch" else (-math.inf, math.inf)
        joint = Joint(f"{j.name}.{suffix}", jtype, axis, j.xyz if first else (0.0, 0.0, 0.0), j.rpy if first else (0.0, 0.0, 0.0), lo, hi)
        if last:
            out.append(Link(link.name, joint, link.mass, link.com, link.inertia))
        else:
            out.append(Link(f"{j.name}.{suffix}", joint, 0.0, (0.0, 0.0, 0.0), ZERO_INERTIA))  # type: ignore[arg-type]
    return out


def expand_links(links) -> tuple[Link, ...]:
    """Every planar or floating joint of a chain's links expanded into its components (:func:`expand_link`).

    Parameters
    ----------
    links : iterable of Link
        The chain's links, base outwards.

    Returns
    -------
    tuple of Link
        The links with the components in place of each composite joint.
    """
    return tuple(lk for link in links for lk in expand_link(link))


def base_normal(gravity: Vec3 | None, base_rpy: Vec3) -> Vec3:
    """The default normal of a planar base: the world's up direction (against gravity), in the chain's base frame.

    Parameters
    ----------
    gravity : Vec3 or None
        Gravity in the world frame, m/s^2; None or zero: the world z axis is up.
    base_rpy : Vec3
        The chain base's orientation in the world frame, rad (URDF roll-pitch-yaw).

    Returns
    -------
    Vec3
        A unit vector in the base frame.
    """
    g = gravity if gravity is not None and any(abs(c) > 0 for c in gravity) else (0.0, 0.0, -1.0)
    up = unit(tuple(-c for c in g))
    r = rpy_matrix(base_rpy)
    # R^T up: the world vector in the base frame
    return tuple(sum(r[i][k] * up[i] for i in range(3)) for k in range(3))  # type: ignore[return-value]


def gravity_hint(g: Any) -> Vec3 | None:
    """The spec's gravity as given, if it is three finite numbers (the parser checks it fully), else None.

    Parameters
    ----------
    g : object
        The ``gravity`` value of the TOML spec.

    Returns
    -------
    Vec3 or None
        The gravity, m/s^2, world frame.
    """
    ok = isinstance(g, (list, tuple)) and len(g) == 3 and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in g)
    return tuple(float(v) for v in g) if ok else None  # type: ignore[return-value]


def on_base(col: Collector, fld: str, links: list[Link], btype: str, axis: Vec3) -> list[Link] | None:
    """Inline links on a moving base: the first link's fixed joint becomes the base joint, named after the type.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The chain's field (e.g. ``chain[0]``).
    links : list of Link
        The chain's links as parsed.
    btype : {"fixed", "planar", "floating"}
        The chain's ``base.type``.
    axis : Vec3
        A planar base's plane normal, base frame.

    Returns
    -------
    list of Link or None
        The links, the first on the base joint (not yet expanded); None with a problem when
        the first link's joint is not fixed (the base joint replaces it).
    """
    if btype == "fixed":
        return links
    first = links[0]
    j = first.joint
    if j.type != "fixed":
        col.add(f"{fld}.link[0].joint.type", f"fixed (base.type = {btype!r} moves the chain's first link: it is the base body)", j.type)
        return None
    base_joint = Joint(btype, btype, axis, j.xyz, j.rpy)
    return [Link(first.name, base_joint, first.mass, first.com, first.inertia)] + links[1:]


def check_pitch_ranges(col: Collector, fld: str, links) -> None:
    """Each floating joint's pitch range keeps ``PITCH_MARGIN`` away from every ZYX singularity (pitch = 90 deg + k 180 deg).

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The chain's field (e.g. ``chain[0]``).
    links : iterable of Link
        The chain's links, expanded (:func:`expand_links`).

    Returns
    -------
    bool
        True when every pitch range keeps clear (each one that does not is a problem in ``col``).
    """
    ok = True
    for lk in links:
        j = lk.joint
        if not (j.name.endswith(".pitch") and lk.name == j.name and j.type == "revolute" and lk.mass == 0.0):  # a component frame
            continue
        # the margin less a few roundings: the default range +-PITCH_BOUND sits exactly at it, and pi/2 - PITCH_MARGIN
        # + PITCH_MARGIN rounds to pi/2 itself
        margin = PITCH_MARGIN * (1.0 - 1e-9)
        lo, hi = j.lower - margin, j.upper + margin
        # the smallest singular angle pi/2 + k pi at or above lo
        first = math.pi / 2 + math.ceil((lo - math.pi / 2) / math.pi) * math.pi if math.isfinite(lo) else -math.inf
        if not math.isfinite(lo) or not math.isfinite(hi) or first <= hi:
            col.add(f"{fld}.limits.{j.name}", f"a range at least {PITCH_MARGIN:g} rad away from pitch = +-90 deg + k 180 deg "
                    "(ZYX Euler angles are singular there: the inertia matrix loses rank)", [j.lower, j.upper])
            ok = False
    return ok


def check_base_bodies(col: Collector, fld: str, links) -> bool:
    """Each link moved by a planar or floating joint has mass (lumped parts included); a note names its components.

    A massless body on a base joint leaves the base joint and the next joint moving the same
    bodies the same way: the inertia matrix is singular and no impulse is defined.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The chain's field (e.g. ``chain[0]``, or the URDF's).
    links : iterable of Link
        The chain's links before expansion (:func:`expand_links`).

    Returns
    -------
    bool
        True when every such link has a positive mass.
    """
    ok = True
    for lk in links:
        if lk.joint.type in COMPOSITE_TYPES and not lk.mass > 0.0:
            col.add_text(f"{fld}: link {lk.name!r}.mass", f"a body with mass on the {lk.joint.type} joint {lk.joint.name!r} (a massless "
                         "base body makes the inertia matrix singular: the base joint and the next joint move the same bodies)", "mass 0")
            ok = False
        elif lk.joint.type in COMPOSITE_TYPES:
            names = ", ".join(f"{lk.joint.name}.{c}" for c, _, _ in components(lk.joint))
            col.note(f"link {lk.name!r} moves on the {lk.joint.type} joint {lk.joint.name!r}: components {names}" +
                     (f" (ZYX Euler angles: pitch limited to +-{math.degrees(PITCH_BOUND):.2f} deg, clear of their singularity at +-90 deg)"
                      if lk.joint.type == "floating" else ""))
    return ok
