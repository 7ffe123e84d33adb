"""Subcommands ``derive``, ``impulse`` and ``models``: make a model, evaluate it at one
posture (eqs. 12, 19), and list the models the search path can see."""

from __future__ import annotations

import argparse
import dataclasses
import math
import shutil
import sys
import time
from pathlib import Path

from impulsekit.cli.common import (
    IGNORE_LIMITS_HELP,
    JSON_HELP,
    MODEL_HELP,
    add_mass_arg,
    direction_arg,
    direction_text,
    emit_json,
    floats,
    floats_n,
    fmt,
    mass_arg,
    workpiece_json,
    workpiece_text,
)
from impulsekit.core.errors import ImpulsekitError, InputError, UsageError

# ----------------------------------------------------------------------------- derive


MAX_JOINTS_HELP = ("refuse a spec with more than N joints before deriving anything (default 40, "
                   "impulsekit.modeling.derive.DEFAULT_MAX_JOINTS; 0: no limit). Derivation time grows with the "
                   "joint count (measured in bench/reports/scaling.md, up to 60 joints in bench/reports/derive_memory.md)")


def _expect(spec) -> str:
    """A coarse duration class from the measurements quoted in MAX_JOINTS_HELP."""
    n = len(spec.joints) * (1 if spec.planar else 2) * (2 if spec.closures else 1)
    return "seconds" if n <= 40 else "under a minute" if n <= 80 else "a minute or more"


class _Progress:
    """Derive's progress on stderr: one line rewritten in place on a terminal, one line per stage
    with --verbose elsewhere, nothing with --quiet (or when stderr is not a terminal)."""

    def __init__(self, name: str, args):
        self.name, self.t0 = name, time.perf_counter()
        self.tty, self.quiet = sys.stderr.isatty(), bool(args.quiet)
        self.on = not args.quiet and (self.tty or bool(getattr(args, "verbose", False)))
        self.width = 0

    def say(self, msg: str) -> None:
        """A line that stays (the expected size): on stderr unless --quiet."""
        self.clear()
        if not self.quiet:
            print(f"{self.name}: {msg}", file=sys.stderr, flush=True)

    def __call__(self, msg: str) -> None:
        if not self.on:
            return
        line = f"[{time.perf_counter() - self.t0:7.1f} s] {self.name}: {msg}"
        if self.tty:
            line = line[: shutil.get_terminal_size((100, 24)).columns - 1]  # a wrapped line cannot be rewritten
            pad = max(0, self.width - len(line))
            self.width = len(line)
            print("\r" + line + " " * pad, end="", file=sys.stderr, flush=True)
        else:
            print(line, file=sys.stderr, flush=True)

    def clear(self) -> None:
        if self.on and self.tty and self.width:
            print("\r" + " " * self.width + "\r", end="", file=sys.stderr, flush=True)
            self.width = 0


def _size(spec) -> str:
    """The model's size as derive states it before starting."""
    bodies = sum(1 for c in spec.chains for lk in c.links if lk.mass > 0)
    kind = ("planar" if spec.planar else "spatial") + (f", {len(spec.closures)} closure(s)" if spec.closures else ", serial")
    kind += f", {len(spec.mimics)} mimic joint(s)" if spec.mimics else ""
    return (f"{len(spec.joints)} joints, {bodies} bodies with mass, {kind}; expect {_expect(spec)} "
            "(stages: kinematics, dynamics, translation, functions, files)")


def _pairs(values: list[str] | None, sep: str, option: str, form: str) -> dict[str, str]:
    """``NAME:=VALUE`` (or ``PKG=DIR``) options as a dict; a malformed one is a usage error naming it."""
    out: dict[str, str] = {}
    for v in values or []:
        name, found, value = v.partition(sep)
        if not found or not name:
            raise UsageError(f"{option}: expected {form}, got {v!r}")
        out[name] = value
    return out


def cmd_derive(args) -> int:
    from impulsekit.modeling.derive import DEFAULT_MAX_JOINTS, derive
    from impulsekit.modeling.export import check_model_folder, omitted_functions
    from impulsekit.modeling.spec import NAME_RE, load_spec

    xyz = tuple(floats_n(args.contact_xyz, "--contact-xyz", 3)) if args.contact_xyz else None
    if args.max_joints is not None and args.max_joints < 0:
        raise UsageError(f"--max-joints: expected a joint count >= 0 (0: no limit), got {args.max_joints}")
    limit = DEFAULT_MAX_JOINTS if args.max_joints is None else (args.max_joints or None)
    xacro_args = _pairs(args.xacro_arg, ":=", "--xacro-arg", "NAME:=VALUE")
    package_paths = _pairs(args.package_path, "=", "--package-path", "PKG=DIR")
    spec = load_spec(args.spec, contact_link=args.contact_link, contact_xyz=xyz, tip=args.tip, base=args.base,
                     xacro_args=xacro_args or None, package_paths=package_paths or None)
    if args.no_armature:
        from impulsekit.modeling.spec.armature import without_armature

        spec = without_armature(spec)
    name, why = _model_name(args, spec, Path(args.spec).suffix.lower())
    if name != spec.name:
        spec = dataclasses.replace(spec, name=name)
    if spec.reader:  # which reader read a robot description, and what it holds that the model does not use
        print(f"{spec.name}: read with {spec.reader}", file=sys.stderr)
    for item in spec.skipped:
        print(f"{spec.name}: skipped: {item}", file=sys.stderr)
    for note in spec.notes:  # what reading the spec lumped, locked or left unlimited
        print(f"{spec.name}: {note}", file=sys.stderr)
    out = Path(args.out) if args.out else Path("generated") / spec.name
    check_model_folder(out)  # before the spec is even sized: a refused folder costs nothing
    progress = _Progress(spec.name, args)
    if limit is None or len(spec.joints) <= limit:
        progress.say(_size(spec))
    t0 = time.perf_counter()
    try:
        path = derive(spec, out, progress=progress, max_joints=limit, inertia_power=args.inertia_power)
    finally:
        progress.clear()
    chosen = spec if args.inertia_power is None else dataclasses.replace(spec, inertia_power=args.inertia_power)
    for function, reason in omitted_functions(chosen).items():
        print(f"{spec.name}: {function} {reason}", file=sys.stderr)
    if why:
        print(f"model name {spec.name}: {why}")
    if out.name != spec.name:  # looked up by one name, reporting another: say so (a TOML's name is its author's)
        print(f"model name {spec.name}: the folder {out} has another name: the model is found by that path and reports itself as "
              f"{spec.name} (--out .../{spec.name} or --name {out.name if NAME_RE.fullmatch(out.name) else 'NAME'} makes them one)")
    print(f"{spec.name}: {len(spec.joints)} joints, wrote {path} in {time.perf_counter() - t0:.2f} s")
    return 0


def _model_name(args, spec, suffix: str) -> tuple[str, str | None]:
    """(the model's name, how it was chosen or None for a TOML's own): ``--name``, else for a robot
    description alone (URDF, xacro, MJCF) the ``--out`` folder's name when it is a model name, else the
    reader's rule. The name a model is looked up by (its folder's) and the one it reports (manifest,
    functions, C banners) are then one."""
    from impulsekit.modeling.spec import NAME_RE

    if args.name is not None:
        if not NAME_RE.fullmatch(args.name):
            raise UsageError(f"--name: expected a model name [a-z][a-z0-9_]*, got {args.name!r}")
        return args.name, "--name"
    if suffix == ".toml":
        return spec.name, None
    if args.out and NAME_RE.fullmatch(Path(args.out).name):
        return Path(args.out).name, "the --out folder's name"
    if suffix == ".xml":
        from impulsekit.modeling.spec.mjcf_spec import MJCF_NAME_RULE

        return spec.name, MJCF_NAME_RULE
    from impulsekit.modeling.spec.parse import URDF_NAME_RULE

    return spec.name, URDF_NAME_RULE


# ----------------------------------------------------------------------------- impulse


def _impulse_inputs(args, model) -> tuple[list[float], list[float], list[float] | None]:
    q = floats(args.q, "--q")
    if len(q) != model.n:
        raise InputError(f"--q: expected {model.n} joint values ({', '.join(model.independent)}), got {len(q)}")
    d, given = direction_arg(args.direction, model.task_dim)
    if not math.isfinite(args.speed) or args.speed < 0:
        raise InputError(f"--speed: expected a non-negative speed in m/s, got {args.speed}")
    return q, d, given


UNITS = {"joints": "rad or m (per joint type)", "direction": "unit vector", "speed_m_s": "m/s", "impulse_Ns": "N s",
         "impulse_vector_Ns": "N s", "arm_effective_mass_kg": "kg", "velocity_jump": "rad/s or m/s (per joint)", "contact_point_m": "m"}


def cmd_impulse(args) -> int:
    from impulsekit.model import load

    model = load(args.model)
    q, d, given = _impulse_inputs(args, model)
    mass, defaulted = mass_arg(args)
    check = not args.ignore_limits
    rep = model.impulse_report(q, d, speed=args.speed, workpiece_mass=mass, restitution=args.restitution, check_limits=check)
    result = {
        "model": model.name,
        "joints": dict(zip(model.independent, q)),
        "limits_checked": check,
        "direction": d,
        "speed_m_s": args.speed,
        "workpiece": workpiece_json(mass, defaulted),
        "restitution": args.restitution,
        "impulse_Ns": rep.impulse,
        "impulse_vector_Ns": rep.impulse_vector,
        "arm_effective_mass_kg": rep.effective_mass,
        "velocity_jump": dict(zip(model.independent, rep.velocity_jump)),
        "contact_point_m": model.contact_position(q, check_limits=check),
        "singular": rep.singular,
        "units": UNITS,
    }
    if args.json:
        emit_json(result)
        return 0
    print(f"{model.name} at q = [{', '.join(f'{v:g}' for v in q)}], contact point {fmt(result['contact_point_m'])} m")
    print(f"  direction {direction_text(d, given)}  speed {args.speed:g} m/s  workpiece {workpiece_text(mass, defaulted)}  "
          f"restitution {args.restitution:g}")
    if not check:
        print("  joint limits not checked (--ignore-limits)")
    print(f"  impulse F_imp       {rep.impulse:.6g} N s")
    print(f"  arm effective mass  {rep.effective_mass:.6g} kg")
    print(f"  impulse vector      {fmt(rep.impulse_vector)} N s (on the arm)")
    print(f"  joint velocity jump {fmt(rep.velocity_jump)}")
    if rep.singular:
        print("  singular: the arm cannot move along this direction at this posture")
    return 0


# ----------------------------------------------------------------------------- models


def _describe(path: Path) -> dict:
    """What a model folder holds (loaded and verified); a folder that fails to load says why."""
    from impulsekit.model import load

    try:
        m = load(path)
    except ImpulsekitError as exc:
        return {"error": "; ".join(exc.lines())}
    return {"joints": list(m.joints), "independent": list(m.independent), "closed": bool(m.closed), "planar": bool(m.planar),
            "loops": bool(m.spec.get("closures")), "mimic": [e["joint"] for e in m.manifest.get("mimic", [])],
            # which reader read the robot description (none recorded: a TOML spec of inline links), and what it left out
            "reader": m.manifest.get("reader"), "skipped": list(m.manifest.get("skipped", [])),
            "armature": any(m.manifest.get("armature", []))}


def _summary(e: dict) -> str:
    if "error" in e:
        return f"cannot be loaded: {e['error']}"
    return _kind(e) + _provenance(e)


def _provenance(e: dict) -> str:
    """``; read with ..., skipped ...`` for a model read from a robot description; empty for an inline TOML spec."""
    out = f"; read with {e['reader']}" if e.get("reader") else ""
    out += "; armature in I*" if e.get("armature") else ""
    if e.get("skipped"):
        out += f"; skipped {'; '.join(e['skipped'])}"
    return out


def _kind(e: dict) -> str:
    kind = "planar" if e["planar"] else "spatial"
    if e["closed"]:
        mimic = f", mimic {', '.join(e['mimic'])}" if e.get("mimic") else ""
        what = "closed chain" if e.get("loops", True) else "serial"
        return f"{what}, {len(e['joints'])} joints, {len(e['independent'])} independent ({', '.join(e['independent'])}){mimic}, {kind}"
    return f"{len(e['joints'])} joints ({', '.join(e['joints'])}), {kind}"


def _entries() -> list[dict]:
    """One entry per model folder, in search order. A folder reached through two entries of
    the search path (./generated is the bundled folder in a source checkout) is listed once,
    with every origin."""
    from impulsekit.catalog import visible_models

    found = visible_models()
    winner = {f.name: f for f in found if f.wins}
    entries: dict[tuple[str, str], dict] = {}
    for f in found:
        key = (f.name, str(f.path))
        if key in entries:
            entries[key]["also_found_as"].append(f.origin)
            continue
        e = {"name": f.name, "origin": f.origin, "also_found_as": [], "path": str(f.path), "wins": f.wins,
             "shadowed_by": None if f.wins else str(winner[f.name].path)}
        entries[key] = e | _describe(f.path) if f.wins else e
    return list(entries.values())


def cmd_models(args) -> int:
    from impulsekit.catalog import search_path

    models = _entries()
    roots = [{"origin": origin, "path": str(folder.resolve())} for origin, folder in search_path()]
    if args.json:
        emit_json({"search_path": roots, "models": models})
        return 0
    print("search path, first wins: " + "; ".join(f"{r['origin']} {r['path']}" for r in roots))
    if not models:
        print("no models found (derive one with impulsekit derive SPEC)")
    for e in models:
        what = _summary(e) if e["wins"] else f"shadowed by {e['shadowed_by']}"
        origin = " = ".join([e["origin"], *e["also_found_as"]])
        print(f"{e['name']} [{origin}] {e['path']}: {what}")
    return 0


# ----------------------------------------------------------------------------- registration


def register(sub) -> None:
    """Add the ``derive``, ``impulse`` and ``models`` subcommands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    d = sub.add_parser("derive", help="derive a model from a spec (TOML, URDF or MJCF) into generated/<model>/",
                       description="Validate SPEC, derive the symbolic KIC model and write its casadi functions and manifest.")
    d.add_argument("spec", metavar="SPEC", help="spec file: .toml (the README's 'Describe your arm', docs/guide/own_arm.md), .urdf "
                   "or .urdf.xacro (one serial chain), or .xml (MJCF, read with MuJoCo's compiler, the optional extra impulsekit[mjcf]; "
                   "a robot or a scene that <include>s it); a robot description's model is named after the --out folder, else its "
                   "<robot name> or <mujoco model>")
    d.add_argument("--name", metavar="NAME", help="the model's name, [a-z][a-z0-9_]* (default: the TOML's name; for a URDF the --out "
                   "folder's name when it is one, else the <robot name>); the folder's name should be the same, as a model is looked up by it")
    d.add_argument("--out", metavar="DIR", help="output folder (default: generated/<model>/): a new or empty folder, or a derived "
                   "model's folder holding only what its manifest lists (replaced whole); anything else is refused, untouched")
    d.add_argument("--contact-link", metavar="LINK", help="URDF or MJCF only: link (MJCF: body) carrying the contact point (default: the tip); "
                   "it also picks the branch of a tree when --tip is not given")
    d.add_argument("--tip", metavar="LINK", help="URDF or MJCF only: the chain runs from the root link (MJCF: the world) to LINK (default: the contact link, "
                   "or the only leaf); links off that path are lumped into the chain, moving ones locked at 0")
    d.add_argument("--contact-xyz", metavar="X,Y,Z", help="URDF or MJCF only: contact point in that link's (body's) frame (default 0,0,0)")
    d.add_argument("--base", choices=("fixed", "planar", "floating"), help="URDF or MJCF only: the root link's joint to the world (default fixed; MJCF: a freejoint "
                   "floating, --base fixed welds it): "
                   "planar moves it in the horizontal plane (x, y, yaw), floating frees it (x, y, z, then ZYX Euler angles yaw, pitch, "
                   "roll, singular at pitch = +-90 deg); the joints are named planar.x ... or floating.x ... floating.roll")
    d.add_argument("--xacro-arg", action="append", metavar="NAME:=VALUE",
                   help="a .xacro spec only: the value of its <xacro:arg name>, as xacro takes it (repeatable; the optional "
                   "extra impulsekit[xacro])")
    d.add_argument("--package-path", action="append", metavar="PKG=DIR",
                   help="a .xacro spec only: $(find PKG) is DIR (repeatable); packages not given are looked up as "
                   "<DIR>/<PKG> in each folder of ROS_PACKAGE_PATH")
    d.add_argument("--max-joints", type=int, metavar="N", help=MAX_JOINTS_HELP)
    d.add_argument("--inertia-power", action=argparse.BooleanOptionalAction, default=None,
                   help="build the inertia_power function (P*, n^3 entries) or not; replaces the spec's inertia_power key. "
                   "Default: the spec's key, or, when absent, only up to 30 moving joints (above that P* is most of "
                   "derive's time and memory and no other function needs it)")
    d.add_argument("--no-armature", action="store_true",
                   help="leave every joint's armature (reflected rotor inertia: MJCF armature, TOML armature or rotor_inertia and "
                   "gear_ratio) out of I*: the link-only effective mass, for a compliant drive or to compare with the paper")
    d.add_argument("--quiet", action="store_true", help="no progress (shown on stderr when it is a terminal, or with --verbose)")
    d.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                   help="progress lines on stderr even when it is not a terminal (and log what the library does)")
    d.set_defaults(func=cmd_derive)

    i = sub.add_parser("impulse", help="impulse at one posture (eqs. 12, 19)",
                       description="Evaluate the impulse measure F_imp, the impulse vector and the arm's effective mass at a posture.")
    i.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    i.add_argument("--q", required=True, metavar="Q1,Q2,...", help="joint values (rad or m), one per joint")
    i.add_argument("--direction", metavar="NX,NY[,NZ]", help="contact normal / saw direction, normalised (default +x)")
    i.add_argument("--speed", type=float, default=0.6, metavar="V", help="contact speed along the direction, m/s (default 0.6)")
    add_mass_arg(i)
    i.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution in [0, 1] (default 0)")
    i.add_argument("--ignore-limits", action="store_true", help=IGNORE_LIMITS_HELP)
    i.add_argument("--json", action="store_true", help=JSON_HELP.format(command="impulse"))
    i.set_defaults(func=cmd_impulse)

    mo = sub.add_parser("models", help="list every model the search path can see, where it was found and which one wins",
                        description="List the models found, in search order: each folder of $IMPULSEKIT_PATH, then ./generated, "
                        "then the models bundled with impulsekit. When two folders hold a model of the same name the first wins; "
                        "the others are listed as shadowed by it.")
    mo.add_argument("--json", action="store_true", help=JSON_HELP.format(command="models"))
    mo.set_defaults(func=cmd_models)
