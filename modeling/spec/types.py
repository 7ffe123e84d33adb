"""The frozen spec types: an :class:`ArmSpec` of chains, links, joints, closures and the contact.

Plain data only (numbers, strings, tuples; no sympy objects; a number given by parameters is a
:class:`Param`, a float carrying its expression's text), with the naming rules a spec
must follow and the URDF roll-pitch-yaw convention its orientations use. Parsing and
checking live in :mod:`impulsekit.modeling.spec.parse` and :mod:`~impulsekit.modeling.spec.checks`.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import asdict, dataclass, field
from typing import Any

NAME_RE = re.compile(r"^[a-z][a-z0-9_]*$")
PART_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")
JOINT_TYPES = ("revolute", "prismatic", "fixed")
# URDF's "continuous" is a revolute joint without limits.
JOINT_ALIASES = {"continuous": "revolute"}

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


class Param(float):
    """A spec number given by an expression over parameters: its value at the defaults, and its text.

    Behaves as the float it equals everywhere a number is read (the spec's checks, the numeric
    closure at the defaults); :func:`impulsekit.modeling.symbolic.parameters.to_sympy` reads
    :attr:`text` and :attr:`env` where derive needs the expression.

    Parameters
    ----------
    value : float
        The expression's value at the parameters' defaults.
    text : str
        The expression, as written in the spec (validated).
    env : tuple of (str, str)
        The derived parameters, ``(name, expression)`` in declaration order, that ``text`` may use.
    """

    __slots__ = ("text", "env")

    def __new__(cls, value: float, text: str, env: tuple[tuple[str, str], ...] = ()):
        obj = float.__new__(cls, value)
        obj.text = text
        obj.env = env
        return obj

    def __reduce__(self):
        return (Param, (float(self), self.text, self.env))


@dataclass(frozen=True)
class Parameter:
    """One entry of the ``[parameters]`` table.

    Parameters
    ----------
    name : str
        The name expressions use.
    value : float
        The default (a base parameter) or the value at the defaults (a derived one).
    lower, upper : float
        Bounds of a base parameter (``-inf``/``inf`` when not given); those of a derived one are
        ``-inf``/``inf``.
    unit : str
        The unit, free text (``""`` when not given).
    expression : str
        A derived parameter's expression over earlier entries; ``""`` for a base parameter
        (an entry of the generated functions' input ``p``).
    """

    name: str
    value: float
    lower: float = -math.inf
    upper: float = math.inf
    unit: str = ""
    expression: str = ""

    @property
    def base(self) -> bool:
        """True for an entry of ``p`` (not derived)."""
        return not self.expression


@dataclass(frozen=True)
class Mimic:
    """A joint that follows another: ``q = multiplier * q_joint + offset`` (URDF ``<mimic>``).

    A linear holonomic constraint: the mimic joint is a dependent joint of the KIC
    formulation, solved from the joint it follows, as a closure's dependent joints are.

    Parameters
    ----------
    joint : str
        The qualified name (``chain/joint``) of the joint it follows.
    multiplier : float, optional
        rad/rad, m/m, m/rad or rad/m by the two joints' types.
    offset : float, optional
        rad or m (the mimic joint's type).
    """

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Joint:
    """The joint that connects a link to its parent, placed in the parent link's frame.

    Parameters
    ----------
    name : str
        The joint's name within its chain.
    type : {"revolute", "prismatic", "fixed"}
        The joint type (``planar`` and ``floating`` only while parsing: an :class:`ArmSpec`
        holds their components, :mod:`~impulsekit.modeling.spec.bases`).
    axis : Vec3
        Unit vector in the joint frame.
    xyz : Vec3
        Joint frame origin in the parent frame, m.
    rpy : Vec3
        Joint frame orientation in the parent frame, rad (URDF fixed-axis roll-pitch-yaw).
    lower, upper : float, optional
        Joint limits, rad or m (``-inf``/``inf``: unlimited).
    effort : float, optional
        Largest |torque| (N m) or |force| (N) the joint can exert (the upper bound of an asymmetric
        pair); inf: unlimited.
    velocity : float, optional
        Largest |speed| of the joint, rad/s or m/s; inf: unlimited.
    mimic : Mimic or None, optional
        The joint it follows (a dependent joint), or None.
    armature : float, optional
        Reflected rotor inertia, kg m^2 (revolute) or kg (prismatic): added to the joint's
        diagonal entry of I* (MJCF ``armature``; TOML ``armature`` or ``rotor_inertia * gear_ratio^2``).
    damping, frictionloss : float, optional
        Viscous damping (N m s/rad or N s/m) and dry friction (N m or N), as the source gives them:
        kept in the manifest, not part of the impact model.
    effort_lower : float or None, optional
        The most negative torque or force of an asymmetric pair ``effort = [lower, upper]``, N m or N
        (a wrist extends with 7.1 N m, flexes with 12.2: ``[-7.1, 12.2]``); None: ``-effort``.
    """

    name: str
    type: str  # "revolute" | "prismatic" | "fixed"
    axis: Vec3  # unit vector in the joint frame
    xyz: Vec3  # joint frame origin in the parent frame, m
    rpy: Vec3  # joint frame orientation in the parent frame, rad (URDF fixed-axis roll-pitch-yaw)
    lower: float = -math.inf  # rad or m
    upper: float = math.inf
    effort: float = math.inf  # largest |torque| (N m) or |force| (N) the joint can exert; inf: unlimited
    velocity: float = math.inf  # largest |speed| of the joint, rad/s or m/s; inf: unlimited
    mimic: Mimic | None = None  # the joint it follows (q = multiplier * q_joint + offset)
    armature: float = 0.0  # reflected rotor inertia, kg m^2 or kg: on I*'s diagonal
    damping: float = 0.0  # N m s/rad or N s/m: recorded, not in the impact model
    frictionloss: float = 0.0  # N m or N: recorded, not in the impact model
    effort_lower: float | None = None  # an asymmetric pair's lower bound (< 0); None: -effort

    @property
    def moving(self) -> bool:
        """True unless the joint is ``fixed``."""
        return self.type != "fixed"


@dataclass(frozen=True)
class Link:
    """A rigid body: mass, centre of mass and inertia about it, both in the link frame.

    Parameters
    ----------
    name : str
        The link's name within its chain.
    joint : Joint
        The joint connecting it to its parent.
    mass : float
        kg; 0 only for URDF links without ``<inertial>`` (massless frames).
    com : Vec3
        Centre of mass, m, link frame.
    inertia : Mat3
        Inertia about the centre of mass, kg m^2, link frame.
    """

    name: str
    joint: Joint
    mass: float  # kg; 0 only for URDF massless frames (no <inertial>, or mass 0 with zero inertia)
    com: Vec3  # m, link frame
    inertia: Mat3  # kg m^2 about the centre of mass, link frame


@dataclass(frozen=True)
class Chain:
    """A serial chain of links from a base placed in the world frame, or on a link of another chain (a tree).

    Parameters
    ----------
    name : str
        The chain's name (the ``chain/`` part of its joints' qualified names).
    base_xyz : Vec3
        The base's origin in the world frame, m; for a branch, in the frame of ``base_link``.
    base_rpy : Vec3
        The base's orientation in the world frame, rad (URDF roll-pitch-yaw); for a branch, in
        the frame of ``base_link``.
    links : tuple of Link
        The links from the base outwards.
    base_chain : str, optional
        A branch: the chain (earlier in the spec) whose link carries this chain's base, so the
        joints of that chain up to ``base_link`` move this chain too; empty: the base is fixed
        in the world.
    base_link : str, optional
        A branch: the link of ``base_chain`` that carries the base.
    """
    name: str
    base_xyz: Vec3
    base_rpy: Vec3
    links: tuple[Link, ...]
    base_chain: str = ""
    base_link: str = ""


@dataclass(frozen=True)
class Frame:
    """A point (and frame) fixed on a link: chain, link and offset in the link frame.

    Parameters
    ----------
    chain : str
        The chain's name.
    link : str
        The link's name in that chain.
    xyz : Vec3, optional
        The offset in the link frame, m.
    rpy : Vec3, optional
        The orientation in the link frame, rad (URDF roll-pitch-yaw).
    """

    chain: str
    link: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Closure:
    """A loop-closure constraint between two frames on the arm's chains.

    Parameters
    ----------
    type : {"weld", "point"}
        ``point``: the two frames' origins coincide; ``weld``: their orientations are also held.
    a, b : Frame
        The two frames.
    rpy : Vec3, optional
        Fixed rotation of ``b`` relative to ``a`` for a weld, rad (URDF roll-pitch-yaw).
    """
    type: str  # "weld" | "point"
    a: Frame
    b: Frame
    rpy: Vec3 = (0.0, 0.0, 0.0)  # fixed rotation of b relative to a for a weld


INERTIA_POWER_MAX_JOINTS = 30
"""Most moving joints for which derive builds ``inertia_power`` unless the spec or command line says.

P* has n^3 entries (27,000 at 30 joints, 216,000 at 60, about 14 instructions each) and no other
generated function uses it (the dynamics' velocity terms are built without it): above 30 joints
it is most of a derive's instructions and memory (``bench/reports/derive_memory.md``)."""


@dataclass(frozen=True)
class ArmSpec:
    """A validated arm: chains, closures, contact point and the independent joint set.

    Parameters
    ----------
    name : str
        The model's name (``[a-z][a-z0-9_]*``).
    planar : bool
        The arm moves in the xy-plane.
    gravity : Vec3
        Gravity in the world frame, m/s^2.
    chains : tuple of Chain
        The chains, in file order.
    contact : Frame
        The contact point.
    closures : tuple of Closure, optional
        Loop closures (a closed chain); empty for a serial arm.
    independent : tuple of str, optional
        Qualified names of the independent joints of a closed chain.
    inertia_power : bool or None, optional
        Whether derive builds the ``inertia_power`` function (P*, n x n^2 outputs): True always,
        False never, None (the key absent) only up to :data:`INERTIA_POWER_MAX_JOINTS` moving
        joints (:attr:`derives_inertia_power`). Hashed only when set.
    parameters : tuple of Parameter, optional
        The ``[parameters]`` table (:mod:`~impulsekit.modeling.spec.parameters`); the numbers it
        gives are :class:`~impulsekit.modeling.spec.parameters.Param` values at the defaults.
        Hashed (with every expression) only when there are some.
    source : str, optional
        The spec file, for messages (not compared, not hashed).
    notes : tuple of str, optional
        What reading the spec did that changes no number silently: links lumped into a chain
        link, branches locked, joints without a usable range (one line each, for derive's
        report; not compared, not hashed).
    reader : str, optional
        Which reader turned the file into the spec (``urdf (yourdfpy X)``, ``mjcf (mujoco X)``,
        ``xacro X + ...``); empty for a TOML spec of inline links (not compared, not hashed).
    skipped : tuple of str, optional
        What the source holds that the model does not use (meshes, actuators, tendons,
        sensors), one line each (not compared, not hashed).
    """

    name: str
    planar: bool
    gravity: Vec3
    chains: tuple[Chain, ...]
    contact: Frame
    closures: tuple[Closure, ...] = ()
    independent: tuple[str, ...] = ()
    inertia_power: bool | None = None
    parameters: tuple[Parameter, ...] = ()
    source: str = field(default="", compare=False)
    notes: tuple[str, ...] = field(default=(), compare=False)
    reader: str = field(default="", compare=False)
    skipped: tuple[str, ...] = field(default=(), compare=False)

    @property
    def joints(self) -> tuple[str, ...]:
        """Qualified names (``chain/joint``) of all moving joints: chains in file order, then along each chain."""
        return tuple(f"{c.name}/{l.joint.name}" for c in self.chains for l in c.links if l.joint.moving)

    @property
    def joint_specs(self) -> tuple[Joint, ...]:
        """The :class:`Joint` of every moving joint, in the order of :attr:`joints`."""
        return tuple(l.joint for c in self.chains for l in c.links if l.joint.moving)

    @property
    def joint_types(self) -> tuple[str, ...]:
        """The type (``revolute`` or ``prismatic``) of every moving joint."""
        return tuple(j.type for j in self.joint_specs)

    @property
    def limits(self) -> tuple[tuple[float, float], ...]:
        """``(lower, upper)`` of every moving joint, rad or m (``+-inf``: unlimited)."""
        return tuple((j.lower, j.upper) for j in self.joint_specs)

    @property
    def efforts(self) -> tuple[float, ...]:
        """Effort limit of every moving joint, N m or N (inf: unlimited)."""
        return tuple(j.effort for j in self.joint_specs)

    @property
    def effort_bounds(self) -> tuple[tuple[float, float], ...]:
        """``(lower, upper)`` torque or force of every moving joint, N m or N (``-effort, effort`` unless asymmetric)."""
        return tuple((-j.effort if j.effort_lower is None else j.effort_lower, j.effort) for j in self.joint_specs)

    @property
    def velocity_limits(self) -> tuple[float, ...]:
        """Velocity limit of every moving joint, rad/s or m/s (inf: unlimited)."""
        return tuple(j.velocity for j in self.joint_specs)

    @property
    def armatures(self) -> tuple[float, ...]:
        """Armature (reflected rotor inertia) of every moving joint, kg m^2 or kg (0: none)."""
        return tuple(j.armature for j in self.joint_specs)

    @property
    def mimics(self) -> tuple[tuple[str, Mimic], ...]:
        """``(qualified name, Mimic)`` of every moving joint that follows another, in the order of :attr:`joints`."""
        return tuple((f"{c.name}/{l.joint.name}", l.joint.mimic) for c in self.chains for l in c.links
                     if l.joint.moving and l.joint.mimic is not None)

    @property
    def derives_inertia_power(self) -> bool:
        """Whether derive builds ``inertia_power``: :attr:`inertia_power` when set, else at most
        :data:`INERTIA_POWER_MAX_JOINTS` moving joints."""
        return self.inertia_power if self.inertia_power is not None else len(self.joints) <= INERTIA_POWER_MAX_JOINTS

    @property
    def constrained(self) -> bool:
        """True when the joints are not all independent: loop closures or mimic joints."""
        return bool(self.closures) or bool(self.mimics)

    @property
    def task_dim(self) -> int:
        """Translational components of the contact point: 2 in the plane, 3 in space."""
        return 2 if self.planar else 3

    def to_dict(self) -> dict[str, Any]:
        """The spec's content as nested dicts and lists (``dataclasses.asdict``), without ``source``.

        Returns
        -------
        dict of str to object
            What :meth:`canonical_json` writes.
        """
        d = asdict(self)
        d.pop("source")
        d.pop("notes")
        d.pop("reader")
        d.pop("skipped")
        if d["inertia_power"] is None:  # not set: left out, so specs without the key keep their hash
            del d["inertia_power"]
        for c in d["chains"]:  # no mimic: the key is left out, so specs without one keep their hash
            for lk in c["links"]:
                if lk["joint"]["mimic"] is None:
                    del lk["joint"]["mimic"]
                for key in ("armature", "damping", "frictionloss"):  # 0: left out (specs without them keep their hash)
                    if lk["joint"][key] == 0.0:
                        del lk["joint"][key]
                if lk["joint"]["effort_lower"] is None:  # symmetric effort: left out, the hash as before
                    del lk["joint"]["effort_lower"]
        for ch in d["chains"]:  # a chain on the fixed base is written as before trees existed (same hash)
            if not ch["base_chain"]:
                del ch["base_chain"], ch["base_link"]
        if not self.parameters:  # none: left out, so specs without them keep their hash
            del d["parameters"]
        else:  # numbers stay the defaults' values; where each came from is listed beside them
            d["expressions"] = expressions(d)
            d = json.loads(json.dumps(d, allow_nan=True))  # plain floats (a Param prints as its value)
        return d

    def canonical_json(self) -> str:
        """Canonical text of the spec's content (floats by repr, keys sorted): what the hash covers.

        Returns
        -------
        str
            Compact JSON of :meth:`to_dict`.
        """
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=True)

    def spec_hash(self) -> str:
        """The spec's identity: sha256 of :meth:`canonical_json`.

        Returns
        -------
        str
            64 hexadecimal digits.
        """
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()


def expressions(d: Any, path: str = "") -> dict[str, str]:
    """Every number of :meth:`ArmSpec.to_dict`'s nested content given by parameters: ``{path: expression}``.

    Parameters
    ----------
    d : object
        Nested dicts, lists and numbers.
    path : str, optional
        ``d``'s own path (``chains[0].links[1].mass``).

    Returns
    -------
    dict of str to str
        Sorted by path.
    """
    out: dict[str, str] = {}
    if isinstance(d, Param):
        out[path] = d.text
    elif isinstance(d, dict):
        for k, v in d.items():
            out.update(expressions(v, f"{path}.{k}" if path else k))
    elif isinstance(d, (list, tuple)):
        for i, v in enumerate(d):
            out.update(expressions(v, f"{path}[{i}]"))
    return dict(sorted(out.items()))
