"""Spec parsing: a TOML file (docs/design.md), or a URDF for one serial chain -> a frozen :class:`ArmSpec`.

Every problem in a file is collected and reported at once
(:class:`impulsekit.core.errors.SpecError`), each naming the file, the field, what was
expected and what was found, before anything is derived. The physical checks are in
:mod:`~impulsekit.modeling.spec.checks`; a chain given as a URDF file is read by
:mod:`~impulsekit.modeling.spec.urdf`.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from impulsekit.core.errors import Problem, SpecError
from impulsekit.modeling.spec.armature import ARMATURE_KEYS, chain_armature, check_armature_switch, parse_armature, without_armature
from impulsekit.modeling.spec.bases import (
    BASE_TYPES,
    COMPOSITE_TYPES,
    base_normal,
    check_base_bodies,
    check_pitch_ranges,
    expand_links,
    gravity_hint,
    on_base,
    unit,
)
from impulsekit.modeling.spec.checks import (
    MAX_GRAVITY,
    MAX_LENGTH,
    Collector,
    check_bounded,
    check_chain_names,
    check_frame,
    check_inertia,
    check_mass,
    check_moved_mass,
    check_planar,
    is_number,
)
from impulsekit.modeling.spec.mimic import parse_mimic, resolve_mimics
from impulsekit.modeling.spec.mjcf_spec import mjcf_chain_tables, mjcf_spec_data
from impulsekit.modeling.spec.parameters import as_number, halved
from impulsekit.modeling.spec.parameters import bind as bind_parameters
from impulsekit.modeling.spec.tree import check_tree, frame_links, parse_base_link, parse_tips, resolve_split
from impulsekit.modeling.spec.types import (
    INERTIA_POWER_MAX_JOINTS,
    JOINT_ALIASES,
    JOINT_TYPES,
    NAME_RE,
    PART_RE,
    ArmSpec,
    Chain,
    Closure,
    Frame,
    Joint,
    Link,
    Mat3,
    Vec3,
)
from impulsekit.modeling.spec.urdf import chain_from_urdf, chains_from_urdf, robot_name, xacro_loader
from impulsekit.modeling.spec.xacro_expand import is_xacro

# ----------------------------------------------------------------------------- values


def _vec(col: Collector, fld: str, x: Any, n: int = 3, default: Any = None, bound: str | None = None) -> tuple[float, ...] | None:
    """``n`` finite numbers; ``bound`` ("length" or "gravity") also holds each within its plausibility bound."""
    if x is None:
        if default is not None:
            return tuple(float(v) for v in default)
        col.add_text(fld, f"a list of {n} numbers", "nothing")
        return None
    if not isinstance(x, (list, tuple)) or len(x) != n or not all(is_number(v) for v in x):
        col.add(fld, f"a list of {n} numbers", x)
        return None
    if not all(math.isfinite(v) for v in x):
        col.add(fld, f"{n} finite numbers", x)
        return None
    if bound is not None and not check_bounded(col, fld, x, *_BOUNDS[bound]):
        return None
    return tuple(as_number(v) for v in x)


_BOUNDS = {"length": (MAX_LENGTH, "coordinates in m", "MAX_LENGTH"), "gravity": (MAX_GRAVITY, "components in m/s^2", "MAX_GRAVITY")}


def _unknown_keys(col: Collector, fld: str, table: dict, allowed: set[str]) -> None:
    for k in sorted(set(table) - allowed):
        col.add_text(f"{fld}{k}" if not fld else f"{fld}.{k}", "one of " + ", ".join(sorted(allowed)), "an unknown key")


def _inertia(col: Collector, fld: str, x: Any, planar: bool = False) -> Mat3 | None:
    """Accept [ixx, iyy, izz], [ixx, iyy, izz, ixy, ixz, iyz], a 3x3 nested list, or [izz] (planar).

    A planar model only sees Izz; [izz] is stored as the thin disc (izz/2, izz/2, izz), which
    is physically valid and leaves every in-plane quantity unchanged.
    """
    if isinstance(x, (list, tuple)) and len(x) == 1 and is_number(x[0]):
        if not planar:
            col.add(fld, "[ixx, iyy, izz] (a single [izz] is for planar models only)", x)
            return None
        izz = as_number(x[0])
        if not math.isfinite(izz) or izz <= 0:
            col.add(fld, "a positive finite izz", x)
            return None
        return ((halved(izz), 0.0, 0.0), (0.0, halved(izz), 0.0), (0.0, 0.0, izz))
    if isinstance(x, (list, tuple)) and len(x) == 3 and all(isinstance(r, (list, tuple)) for r in x):
        rows = [_vec(col, f"{fld}[{i}]", r) for i, r in enumerate(x)]
        if any(r is None for r in rows):
            return None
        m = tuple(tuple(r) for r in rows)  # type: ignore[arg-type]
        if any(abs(m[i][j] - m[j][i]) > 1e-12 * (1 + abs(m[i][j])) for i in range(3) for j in range(3)):
            col.add(fld, "a symmetric 3x3 matrix", [list(r) for r in m])
            return None
        return m  # type: ignore[return-value]
    if isinstance(x, (list, tuple)) and len(x) in (3, 6) and all(is_number(v) for v in x):
        if not all(math.isfinite(v) for v in x):
            col.add(fld, "finite numbers", x)
            return None
        v = [as_number(a) for a in x] + [0.0] * (6 - len(x))
        ixx, iyy, izz, ixy, ixz, iyz = v
        return ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))
    col.add(fld, "[ixx, iyy, izz], [ixx, iyy, izz, ixy, ixz, iyz] or a 3x3 list", x)
    return None


# ----------------------------------------------------------------------------- tables

_TOP_KEYS = {"name", "planar", "gravity", "independent", "inertia_power", "chain", "closure", "contact", "description", "armature",
             "parameters"}
_CHAIN_KEYS = {"name", "urdf", "mjcf", "base", "link", "tip", "tips", "limits", "lock", "armature"}
_LINK_KEYS = {"name", "joint", "mass", "com", "inertia"}
_JOINT_KEYS = {"name", "type", "axis", "xyz", "rpy", "limits", "effort", "velocity", "mimic", *ARMATURE_KEYS}
_FRAME_KEYS = {"chain", "link", "xyz", "rpy"}
_CLOSURE_KEYS = {"type", "a", "b", "rpy"}


def _parse_joint(col: Collector, fld: str, t: Any, link_name: str) -> Joint | None:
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
    if jtype not in JOINT_TYPES + COMPOSITE_TYPES:
        col.add(f"{fld}.type", "one of " + ", ".join(JOINT_TYPES + tuple(JOINT_ALIASES) + COMPOSITE_TYPES), t.get("type"))
        ok = False
    for key in ("limits", "effort", "velocity"):
        if jtype in COMPOSITE_TYPES and key in t:  # per component: the chain's limits table names them
            col.add_text(f"{fld}.{key}", f"no {key} on a {jtype} joint (its components are unlimited; "
                         "limits = { \"<joint>.x\" = [lower, upper] } on the chain ranges one)", "a value")
            ok = False
    axis = _vec(col, f"{fld}.axis", t.get("axis"), default=(0.0, 0.0, 1.0))
    if axis is not None and math.sqrt(sum(a * a for a in axis)) < 1e-12 and jtype != "fixed":
        col.add(f"{fld}.axis", "a non-zero axis", list(axis))
        ok = False
    xyz = _vec(col, f"{fld}.xyz", t.get("xyz"), default=(0, 0, 0), bound="length")
    rpy = _vec(col, f"{fld}.rpy", t.get("rpy"), default=(0, 0, 0))
    lower, upper = -math.inf, math.inf
    if "limits" in t:
        lim = t["limits"]
        if (
            not isinstance(lim, (list, tuple))
            or len(lim) != 2
            or not all(is_number(v) for v in lim)
            or any(math.isnan(v) for v in lim)
            or not lim[0] < lim[1]
        ):
            col.add(f"{fld}.limits", "[lower, upper] with lower < upper", lim)
            ok = False
        else:
            lower, upper = float(lim[0]), float(lim[1])
    effort, effort_lower = _effort(col, f"{fld}.effort", t.get("effort"))
    velocity = _positive_limit(col, f"{fld}.velocity", t.get("velocity"), "a positive velocity limit, rad/s (revolute) or m/s (prismatic)")
    mimic = parse_mimic(col, f"{fld}.mimic", t["mimic"]) if "mimic" in t else None
    armature = parse_armature(col, fld, t)
    if not ok or axis is None or xyz is None or rpy is None or effort is None or velocity is None or ("mimic" in t and mimic is None):
        return None
    if armature is None:
        return None
    if jtype == "fixed":
        axis = (0.0, 0.0, 1.0)
    return Joint(name, jtype, unit(axis), xyz, rpy, lower, upper, effort, velocity, mimic, armature=armature, effort_lower=effort_lower)  # type: ignore[arg-type]


def _effort(col: Collector, fld: str, x: Any) -> tuple[float | None, float | None]:
    """``effort``: a positive limit on |T| (inf when not given), or ``[lower, upper]`` with lower < 0 < upper;
    (upper, lower or None when symmetric), upper None with a problem."""
    if isinstance(x, (list, tuple)):
        if len(x) != 2 or not all(is_number(v) and not math.isnan(v) for v in x) or not x[0] < 0 < x[1]:
            col.add(fld, "a positive effort limit or [lower, upper] with lower < 0 < upper, N m (revolute) or N (prismatic)", x)
            return None, None
        lo, hi = float(x[0]), float(x[1])
        return hi, (None if lo == -hi else lo)
    return _positive_limit(col, fld, x, "a positive effort limit or [lower, upper] with lower < 0 < upper, N m (revolute) or N (prismatic)"), None


def _positive_limit(col: Collector, fld: str, x: Any, expected: str) -> float | None:
    """An optional joint effort or velocity limit: a positive number (inf when not given), or None with a problem."""
    if x is None:
        return math.inf
    if not is_number(x) or math.isnan(x) or not x > 0:
        col.add(fld, expected, x)
        return None
    return float(x)


def _parse_link(col: Collector, fld: str, t: Any, planar: bool) -> Link | None:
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
    if not check_mass(col, f"{fld}.mass", mass):
        ok = False
    com = _vec(col, f"{fld}.com", t.get("com"), default=(0, 0, 0), bound="length")
    inertia = _inertia(col, f"{fld}.inertia", t.get("inertia"), planar) if "inertia" in t else None
    if "inertia" not in t:
        col.add_text(f"{fld}.inertia", "[ixx, iyy, izz] (kg m^2 about the centre of mass)", "nothing")
    if inertia is not None and ok:
        check_inertia(col, f"{fld}.inertia", inertia, float(mass))
    if not ok or joint is None or com is None or inertia is None:
        return None
    return Link(name, joint, as_number(mass), com, inertia)  # type: ignore[arg-type]


def _parse_frame(col: Collector, fld: str, t: Any) -> Frame | None:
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
    xyz = _vec(col, f"{fld}.xyz", t.get("xyz"), default=(0, 0, 0), bound="length")
    rpy = _vec(col, f"{fld}.rpy", t.get("rpy"), default=(0, 0, 0))
    if not ok or xyz is None or rpy is None:
        return None
    return Frame(chain, link, xyz, rpy)  # type: ignore[arg-type]


def load_spec(path: str | Path, contact_link: str | None = None, contact_xyz: Vec3 | None = None, tip: str | None = None,
              base: str | None = None, xacro_args: dict[str, str] | None = None, package_paths: dict[str, str] | None = None) -> ArmSpec:
    """Read and validate a spec file (``.toml``; ``.urdf`` or ``.xacro`` for one serial chain; ``.xml``: MJCF).

    For a URDF, the chain runs from the root link to ``tip`` (default ``contact_link``, or the
    only leaf of a serial URDF); the contact point is ``contact_xyz`` (default the origin) in
    the frame of ``contact_link`` (default the tip). What hangs off that path is lumped into
    the chain's links (``ArmSpec.notes`` says what). A ``.xacro`` file is expanded to URDF first
    (:mod:`~impulsekit.modeling.spec.xacro_expand`); an MJCF file runs from the world body to the
    contact body (:mod:`~impulsekit.modeling.spec.mjcf_spec`).

    Parameters
    ----------
    path : str or pathlib.Path
        The spec file.
    contact_link : str, optional
        URDF only: the link carrying the contact point.
    contact_xyz : Vec3, optional
        URDF only: the contact point in that link's frame, m.
    tip : str, optional
        URDF only: the link the chain runs out to (default ``contact_link``, or the only leaf
        of a serial URDF).
    base : {"fixed", "planar", "floating"}, optional
        URDF only: the joint between the world and the root link (default fixed). ``planar``
        moves the root in the horizontal plane (x, y, yaw), ``floating`` frees it (x, y, z,
        then ZYX Euler angles yaw, pitch, roll; :mod:`~impulsekit.modeling.spec.bases`).
    xacro_args : dict of str to str, optional
        A ``.xacro`` file's arguments (``--xacro-arg name:=value``; :mod:`~impulsekit.modeling.spec.xacro_expand`).
    package_paths : dict of str to str, optional
        Package folders for a xacro's ``$(find pkg)`` (``--package-path pkg=DIR``), before ``ROS_PACKAGE_PATH``.

    Returns
    -------
    ArmSpec
        The validated spec (``source`` the file's path).

    Raises
    ------
    impulsekit.core.errors.SpecError
        With every problem found, each naming the file, field, expectation and value.
    """
    path = Path(path)
    src = str(path)
    if path.is_dir():
        raise SpecError([Problem(src, "file", "a spec file", "a directory")])
    if not path.is_file():
        raise SpecError([Problem(src, "file", "an existing spec file", "no such file")])
    if base is not None and base not in BASE_TYPES:
        raise SpecError([Problem(src, "--base", "one of " + ", ".join(BASE_TYPES), repr(base))])
    if path.suffix.lower() == ".urdf":
        return _urdf_spec(path, contact_link, contact_xyz, tip, base or "fixed")
    if is_xacro(path):
        return _urdf_spec(path, contact_link, contact_xyz, tip, base or "fixed", load=xacro_loader(xacro_args, package_paths))
    if xacro_args or package_paths:
        raise SpecError([Problem(src, "--xacro-arg", "a .xacro file (--xacro-arg and --package-path expand xacro)", path.name)])
    if path.suffix.lower() == ".xml":
        data, model, notes = mjcf_spec_data(path, contact_link, contact_xyz, tip, base)
        spec = parse_spec(dict(data, name=urdf_model_name(model, path)), src, base_dir=path.parent)
        return dataclasses.replace(spec, notes=spec.notes + notes) if notes else spec
    if base is not None:
        raise SpecError([Problem(src, "base", "base = { type = \"...\" } in the [[chain]] table of the TOML spec (--base is for URDF specs)", "a command-line base")])
    if contact_link is not None or contact_xyz is not None:
        raise SpecError([Problem(src, "contact", "the [contact] table of the TOML spec (--contact-* is for URDF and MJCF specs)", "a command-line contact")])
    if tip is not None:
        raise SpecError([Problem(src, "tip", "tip = \"link\" in the [[chain]] table of the TOML spec (--tip is for URDF specs)", "a command-line tip")])
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SpecError([Problem(src, "file", "a readable spec file", exc.strerror or type(exc).__name__)]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError([Problem(src, "file", "UTF-8 text (TOML is UTF-8)", f"the byte 0x{raw[exc.start]:02x} at offset {exc.start}")]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError([Problem(src, "file", "valid TOML", str(exc))]) from None
    except RecursionError:
        raise SpecError([Problem(src, "file", "valid TOML", "arrays or tables nested too deeply to read")]) from None
    return parse_spec(data, src, base_dir=path.parent)


def _urdf_spec(path: Path, contact_link: str | None, contact_xyz: Vec3 | None, tip: str | None, base: str = "fixed", load=None) -> ArmSpec:
    """A one-chain spec named by :func:`urdf_model_name`, root to ``tip`` (default the contact link); the contact on ``contact_link`` (default the tip)."""
    col = Collector(str(path))
    chain = chain_from_urdf(col, "--tip" if tip else "--contact-link" if contact_link else "urdf", path, "arm", tip or contact_link,
                            base=base, base_axis=(0.0, 0.0, 1.0), load=load)  # a URDF spec's gravity is -z: a planar base moves in xy
    if contact_xyz is not None:
        check_bounded(col, "--contact-xyz", contact_xyz, *_BOUNDS["length"])
    col.raise_if_any()
    assert chain is not None
    name = urdf_model_name(robot_name(path, load), path)
    contact = Frame("arm", contact_link or chain.links[-1].name, tuple(contact_xyz or (0.0, 0.0, 0.0)))  # type: ignore[arg-type]
    data = {"name": name, "gravity": [0, 0, -9.81]}
    return dataclasses.replace(_build(col, data, [chain], contact_frame=contact), reader=", ".join(dict.fromkeys(col.readers)))


URDF_NAME_RULE = ("the URDF's <robot name>, lower-cased, every run of characters other than a-z, 0-9 and _ "
                  "replaced by _, prefixed with arm_ unless it starts with a letter (the file name if the robot has none)")
"""How a URDF spec's model name is made (derive prints it)."""


def urdf_model_name(robot: str | None, path: Path) -> str:
    """The model name of a URDF spec, by ``URDF_NAME_RULE``: ``"My-Arm 2"`` -> ``my_arm_2``.

    Parameters
    ----------
    robot : str or None
        The ``<robot>`` element's name attribute; the file's stem when empty or None.
    path : pathlib.Path
        The URDF file.

    Returns
    -------
    str
        A model name ``[a-z][a-z0-9_]*`` (``arm`` when nothing is left; ``arm_`` prefixed when it
        would not start with a letter).
    """
    raw = robot if robot and robot.strip() else path.stem
    name = re.sub(r"[^a-z0-9_]+", "_", raw.strip().lower()).strip("_") or "arm"
    return name if NAME_RE.match(name) else "arm_" + name


def parse_spec(data: dict, source: str = "<spec>", base_dir: Path | None = None) -> ArmSpec:
    """Validate a spec given as a dict (the parsed TOML).

    Parameters
    ----------
    data : dict
        The parsed TOML.
    source : str, optional
        The file's name, for messages.
    base_dir : pathlib.Path, optional
        The folder relative ``urdf`` paths of chains are read from (default: the working folder).

    Returns
    -------
    ArmSpec
        The validated spec.

    Raises
    ------
    impulsekit.core.errors.SpecError
        With every problem found, each naming the file, field, expectation and value.
    """
    col = Collector(source)
    _unknown_keys(col, "", data, _TOP_KEYS)
    data = bind_parameters(col, data)  # names and expressions of [parameters] -> numbers that carry them
    col.raise_if_any()  # one line per bad parameter or expression, not repeated by the fields' checks
    chains_raw = data.get("chain")
    chains: list[Chain] = []
    broken: set[str] = set()  # chains named but not parsed: frames on them are not re-reported
    broken_links: dict[str, list[str]] = {}  # ... except against the link names they do have
    if not isinstance(chains_raw, list) or not chains_raw:
        col.add("chain", "at least one [[chain]] table", chains_raw)
        chains_raw = []
    seen_chains: set[str] = set()
    fields: dict[str, str] = {}  # chain name -> its field in the file
    splits: dict[str, list[Chain]] = {}  # a [[chain]] table whose URDF tree became several chains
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
        chs = _parse_chain(col, fld, ct, cname, data.get("planar") is True, base_dir, frame_links(data, cname), data.get("gravity"))
        if chs is not None and "armature" in ct:
            chs = chain_armature(col, f"{fld}.armature", chs, ct["armature"])
        if chs is None:
            broken.add(cname)
            broken_links[cname] = _link_names(ct)
            continue
        for ch in chs:
            if ch.name in fields:
                col.add(f"{fld}.tips", "branch names no other chain uses", ch.name)
            chains.append(ch)
            fields[ch.name] = fld
        if len(chs) > 1:  # a URDF tree: frames, bases and joints naming this table go to the chain holding them
            splits[cname] = chs
    contact = _parse_frame(col, "contact", data["contact"]) if "contact" in data else None  # missing: reported in _build
    closures = _parse_closures(col, data.get("closure", []) or [])
    if splits:
        chains, renamed, indep = resolve_split(splits, chains, [contact] + [f for cl in closures for f in (cl.a, cl.b)], data.get("independent"))
        contact = renamed[0]
        closures = [dataclasses.replace(cl, a=renamed[1 + 2 * i], b=renamed[2 + 2 * i]) for i, cl in enumerate(closures)]
        data = dict(data, independent=indep) if "independent" in data else data
    # a chain with errors of its own still has link names: a frame naming none of them is a
    # problem of its own, reported with the others (every problem at once)
    frames = [("contact", contact)] + [(f"closure[{i}].{e}", getattr(cl, e)) for i, cl in enumerate(closures) for e in ("a", "b")]
    for ffld, fr in frames:
        names = broken_links.get(fr.chain) if fr is not None else None
        if names and fr.link not in names:
            col.add(f"{ffld}.link", f"a link of chain {fr.chain!r}: " + ", ".join(names), fr.link)
    keep_armature = check_armature_switch(col, data)
    spec = _build(col, data, chains, contact_frame=contact, closures=closures, broken=broken, fields=fields)
    spec = dataclasses.replace(spec, reader=", ".join(dict.fromkeys(col.readers)), skipped=tuple(col.skipped))
    return spec if keep_armature else without_armature(spec)


def _link_names(ct: dict) -> list[str]:
    """The link names of a [[chain]] table's inline links (empty when they are not all plain strings)."""
    raw = ct.get("link")
    names = [lt.get("name") for lt in raw if isinstance(lt, dict)] if isinstance(raw, list) else []
    return names if names and all(isinstance(n, str) for n in names) else []


def _parse_chain(col: Collector, fld: str, ct: dict, cname: str, planar: bool, base_dir: Path | None, frames: list[str],
                 gravity: Any = None) -> list[Chain] | None:
    """One [[chain]] table: its base, then its links from a URDF file or from [[chain.link]] tables.

    A URDF chain reaches its ``tip``/``tips`` and every link ``frames`` name on it: a tree of
    several chains when they lie on different branches (trunk first).
    """
    base = ct.get("base", {})
    if not isinstance(base, dict):
        col.add(f"{fld}.base", "a table {xyz, rpy, type, axis} (or {chain, link, xyz, rpy} for a branch)", base)
        base = {}
    _unknown_keys(col, f"{fld}.base", base, {"xyz", "rpy", "type", "axis", "chain", "link"})
    bxyz = _vec(col, f"{fld}.base.xyz", base.get("xyz"), default=(0, 0, 0), bound="length")
    brpy = _vec(col, f"{fld}.base.rpy", base.get("rpy"), default=(0, 0, 0))
    btype, baxis = _base_type(col, f"{fld}.base", base, planar, gravity, brpy)
    on = parse_base_link(col, f"{fld}.base", base)
    if on[0] and btype not in (None, "fixed"):
        col.add(f"{fld}.base.type", "fixed for a chain based on another chain's link (a moving base belongs to the root chain)", btype)
        btype = None
    given = [k for k in ("urdf", "mjcf", "link") if k in ct]
    if len(given) != 1:
        col.add(fld, "exactly one of urdf = \"file\", mjcf = \"file\" or [[chain.link]] tables",
                " and ".join(given) if given else "none of them")
        return None
    key = given[0]
    has_urdf = key != "link"
    if has_urdf:
        upath = ct[key]
        if not isinstance(upath, str):
            col.add(f"{fld}.{key}", "a file path", upath)
            return None
        full = (base_dir or Path(".")) / upath
        tip = ct.get("tip")
        if tip is not None and not isinstance(tip, str):
            col.add(f"{fld}.tip", "a link name", tip)
            return None
        tips = parse_tips(col, f"{fld}.tips", ct.get("tips", []))
        lock = _parse_lock(col, f"{fld}.lock", ct.get("lock", {}))
        if lock is None or tips is None:
            return None
        names = tips if isinstance(tips, dict) else {}
        wanted = ([tip] if tip else []) + list(names.values() if names else tips)
        if key == "mjcf":
            chs = mjcf_chain_tables(col, f"{fld}.mjcf", full, cname, wanted, names, lock, frames, btype or "fixed", baxis)
        else:
            chs = chains_from_urdf(col, f"{fld}.urdf", full, cname, wanted, names, lock, frames, btype or "fixed", baxis)
        if chs is None or bxyz is None or brpy is None:
            return None
        # the chains on the URDF's root get the table's base; branches sit on them
        chs = [c if c.base_chain else dataclasses.replace(c, base_xyz=bxyz, base_rpy=brpy, base_chain=on[0], base_link=on[1]) for c in chs]
        for c in chs:
            check_chain_names(col, fld, c)
        return _override_limits(col, f"{fld}.limits", chs, ct["limits"]) if "limits" in ct else chs
    else:
        links_raw = ct["link"]
        if not isinstance(links_raw, list) or not links_raw:
            col.add(f"{fld}.link", "one or more [[chain.link]] tables", links_raw)
            return None
        links = [_parse_link(col, f"{fld}.link[{k}]", lt, planar) for k, lt in enumerate(links_raw)]
        if any(lk is None for lk in links) or bxyz is None or brpy is None or btype is None:
            return None
        links = on_base(col, fld, links, btype, baxis)  # type: ignore[arg-type]
        if links is None or not check_base_bodies(col, fld, links):
            return None
        ch = Chain(cname, bxyz, brpy, expand_links(links), *on)  # type: ignore[arg-type]
    check_chain_names(col, fld, ch)
    if "lock" in ct:
        col.add_text(f"{fld}.lock", "lock only with urdf = \"file\" (it locks URDF joints off the chain)", "[[chain.link]] tables")
    if "tips" in ct:
        col.add_text(f"{fld}.tips", "tips only with urdf = \"file\" (the URDF links a chain reaches)", "[[chain.link]] tables")
    return _override_limits(col, f"{fld}.limits", [ch], ct["limits"]) if "limits" in ct else [ch]


def _base_type(col: Collector, fld: str, base: dict, planar: bool, gravity: Any, brpy: Vec3 | None) -> tuple[str | None, Vec3]:
    """``base.type`` (fixed, planar or floating; default fixed) and a planar base's plane normal in the base frame.

    The normal defaults to the world's up direction (against ``gravity``); a planar model
    moves in the xy-plane, so its planar base has the normal z and no floating base.
    """
    btype = base.get("type", "fixed")
    if btype not in BASE_TYPES or (planar and btype == "floating"):
        col.add(f"{fld}.type", "fixed or planar (a planar model)" if planar else "one of " + ", ".join(BASE_TYPES), btype)
        btype = None
    if "axis" in base and btype != "planar":
        col.add_text(f"{fld}.axis", "an axis only for type = \"planar\" (the normal of the plane it moves in)", "an axis")
    default = (0.0, 0.0, 1.0) if planar else base_normal(gravity_hint(gravity), brpy or (0.0, 0.0, 0.0))
    axis = _vec(col, f"{fld}.axis", base.get("axis"), default=default)
    if axis is not None and math.sqrt(sum(a * a for a in axis)) < 1e-12:
        col.add(f"{fld}.axis", "a non-zero axis", list(axis))
        axis = None
    return btype, unit(axis) if axis is not None else (0.0, 0.0, 1.0)


def _parse_lock(col: Collector, fld: str, t: Any) -> dict[str, float] | None:
    """``lock = { joint = value }``: the posture (rad or m) a URDF joint off the chain's path is locked at (default 0)."""
    if not isinstance(t, dict) or not all(is_number(v) and math.isfinite(v) for v in t.values()):
        col.add(fld, "a table {joint = value} of finite numbers (rad or m)", t)
        return None
    return {k: float(v) for k, v in t.items()}


def _parse_closures(col: Collector, raw: Any) -> list[Closure]:
    """The [[closure]] tables: type, the frames a and b, and a weld's fixed rotation."""
    closures: list[Closure] = []
    for i, cl in enumerate(raw):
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
    return closures


def _override_limits(col: Collector, fld: str, chs: list[Chain], lim: Any) -> list[Chain]:
    """`limits = { joint = [lo, hi] }` on a chain (all the chains of a URDF tree) overrides (or adds) joint limits, e.g. for a URDF."""
    if not isinstance(lim, dict):
        col.add(fld, "a table {joint = [lower, upper]}", lim)
        return chs
    names = {lk.joint.name for ch in chs for lk in ch.links if lk.joint.moving}
    for k in sorted(set(lim) - names):
        col.add(f"{fld}.{k}", "a moving joint of this chain: " + ", ".join(sorted(names)), "an unknown joint")
    out = [_limited(col, fld, ch, lim) for ch in chs]
    for ch in out:  # a floating base's pitch range may move, not onto the Euler singularity
        check_pitch_ranges(col, fld.removesuffix(".limits"), ch.links)
    return out


def _limited(col: Collector, fld: str, ch: Chain, lim: dict) -> Chain:
    links = []
    for lk in ch.links:
        v = lim.get(lk.joint.name)
        if v is not None:
            if (
                not isinstance(v, (list, tuple))
                or len(v) != 2
                or not all(is_number(a) for a in v)
                or not v[0] < v[1]
            ):
                col.add(f"{fld}.{lk.joint.name}", "[lower, upper] with lower < upper", v)
            else:
                lk = dataclasses.replace(lk, joint=dataclasses.replace(lk.joint, lower=float(v[0]), upper=float(v[1])))
        links.append(lk)
    return dataclasses.replace(ch, links=tuple(links))


def _build(
    col: Collector,
    data: dict,
    chains: list[Chain],
    contact_frame: Frame | None,
    closures: list[Closure] | None = None,
    broken: set[str] | None = None,
    fields: dict[str, str] | None = None,
) -> ArmSpec:
    """The top-level keys, the cross references and the independent set; raises with every problem found."""
    name = data.get("name")
    if not isinstance(name, str) or not NAME_RE.match(name):
        col.add("name", "a plain identifier [a-z][a-z0-9_]*", name)
    planar = data.get("planar", False)
    if not isinstance(planar, bool):
        col.add("planar", "true or false", planar)
        planar = False
    gravity = _vec(col, "gravity", data.get("gravity"), default=(0, -9.81, 0) if planar else (0, 0, -9.81), bound="gravity")
    inertia_power = data.get("inertia_power")  # derive's P* function: true, false, or absent (by size)
    if inertia_power is not None and not isinstance(inertia_power, bool):
        col.add("inertia_power", f"true or false (absent: derived up to {INERTIA_POWER_MAX_JOINTS} moving joints)", inertia_power)
        inertia_power = None
    if contact_frame is None:
        if "contact" not in data:
            col.add_text("contact", "a [contact] table {chain, link, xyz}", "nothing")
    check_frame(col, "contact", contact_frame, chains, broken or ())
    for i, cl in enumerate(closures or []):
        check_frame(col, f"closure[{i}].a", cl.a, chains, broken or ())
        check_frame(col, f"closure[{i}].b", cl.b, chains, broken or ())
    check_tree(col, chains, fields or {}, broken or ())
    if planar:
        check_planar(col, chains, gravity)
    chains = resolve_mimics(col, chains)
    mimic = any(lk.joint.mimic is not None for c in chains for lk in c.links)
    if not closures and not mimic:
        check_moved_mass(col, chains)
    independent = _independent(col, data.get("independent"), chains, bool(closures) or mimic)
    col.raise_if_any()
    assert contact_frame is not None and gravity is not None
    return ArmSpec(
        name=name,
        planar=planar,
        gravity=gravity,  # type: ignore[arg-type]
        chains=tuple(chains),
        contact=contact_frame,
        closures=tuple(closures or ()),
        independent=independent,
        inertia_power=inertia_power,
        parameters=tuple(data.get("parameters") or ()),
        source=col.source,
        notes=tuple(col.notes),
    )


def _independent(col: Collector, indep_raw: Any, chains: list[Chain], closed: bool) -> tuple[str, ...]:
    """The independent joint set: every joint of a serial model; as listed, or chosen later, for a closed chain."""
    all_joints = [f"{c.name}/{lk.joint.name}" for c in chains for lk in c.links if lk.joint.moving]
    if chains and not all_joints:
        col.add("chain", "at least one moving joint", "only fixed joints")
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
    if not closed and indep_raw is not None and sorted(independent) != sorted(all_joints):
        col.add("independent", "every joint of a serial model (no closures, no mimic joints): " + ", ".join(all_joints), list(independent))
    if not closed:
        return tuple(all_joints)
    if indep_raw is None:
        return ()  # chosen when the closure is validated (impulsekit.modeling.sx.closure)
    return independent
