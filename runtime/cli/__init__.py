"""The ``impulsekit`` command line.

Errors from bad input print one line per problem on stderr and exit with status 2; no
traceback, nothing half-written. ``--json`` prints one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import re
import sys
import time
from pathlib import Path

from impulsekit.core.errors import (
    ImpulsekitError,
    InputError,
    UsageError,  # noqa: F401  (re-exported)
)

log = logging.getLogger("impulsekit")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse's own convention too)
        self.exit(2, f"{self.prog}: error: {message}\n")


def floats(text: str, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise UsageError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not vals:
        raise UsageError(f"{what}: expected comma-separated numbers, got nothing")
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{what}: expected finite numbers, got {text!r}")
    return vals


def emit_json(obj) -> None:
    """One JSON object on stdout; inf and nan as the strings "inf" and "nan" (strict JSON)."""
    from impulsekit.core.jsonout import json_safe

    print(json.dumps(json_safe(obj), indent=2))


# ----------------------------------------------------------------------------- derive


def cmd_derive(args) -> int:
    from impulsekit.modeling.export import derive
    from impulsekit.modeling.spec import load_spec

    xyz = tuple(_xyz(args.contact_xyz)) if args.contact_xyz else None
    spec = load_spec(args.spec, contact_link=args.contact_link, contact_xyz=xyz)
    out = Path(args.out) if args.out else Path("generated") / spec.name
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        if not args.quiet:
            print(f"[{time.perf_counter() - t0:6.2f} s] {spec.name}: {msg}", file=sys.stderr, flush=True)

    path = derive(spec, out, progress=progress)
    print(f"{spec.name}: {len(spec.joints)} joints, wrote {path} in {time.perf_counter() - t0:.2f} s")
    return 0


def _xyz(text: str) -> list[float]:
    v = floats(text, "--contact-xyz")
    if len(v) != 3:
        raise UsageError(f"--contact-xyz: expected 3 numbers, got {len(v)}")
    return v


# ----------------------------------------------------------------------------- impulse


def _mass_arg(text: str):
    from impulsekit.model import workpiece_inverse_mass

    workpiece_inverse_mass(text)  # validates
    return text


def cmd_impulse(args) -> int:
    from impulsekit.model import load
    model = load(args.model)
    q = floats(args.q, "--q")
    if len(q) != model.n:
        raise InputError(f"--q: expected {model.n} joint values ({', '.join(model.independent)}), got {len(q)}")
    d = floats(args.direction, "--direction") if args.direction else [1.0] + [0.0] * (model.task_dim - 1)
    if len(d) != model.task_dim:
        raise InputError(f"--direction: expected {model.task_dim} components, got {len(d)}")
    if math.sqrt(sum(x * x for x in d)) < 1e-12:
        raise InputError(f"--direction: expected a non-zero vector, got {args.direction}")
    if not math.isfinite(args.speed) or args.speed < 0:
        raise InputError(f"--speed: expected a non-negative speed in m/s, got {args.speed}")
    rep = model.impulse_report(q, d, speed=args.speed, workpiece_mass=_mass_arg(args.mass), restitution=args.restitution)
    from impulsekit.model import MATERIALS, workpiece_inverse_mass

    inv = workpiece_inverse_mass(args.mass)
    result = {
        "model": model.name,
        "joints": dict(zip(model.independent, q)),
        "direction": d,
        "speed": args.speed,
        "workpiece_mass": math.inf if inv == 0 else 1.0 / inv,
        "material": args.mass if args.mass in MATERIALS else None,
        "restitution": args.restitution,
        "impulse": rep.impulse,
        "impulse_vector": rep.impulse_vector,
        "arm_effective_mass": rep.effective_mass,
        "velocity_jump": rep.velocity_jump,
        "contact_point": model.contact_position(q),
        "singular": rep.singular,
    }
    if args.json:
        emit_json(result)
        return 0
    unit = "kg"
    mass = "rigid wall" if inv == 0 else f"{1 / inv:g} {unit}"
    print(f"{model.name} at q = [{', '.join(f'{v:g}' for v in q)}], contact point {_fmt(result['contact_point'])} m")
    print(f"  direction {_fmt(d)}  speed {args.speed:g} m/s  workpiece {mass}  restitution {args.restitution:g}")
    print(f"  impulse F_imp       {rep.impulse:.6g} N s")
    print(f"  arm effective mass  {rep.effective_mass:.6g} kg")
    print(f"  impulse vector      {_fmt(rep.impulse_vector)} N s (on the arm)")
    print(f"  joint velocity jump {_fmt(rep.velocity_jump)}")
    if rep.singular:
        print("  singular: the arm cannot move along this direction at this posture", file=sys.stdout)
    return 0


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def cmd_models(args) -> int:
    from impulsekit.catalog import bundled_models
    from impulsekit.model import load
    names = bundled_models()
    if args.json:
        emit_json({"bundled": names})
    else:
        for name in names:
            m = load(name)
            kind = "planar" if m.planar else "spatial"
            if m.closed:
                print(f"{name}: closed chain, {m.n_joints} joints, {m.n} independent ({', '.join(m.independent)}), {kind}")
            else:
                print(f"{name}: {m.n} joints ({', '.join(m.joints)}), {kind}")
    return 0


# ----------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="impulsekit",
        description="Derive arm dynamics symbolically (KIC form), generate casadi functions, and evaluate the "
        "external impulse an arm delivers to a workpiece (the effective-mass model of sawing).",
    )
    p.add_argument("-v", "--verbose", action="store_true", help="log what the library does")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    d = sub.add_parser("derive", help="derive a model from a spec (TOML or URDF) into generated/<model>/",
                       description="Validate SPEC, derive the symbolic KIC model and write its casadi functions and manifest.")
    d.add_argument("spec", metavar="SPEC", help="spec file: .toml (DESIGN.md section 5) or .urdf (one serial chain)")
    d.add_argument("--out", metavar="DIR", help="output directory (default: generated/<model>/)")
    d.add_argument("--contact-link", metavar="LINK", help="URDF only: link carrying the contact point (default: the last link)")
    d.add_argument("--contact-xyz", metavar="X,Y,Z", help="URDF only: contact point in that link's frame (default 0,0,0)")
    d.add_argument("--quiet", action="store_true", help="no progress lines")
    d.set_defaults(func=cmd_derive)

    i = sub.add_parser("impulse", help="impulse at one posture (eqs. 12, 19)",
                       description="Evaluate the impulse measure F_imp, the impulse vector and the arm's effective mass at a posture.")
    i.add_argument("model", metavar="MODEL", help="bundled model name or generated/<model>/ directory")
    i.add_argument("--q", required=True, metavar="Q1,Q2,...", help="joint values (rad or m), one per joint")
    i.add_argument("--direction", metavar="NX,NY[,NZ]", help="contact normal / saw direction (default +x)")
    i.add_argument("--speed", type=float, default=0.6, metavar="V", help="contact speed along the direction, m/s (default 0.6)")
    i.add_argument("--mass", default="wall", metavar="KG|soft|hard|wall",
                   help="workpiece effective mass: kg, soft (0.35), hard (0.7) or wall (rigid, default)")
    i.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution in [0, 1] (default 0)")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=cmd_impulse)

    mo = sub.add_parser("models", help="list the bundled models")
    mo.add_argument("--json", action="store_true")
    mo.set_defaults(func=cmd_models)

    from impulsekit.cli import analysis, experiment, export, optimize

    for mod in (analysis, optimize, export, experiment):
        mod.register(sub)
    return p




_NEGATIVE = re.compile(r"^-\.?\d")


def _glue_negative_values(argv: list[str]) -> list[str]:
    """``--q -0.3,1,0`` -> ``--q=-0.3,1,0``: argparse would take a leading minus for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok.startswith("--") and "=" not in tok and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_glue_negative_values(list(sys.argv[1:] if argv is None else argv)))
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except ImpulsekitError as exc:
        for line in exc.lines():
            print(f"impulsekit {args.command}: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("impulsekit: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. piped into head: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
