"""``impulsekit export-c``: a model's functions as a self-contained C99 package (see :mod:`impulsekit.codegen.package`)."""

from __future__ import annotations

import json


def cmd_export_c(args) -> int:
    from impulsekit.codegen.package import EXPORT_JSON, check_out_dir, export_package
    from impulsekit.codegen.plan import ordered_functions
    from impulsekit.compiled import export_c, model_artifact

    functions = None
    if args.functions:
        functions = [name for item in args.functions for name in item.replace(",", " ").split()]
    options = {"precision": args.precision, "checks": args.checks, "step": args.step, "measure": args.measure, "caller_work": args.work == "caller",
               "loop": args.loop, "extras": [name for item in args.extra or () for name in item.replace(",", " ").split()]}
    if not any(v for k, v in options.items() if k != "precision") and args.precision == "double":
        path = export_c(args.model, args.out, prefix=args.prefix, functions=functions)  # a bad --out fails before loading
    else:
        check_out_dir(args.out)  # a bad --out fails before loading
        path = export_package(model_artifact(args.model), args.out, prefix=args.prefix, functions=functions, **options)
    info = json.loads((path / EXPORT_JSON).read_text())
    names = ordered_functions(info["functions"])
    print(f"{info['model']}: {len(names)} functions ({', '.join(names)}) as C with prefix {info['prefix']} in {path}")
    print(f"  build: make -j2 -C {path}    run: {path / 'example'}")
    return 0


def register(subparsers) -> None:
    """Add the ``export-c`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    p = subparsers.add_parser(
        "export-c",
        help="write a model's functions as a self-contained C99 package (header, sources, Makefile, example)",
        description="Write MODEL's casadi functions as C99 for a controller: one documented header, one source file per "
        "function and a common one (libm only, no allocation, re-entrant), a Makefile for a static and a shared library, an example program "
        "that prints the impulse at a posture, and a README. Deterministic: the same model gives the same bytes.",
    )
    p.add_argument("model", metavar="MODEL", help="bundled model name or generated/<model>/ directory")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: new, empty, or a previous export (replaced whole; nothing half-written)")
    p.add_argument("--prefix", metavar="NAME",
                   help="prefix of every C symbol (default: the model name); give each model its own to link several into one program")
    p.add_argument("--functions", nargs="+", metavar="NAME",
                   help="functions to export, space or comma separated (default: all; e.g. impulse inverse_dynamics contact_jacobian)")
    p.add_argument("--precision", choices=("double", "float"), default="double",
                   help="the C type of every real (default double); float uses float literals and sinf/cosf/sqrtf, for an FPU "
                   "with single precision only (Cortex-M4F), and states each function's measured error against double in the "
                   "header (compiles the package with the host compiler at export)")
    p.add_argument("--checks", action="store_true",
                   help="the typed functions check their inputs (NULL, NaN/inf, domains, joint limits) and the result (singular, "
                   "non-finite) and return documented codes; outputs may alias inputs (default: no checks, return 0)")
    p.add_argument("--step", action="store_true",
                   help="add <prefix>_step: torque with the cutting load, contact position, velocity and drift, impulse and "
                   "mobility from one evaluation (common subexpressions shared), for a controller's cycle")
    p.add_argument("--work", choices=("stack", "caller"), default="stack",
                   help="where casadi's intermediate values live: on the stack (default) or in the caller's work array "
                   "(<PREFIX>_<FUNCTION>_WORK reals, then required); the stack then shrinks when built with -Os, -O1 or "
                   "-O2 -fno-tree-pre -fno-gcse (gcc's -O2 loads them back into spill slots)")
    p.add_argument("--extra", nargs="+", metavar="NAME",
                   help="functions built at export from the model's own by casadi's differentiation (serial models): "
                   "spatial_jacobian (the contact frame's 6 x n Jacobian and its drift J' q'), coriolis (C(q, q') of the "
                   "Christoffel symbols, C q' the velocity term)")
    p.add_argument("--loop", action="store_true",
                   help="add loop.c (make loop): a fixed-step computed-torque loop tracking a 'trajectory' CSV on an arm simulated "
                   "with the model's forward dynamics, printing its tracking error (serial models; adds the functions it calls)")
    p.add_argument("--measure", action="store_true",
                   help="compile each function with the host compiler at export and state its stack (-fstack-usage) and .text in the header")
    p.set_defaults(func=cmd_export_c)
