"""Subcommand ``view``: serve a model as an interactive 3-D scene in the browser (viser).

Everything is checked and computed (posture, map, optimum, URDF meshes) before the server
starts, so bad input exits with status 2 and leaves nothing running; the server then runs
until Ctrl-C.
"""

from __future__ import annotations

import os
import signal
import sys

from impulsekit.cli.analysis import POLICY_HELP
from impulsekit.cli.common import MODEL_HELP, add_mass_arg, floats_n, mass_arg
from impulsekit.core.errors import InputError


def _map(args, model):
    """The ImpulseMap or ImpulseVolume that ``--map`` asks for, or None."""
    if not args.map:
        return None
    from impulsekit.analysis import grid, impulse_map, impulse_volume

    if not args.step > 0:
        raise InputError(f"--step: expected a positive grid step in m, got {args.step}")
    b = floats_n(args.map, "--map", (4, 6) if model.task_dim == 3 else 4)
    task = dict(direction=args.direction_vector, speed=args.speed, workpiece_mass=mass_arg(args)[0], restitution=args.restitution)
    if len(b) == 6:
        if args.plane:
            raise InputError("--map: give XMIN,XMAX,YMIN,YMAX with --plane, or XMIN,...,ZMAX for 3-D slices, not both")
        return impulse_volume(model, grid(b[0], b[1], args.step), grid(b[2], b[3], args.step), grid(b[4], b[5], args.step), args.policy, **task)
    if model.task_dim == 3 and not args.plane:
        raise InputError(f"--map: {model.name} is a spatial arm: give --plane xy|xz|yz|NX,NY,NZ:PX,PY,PZ with UMIN,UMAX,VMIN,VMAX, "
                         "or XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX for slices z = const")
    return impulse_map(model, grid(b[0], b[1], args.step), grid(b[2], b[3], args.step), args.policy, plane=args.plane, **task)


def _check_host(host: str) -> None:
    """``--host`` must be an address literal (or ``localhost``): a name would be looked up in DNS,
    which on a machine without a network blocks before the server starts (and Ctrl-C with it)."""
    import ipaddress

    if host == "localhost":
        return
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise InputError(f"--host {host}: expected an IP address of this machine (127.0.0.1, ::1, 0.0.0.0 for every interface) "
                         "or localhost") from None


def cmd_view(args) -> int:
    from impulsekit.model import load
    from impulsekit.viewer import view
    from impulsekit.viewer.scene import serve_forever

    # Ctrl-C must reach us even when whoever started us ignored or blocked SIGINT (both are
    # inherited across exec: process supervisors, test runners and job shells do it); restored
    # before the address is printed, so that a Ctrl-C sent once it is seen is never lost
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    model = load(args.model)
    if args.plane and not args.map:
        raise InputError("--plane: only with --map")
    args.direction_vector = floats_n(args.direction, "--direction", model.task_dim) if args.direction else None
    _check_host(args.host)
    if not 0 <= args.port <= 65535:
        raise InputError(f"--port: expected 0 (any free port) to 65535, got {args.port}")
    q = floats_n(args.q, "--q", model.n) if args.q else None
    v = view(model, q, geometry=args.geometry, map=_map(args, model), optimum=args.optimum, urdf=args.urdf,
             direction=args.direction_vector, speed=args.speed, workpiece_mass=mass_arg(args)[0], restitution=args.restitution,
             host=args.host, port=args.port, open_browser=not args.no_browser)
    clean = serve_forever(v, on_ready=lambda: print(f"impulsekit view: serving {model.name} at {v.url} (Ctrl-C to stop)", flush=True))
    print("impulsekit view: stopped", file=sys.stderr)
    if not clean:  # the server's threads did not stop: do not let interpreter shutdown wait for them
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    return 0


def register(sub) -> None:
    """Add the ``view`` subcommand.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    p = sub.add_parser("view", help="serve an interactive 3-D scene of a model in the browser",
                       description="Serve MODEL as an interactive 3-D scene in the browser (viser, the `view` extra): the arm at "
                       "the posture, the contact point and the saw direction, joint sliders that update the impulse live, and "
                       "optionally the impulse geometry (eqs. 15, 17, 18), a workspace map and an optimum or a stroke (animated). "
                       "Runs until Ctrl-C.")
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    p.add_argument("--q", metavar="Q1,Q2,...", help="posture, rad (default: the optimum's, else the middle of the joint limits)")
    p.add_argument("--geometry", action="store_true", help="draw Walker's ellipsoid and the normalised impulse geometry at the contact")
    p.add_argument("--map", metavar="XMIN,XMAX,YMIN,YMAX[,ZMIN,ZMAX]",
                   help="draw F_imp over a workspace grid as coloured tiles (spatial arms: with --plane, or 6 numbers for z-slices)")
    p.add_argument("--step", type=float, default=0.05, metavar="M", help="grid step of --map, m (default 0.05)")
    p.add_argument("--plane", metavar="PLANE", help="spatial arms: the plane of --map (xy, xz, yz or NX,NY,NZ:PX,PY,PZ)")
    p.add_argument("--policy", metavar="POLICY", help="--map: " + POLICY_HELP)
    p.add_argument("--optimum", metavar="RESULT.json", help="show the posture of an `impulsekit optimize` result or animate an "
                   "`impulsekit stroke` result (the JSON file written by --out or printed by --json)")
    p.add_argument("--urdf", metavar="URDF", help="draw the links with this URDF's visual meshes (the URDF the model was derived from)")
    p.add_argument("--direction", metavar="NX,NY[,NZ]", help="saw direction n (default +x)")
    add_mass_arg(p)
    p.add_argument("--speed", type=float, default=0.6, metavar="V", help="saw speed, m/s (default 0.6)")
    p.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution (default 0)")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080, metavar="N", help="port (default 8080, the next free one if taken; 0: any free port)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser (print the address only)")
    p.set_defaults(func=cmd_view)
