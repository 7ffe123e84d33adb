"""Spec input: TOML (DESIGN.md section 5) or a URDF file -> a frozen, validated :class:`ArmSpec`.

The spec is plain data: numbers, strings and tuples, no sympy objects. Every problem in a
file is collected and reported at once (:class:`impulsekit.core.errors.SpecError`), each naming the
file, the field, what was expected and what was found, before anything is derived.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from impulsekit.core.errors import Problem, SpecError

NAME_RE = re.compile(r"^[a-z][a-z0-9_]*$")
PART_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")
JOINT_TYPES = ("revolute", "prismatic", "fixed")
# URDF's "continuous" is a revolute joint without limits.
JOINT_ALIASES = {"continuous": "revolute"}

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


@dataclass(frozen=True)
class Joint:
    """The joint that connects a link to its parent, placed in the parent link's frame."""

    name: str
    type: str  # "revolute" | "prismatic" | "fixed"
    axis: Vec3  # unit vector in the joint frame
    xyz: Vec3  # joint frame origin in the parent frame, m
    rpy: Vec3  # joint frame orientation in the parent frame, rad (URDF fixed-axis roll-pitch-yaw)
    lower: float = -math.inf  # rad or m
    upper: float = math.inf

    @property
    def moving(self) -> bool:
        return self.type != "fixed"


@dataclass(frozen=True)
class Link:
    """A rigid body: mass, centre of mass and inertia about it, both in the link frame."""

    name: str
    joint: Joint
    mass: float  # kg; 0 only for URDF links without <inertial> (massless frames)
    com: Vec3  # m, link frame
    inertia: Mat3  # kg m^2 about the centre of mass, link frame


@dataclass(frozen=True)
class Chain:
    name: str
    base_xyz: Vec3
    base_rpy: Vec3
    links: tuple[Link, ...]


@dataclass(frozen=True)
class Frame:
    """A point (and frame) fixed on a link: chain, link and offset in the link frame."""

    chain: str
    link: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Closure:
    type: str  # "weld" | "point"
    a: Frame
    b: Frame
    rpy: Vec3 = (0.0, 0.0, 0.0)  # fixed rotation of b relative to a for a weld


@dataclass(frozen=True)
class ArmSpec:
    """A validated arm: chains, closures, contact point and the independent joint set."""

    name: str
    planar: bool
    gravity: Vec3
    chains: tuple[Chain, ...]
    contact: Frame
    closures: tuple[Closure, ...] = ()
    independent: tuple[str, ...] = ()
    source: str = field(default="", compare=False)

    @property
    def joints(self) -> tuple[str, ...]:
        """Qualified names (``chain/joint``) of all moving joints: chains in file order, then along each chain."""
        return tuple(f"{c.name}/{l.joint.name}" for c in self.chains for l in c.links if l.joint.moving)

    @property
    def joint_specs(self) -> tuple[Joint, ...]:
        return tuple(l.joint for c in self.chains for l in c.links if l.joint.moving)

    @property
    def joint_types(self) -> tuple[str, ...]:
        return tuple(j.type for j in self.joint_specs)

    @property
    def limits(self) -> tuple[tuple[float, float], ...]:
        return tuple((j.lower, j.upper) for j in self.joint_specs)

    @property
    def task_dim(self) -> int:
        """Translational components of the contact point: 2 in the plane, 3 in space."""
        return 2 if self.planar else 3

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("source")
        return d

    def canonical_json(self) -> str:
        """Canonical text of the spec's content (floats by repr, keys sorted): what the hash covers."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=True)

    def spec_hash(self) -> str:
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()


# ----------------------------------------------------------------------------- helpers


class _Collector:
    """Collects problems for one file."""

    def __init__(self, source: str):
        self.source = source
        self.problems: list[Problem] = []

    def add(self, fld: str, expected: str, got: Any) -> None:
        self.problems.append(Problem(self.source, fld, expected, _show(got)))

    def add_text(self, fld: str, expected: str, got: str) -> None:
        """Like :meth:`add` with ``got`` already in words (not a value to quote)."""
        self.problems.append(Problem(self.source, fld, expected, got))

    def raise_if_any(self) -> None:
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


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _vec(col: _Collector, fld: str, x: Any, n: int = 3, default: Any = None) -> tuple[float, ...] | None:
    if x is None:
        if default is not None:
            return tuple(float(v) for v in default)
        col.add_text(fld, f"a list of {n} numbers", "nothing")
        return None
    if not isinstance(x, (list, tuple)) or len(x) != n or not all(_number(v) for v in x):
        col.add(fld, f"a list of {n} numbers", x)
        return None
    if not all(math.isfinite(v) for v in x):
        col.add(fld, f"{n} finite numbers", x)
        return None
    return tuple(float(v) for v in x)


def _unknown_keys(col: _Collector, fld: str, table: dict, allowed: set[str]) -> None:
    for k in sorted(set(table) - allowed):
        col.add_text(f"{fld}{k}" if not fld else f"{fld}.{k}", "one of " + ", ".join(sorted(allowed)), "an unknown key")


def rpy_matrix(rpy: Vec3) -> list[list[float]]:
    """URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]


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


def check_inertia(col: _Collector, fld: str, inertia: Mat3, mass: float) -> None:
    """Physical validity (cf. drake RotationalInertia::IsPhysicallyValid): symmetric PD, triangle inequality."""
    if mass == 0.0:
        if any(v != 0.0 for row in inertia for v in row):
            col.add(fld, "zero inertia for a massless link", [list(r) for r in inertia])
        return
    ev = _eig_sym3(inertia)
    scale = max(abs(v) for v in ev) or 1.0
    tol = 1e-9 * scale
    if ev[0] <= tol:
        col.add(fld, "a positive definite inertia (all principal moments > 0)", f"principal moments {[round(v, 12) for v in ev]}")
        return
    if ev[0] + ev[1] < ev[2] - tol:
        col.add(fld, "principal moments satisfying the triangle inequality (Ia + Ib >= Ic)", f"principal moments {[round(v, 12) for v in ev]}")


def _inertia(col: _Collector, fld: str, x: Any, planar: bool = False) -> Mat3 | None:
    """Accept [ixx, iyy, izz], [ixx, iyy, izz, ixy, ixz, iyz], a 3x3 nested list, or [izz] (planar).

    A planar model only sees Izz; [izz] is stored as the thin disc (izz/2, izz/2, izz), which
    is physically valid and leaves every in-plane quantity unchanged.
    """
    if isinstance(x, (list, tuple)) and len(x) == 1 and _number(x[0]):
        if not planar:
            col.add(fld, "[ixx, iyy, izz] (a single [izz] is for planar models only)", x)
            return None
        izz = float(x[0])
        if not math.isfinite(izz) or izz <= 0:
            col.add(fld, "a positive finite izz", x)
            return None
        return ((izz / 2, 0.0, 0.0), (0.0, izz / 2, 0.0), (0.0, 0.0, izz))
    if isinstance(x, (list, tuple)) and len(x) == 3 and all(isinstance(r, (list, tuple)) for r in x):
        rows = [_vec(col, f"{fld}[{i}]", r) for i, r in enumerate(x)]
        if any(r is None for r in rows):
            return None
        m = tuple(tuple(r) for r in rows)  # type: ignore[arg-type]
        if any(abs(m[i][j] - m[j][i]) > 1e-12 * (1 + abs(m[i][j])) for i in range(3) for j in range(3)):
            col.add(fld, "a symmetric 3x3 matrix", [list(r) for r in m])
            return None
        return m  # type: ignore[return-value]
    if isinstance(x, (list, tuple)) and len(x) in (3, 6) and all(_number(v) for v in x):
        if not all(math.isfinite(v) for v in x):
            col.add(fld, "finite numbers", x)
            return None
        v = [float(a) for a in x] + [0.0] * (6 - len(x))
        ixx, iyy, izz, ixy, ixz, iyz = v
        return ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))
    col.add(fld, "[ixx, iyy, izz], [ixx, iyy, izz, ixy, ixz, iyz] or a 3x3 list", x)
    return None


def _unit(v: Vec3) -> Vec3:
    n = math.sqrt(sum(a * a for a in v))
    return tuple(a / n for a in v)  # type: ignore[return-value]


# ----------------------------------------------------------------------------- parsing

_TOP_KEYS = {"name", "planar", "gravity", "independent", "chain", "closure", "contact", "description"}
_CHAIN_KEYS = {"name", "urdf", "base", "link", "tip", "limits"}
_LINK_KEYS = {"name", "joint", "mass", "com", "inertia"}
_JOINT_KEYS = {"name", "type", "axis", "xyz", "rpy", "limits"}
_FRAME_KEYS = {"chain", "link", "xyz", "rpy"}
_CLOSURE_KEYS = {"type", "a", "b", "rpy"}


def _parse_joint(col: _Collector, fld: str, t: Any, link_name: str) -> Joint | None:
    if not isinstance(t, dict):
        col.add(fld, "a table {name, type, axis, xyz, rpy, limits}", t)
        return None
    _unknown_keys(col, fld, t, _JOINT_KEYS)
    ok = True
    name = t.get("name", f"{link_name}_joint")
    if not isinstance(name, str) or not PART_RE.match(name):
        col.add(f"{fld}.name", "a plain name (letters, digits, _ or -)", name)
        ok = False
    jtype = t.get("type")
    jtype = JOINT_ALIASES.get(jtype, jtype) if isinstance(jtype, str) else jtype
    if jtype not in JOINT_TYPES:
        col.add(f"{fld}.type", "one of " + ", ".join(JOINT_TYPES + tuple(JOINT_ALIASES)), t.get("type"))
        ok = False
    axis = _vec(col, f"{fld}.axis", t.get("axis"), default=(0.0, 0.0, 1.0))
    if axis is not None and math.sqrt(sum(a * a for a in axis)) < 1e-12 and jtype != "fixed":
        col.add(f"{fld}.axis", "a non-zero axis", list(axis))
        ok = False
    xyz = _vec(col, f"{fld}.xyz", t.get("xyz"), default=(0, 0, 0))
    rpy = _vec(col, f"{fld}.rpy", t.get("rpy"), default=(0, 0, 0))
    lower, upper = -math.inf, math.inf
    if "limits" in t:
        lim = t["limits"]
        if (
            not isinstance(lim, (list, tuple))
            or len(lim) != 2
            or not all(_number(v) for v in lim)
            or any(math.isnan(v) for v in lim)
            or not lim[0] < lim[1]
        ):
            col.add(f"{fld}.limits", "[lower, upper] with lower < upper", lim)
            ok = False
        else:
            lower, upper = float(lim[0]), float(lim[1])
    if not ok or axis is None or xyz is None or rpy is None:
        return None
    if jtype == "fixed":
        axis = (0.0, 0.0, 1.0)
    return Joint(name, jtype, _unit(axis), xyz, rpy, lower, upper)  # type: ignore[arg-type]


def _parse_link(col: _Collector, fld: str, t: Any, planar: bool) -> Link | None:
    if not isinstance(t, dict):
        col.add(fld, "a table {name, joint, mass, com, inertia}", t)
        return None
    _unknown_keys(col, fld, t, _LINK_KEYS)
    name = t.get("name")
    ok = True
    if not isinstance(name, str) or not PART_RE.match(name):
        col.add(f"{fld}.name", "a plain name (letters, digits, _ or -)", name)
        ok, name = False, "?"
    joint = _parse_joint(col, f"{fld}.joint", t.get("joint"), name)
    mass = t.get("mass")
    if not _number(mass) or not math.isfinite(mass) or mass <= 0:
        col.add(f"{fld}.mass", "a positive finite mass in kg", mass)
        ok = False
    com = _vec(col, f"{fld}.com", t.get("com"), default=(0, 0, 0))
    inertia = _inertia(col, f"{fld}.inertia", t.get("inertia"), planar) if "inertia" in t else None
    if "inertia" not in t:
        col.add_text(f"{fld}.inertia", "[ixx, iyy, izz] (kg m^2 about the centre of mass)", "nothing")
    if inertia is not None and ok:
        check_inertia(col, f"{fld}.inertia", inertia, float(mass))
    if not ok or joint is None or com is None or inertia is None:
        return None
    return Link(name, joint, float(mass), com, inertia)  # type: ignore[arg-type]


def _parse_frame(col: _Collector, fld: str, t: Any) -> Frame | None:
    if not isinstance(t, dict):
        col.add(fld, "a table {chain, link, xyz}", t)
        return None
    _unknown_keys(col, fld, t, _FRAME_KEYS)
    chain, link = t.get("chain"), t.get("link")
    ok = True
    for k, v in (("chain", chain), ("link", link)):
        if not isinstance(v, str):
            col.add(f"{fld}.{k}", "a name", v)
            ok = False
    xyz = _vec(col, f"{fld}.xyz", t.get("xyz"), default=(0, 0, 0))
    rpy = _vec(col, f"{fld}.rpy", t.get("rpy"), default=(0, 0, 0))
    if not ok or xyz is None or rpy is None:
        return None
    return Frame(chain, link, xyz, rpy)  # type: ignore[arg-type]


def load_spec(path: str | Path, contact_link: str | None = None, contact_xyz: Vec3 | None = None) -> ArmSpec:
    """Read and validate a spec file (``.toml``, or ``.urdf`` for one serial chain).

    For a URDF, the contact point is ``contact_xyz`` (default the origin) in the frame of
    ``contact_link`` (default the last link of the chain).

    Raises
    ------
    impulsekit.core.errors.SpecError
        With every problem found, each naming the file, field, expectation and value.
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise SpecError([Problem(src, "file", "an existing spec file", "no such file")])
    if path.suffix.lower() == ".urdf":
        from impulsekit.modeling.spec.urdf import chain_from_urdf

        col = _Collector(src)
        chain = chain_from_urdf(col, "urdf", path, "arm", None)
        col.raise_if_any()
        assert chain is not None
        name = re.sub(r"[^a-z0-9_]", "_", path.stem.lower())
        if not NAME_RE.match(name):
            name = "arm_" + name
        contact = Frame("arm", contact_link or chain.links[-1].name, tuple(contact_xyz or (0.0, 0.0, 0.0)))  # type: ignore[arg-type]
        data = {"name": name, "gravity": [0, 0, -9.81]}
        return _build(col, data, [chain], contact_frame=contact)
    if contact_link is not None or contact_xyz is not None:
        raise SpecError([Problem(src, "contact", "the [contact] table of the TOML spec (--contact-* is for URDF specs)", "a command-line contact")])
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SpecError([Problem(src, "file", "valid TOML", str(exc))]) from None
    return parse_spec(data, src, base_dir=path.parent)


def parse_spec(data: dict, source: str = "<spec>", base_dir: Path | None = None) -> ArmSpec:
    """Validate a spec given as a dict (the parsed TOML)."""
    col = _Collector(source)
    _unknown_keys(col, "", data, _TOP_KEYS)
    chains_raw = data.get("chain")
    chains: list[Chain] = []
    broken: set[str] = set()  # chains named but not parsed: frames on them are not re-reported
    if not isinstance(chains_raw, list) or not chains_raw:
        col.add("chain", "at least one [[chain]] table", chains_raw)
        chains_raw = []
    seen_chains: set[str] = set()
    for i, ct in enumerate(chains_raw):
        fld = f"chain[{i}]"
        if not isinstance(ct, dict):
            col.add(fld, "a table", ct)
            continue
        _unknown_keys(col, fld, ct, _CHAIN_KEYS)
        cname = ct.get("name", "arm" if len(chains_raw) == 1 else None)
        if not isinstance(cname, str) or not PART_RE.match(cname):
            col.add(f"{fld}.name", "a plain chain name", cname)
            continue
        if cname in seen_chains:
            col.add(f"{fld}.name", "a chain name used once", cname)
            continue
        seen_chains.add(cname)
        broken.add(cname)
        base = ct.get("base", {})
        if not isinstance(base, dict):
            col.add(f"{fld}.base", "a table {xyz, rpy}", base)
            base = {}
        _unknown_keys(col, f"{fld}.base", base, {"xyz", "rpy"})
        bxyz = _vec(col, f"{fld}.base.xyz", base.get("xyz"), default=(0, 0, 0))
        brpy = _vec(col, f"{fld}.base.rpy", base.get("rpy"), default=(0, 0, 0))
        has_urdf, has_links = "urdf" in ct, "link" in ct
        if has_urdf == has_links:
            col.add(fld, "exactly one of urdf = \"file\" or [[chain.link]] tables", "both" if has_urdf else "neither")
            continue
        if has_urdf:
            from impulsekit.modeling.spec.urdf import chain_from_urdf

            upath = ct["urdf"]
            if not isinstance(upath, str):
                col.add(f"{fld}.urdf", "a file path", upath)
                continue
            full = (base_dir or Path(".")) / upath
            tip = ct.get("tip")
            ch = chain_from_urdf(col, f"{fld}.urdf", full, cname, tip)
            if ch is None or bxyz is None or brpy is None:
                continue
            ch = Chain(cname, bxyz, brpy, ch.links)  # type: ignore[arg-type]
        else:
            links_raw = ct["link"]
            if not isinstance(links_raw, list) or not links_raw:
                col.add(f"{fld}.link", "one or more [[chain.link]] tables", links_raw)
                continue
            links = [_parse_link(col, f"{fld}.link[{k}]", lt, data.get("planar") is True) for k, lt in enumerate(links_raw)]
            if any(lk is None for lk in links) or bxyz is None or brpy is None:
                continue
            ch = Chain(cname, bxyz, brpy, tuple(links))  # type: ignore[arg-type]
        _check_chain_names(col, fld, ch)
        if "limits" in ct:
            ch = _override_limits(col, f"{fld}.limits", ch, ct["limits"])
        chains.append(ch)
        broken.discard(cname)
    contact = _parse_frame(col, "contact", data.get("contact"))
    closures: list[Closure] = []
    for i, cl in enumerate(data.get("closure", []) or []):
        fld = f"closure[{i}]"
        if not isinstance(cl, dict):
            col.add(fld, "a table", cl)
            continue
        _unknown_keys(col, fld, cl, _CLOSURE_KEYS)
        ctype = cl.get("type")
        if ctype not in ("weld", "point"):
            col.add(f"{fld}.type", "weld or point", ctype)
        a = _parse_frame(col, f"{fld}.a", cl.get("a"))
        b = _parse_frame(col, f"{fld}.b", cl.get("b"))
        rpy = _vec(col, f"{fld}.rpy", cl.get("rpy"), default=(0, 0, 0))
        if a is not None and b is not None and rpy is not None and ctype in ("weld", "point"):
            closures.append(Closure(ctype, a, b, rpy))  # type: ignore[arg-type]
    return _build(col, data, chains, contact_frame=contact, closures=closures, broken=broken)


def _check_chain_names(col: _Collector, fld: str, ch: Chain) -> None:
    seen_l: set[str] = set()
    seen_j: set[str] = set()
    for k, lk in enumerate(ch.links):
        if lk.name in seen_l:
            col.add(f"{fld}.link[{k}].name", "a link name used once in the chain", lk.name)
        if lk.joint.name in seen_j:
            col.add(f"{fld}.link[{k}].joint.name", "a joint name used once in the chain", lk.joint.name)
        seen_l.add(lk.name)
        seen_j.add(lk.joint.name)


def _override_limits(col: _Collector, fld: str, ch: Chain, lim: Any) -> Chain:
    """`limits = { joint = [lo, hi] }` on a chain overrides (or adds) joint limits, e.g. for a URDF."""
    if not isinstance(lim, dict):
        col.add(fld, "a table {joint = [lower, upper]}", lim)
        return ch
    names = {lk.joint.name for lk in ch.links if lk.joint.moving}
    for k in sorted(set(lim) - names):
        col.add(f"{fld}.{k}", "a moving joint of this chain: " + ", ".join(sorted(names)), "an unknown joint")
    links = []
    for lk in ch.links:
        v = lim.get(lk.joint.name)
        if v is not None:
            if (
                not isinstance(v, (list, tuple))
                or len(v) != 2
                or not all(_number(a) for a in v)
                or not v[0] < v[1]
            ):
                col.add(f"{fld}.{lk.joint.name}", "[lower, upper] with lower < upper", v)
            else:
                j = lk.joint
                lk = Link(lk.name, Joint(j.name, j.type, j.axis, j.xyz, j.rpy, float(v[0]), float(v[1])), lk.mass, lk.com, lk.inertia)
        links.append(lk)
    return Chain(ch.name, ch.base_xyz, ch.base_rpy, tuple(links))


def _build(
    col: _Collector,
    data: dict,
    chains: list[Chain],
    contact_frame: Frame | None,
    closures: list[Closure] | None = None,
    broken: set[str] | None = None,
) -> ArmSpec:
    name = data.get("name")
    if not isinstance(name, str) or not NAME_RE.match(name):
        col.add("name", "a plain identifier [a-z][a-z0-9_]*", name)
    planar = data.get("planar", False)
    if not isinstance(planar, bool):
        col.add("planar", "true or false", planar)
        planar = False
    gravity = _vec(col, "gravity", data.get("gravity"), default=(0, -9.81, 0) if planar else (0, 0, -9.81))
    by_name = {c.name: c for c in chains}

    def check_frame(fld: str, fr: Frame | None) -> None:
        if fr is None or fr.chain in (broken or ()):
            return
        ch = by_name.get(fr.chain)
        if ch is None:
            col.add(f"{fld}.chain", ("one of the chains: " + ", ".join(by_name)) if by_name else "a chain", fr.chain)
        elif fr.link not in {lk.name for lk in ch.links}:
            col.add(f"{fld}.link", f"a link of chain {fr.chain!r}: " + ", ".join(lk.name for lk in ch.links), fr.link)

    if contact_frame is None:
        if "contact" not in data:
            col.add_text("contact", "a [contact] table {chain, link, xyz}", "nothing")
    check_frame("contact", contact_frame)
    for i, cl in enumerate(closures or []):
        check_frame(f"closure[{i}].a", cl.a)
        check_frame(f"closure[{i}].b", cl.b)

    if planar:
        _check_planar(col, chains, gravity)

    all_joints = [f"{c.name}/{lk.joint.name}" for c in chains for lk in c.links if lk.joint.moving]
    if chains and not all_joints:
        col.add("chain", "at least one moving joint", "only fixed joints")
    indep_raw = data.get("independent")
    independent: tuple[str, ...] = tuple(all_joints)
    if indep_raw is not None:
        if not isinstance(indep_raw, list) or not all(isinstance(v, str) for v in indep_raw):
            col.add("independent", "a list of \"chain/joint\" names", indep_raw)
        else:
            for v in indep_raw:
                if v not in all_joints:
                    col.add("independent", "moving joints named chain/joint: " + ", ".join(all_joints), v)
            if len(set(indep_raw)) != len(indep_raw):
                col.add("independent", "each joint listed once", indep_raw)
            independent = tuple(indep_raw)
    if not closures and indep_raw is not None and sorted(independent) != sorted(all_joints):
        col.add("independent", "every joint of a serial model (no closures): " + ", ".join(all_joints), list(independent))
    col.raise_if_any()
    assert contact_frame is not None and gravity is not None
    if not closures:
        independent = tuple(all_joints)
    elif indep_raw is None:
        independent = ()  # chosen when the closure is validated (impulsekit.modeling.symbolic.closure)
    return ArmSpec(
        name=name,
        planar=planar,
        gravity=gravity,  # type: ignore[arg-type]
        chains=tuple(chains),
        contact=contact_frame,
        closures=tuple(closures or ()),
        independent=independent,
        source=col.source,
    )


def _check_planar(col: _Collector, chains: list[Chain], gravity: Vec3 | None) -> None:
    """A planar model moves in the xy-plane: revolute axes along z, prismatic axes in the plane."""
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
