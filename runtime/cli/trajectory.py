"""``impulsekit trajectory``: the forward stroke as an optimal control problem under joint torque and velocity limits."""

from __future__ import annotations

import argparse
import json

from impulsekit.cli.common import (
    MODEL_HELP,
    Writer,
    add_line_args,
    add_mass_arg,
    emit_json,
    floats,
    line_arg,
    mass_arg,
    out_dir,
    print_files,
    workpiece_json,
    workpiece_text,
)
from impulsekit.core import sizes
from impulsekit.core.jsonout import json_safe


def _limit(text: str | None, what: str):
    if text is None:
        return None
    t = text.strip().lower()
    if t in ("spec", "none") or t.startswith("spec*"):
        return t
    return floats(text, what)


def _cutting(text: str | None):
    if text is None or text.strip().lower() == "chips":
        return text
    (v,) = floats(text, "--cutting-force") or [None]
    return v


def cmd_trajectory(args) -> int:
    from impulsekit.model import load
    from impulsekit.optimize.trajectory import TrajectoryOptimizer

    sizes.check_count(args.knots, "--knots", sizes.MAX_KNOTS, "knots", "the NLP's memory grows with their square")
    model = load(args.model)
    line = line_arg(args, model)
    h = floats(args.height, "--height")
    mass, defaulted = mass_arg(args)
    out = out_dir(args, create=False)
    res = TrajectoryOptimizer(model).solve(
        x=(line.x0, line.x1), height=h if len(h) > 1 else h[0], origin=line.origin, axis=line.axis, normal=line.height_axis, knots=args.knots, objective=args.objective,
        effort=_limit(args.torque_limits, "--torque-limits"), velocity=_limit(args.velocity_limits, "--velocity-limits"),
        cutting_force=_cutting(args.cutting_force), workpiece_mass=mass, rest=args.rest, policy=args.policy,
    )
    files: list[str] = []
    if out is not None:
        w = Writer(out)
        try:
            tag = f"{model.name}_trajectory"
            w.path(f"{tag}.json").write_text(json.dumps(json_safe(res.to_dict()), indent=2) + "\n")
            if res.success:
                res.write_csv(w.path(f"{tag}.csv"))
                from impulsekit.plotting.trajectory import plot_trajectory

                plot_trajectory(model, res, w.path(f"{tag}.png"))
            files = w.commit()
        finally:
            w.discard()
    if args.json:
        emit_json({**res.to_dict(), "line": line.to_dict(), "workpiece": workpiece_json(mass, defaulted), "files": files})
    else:
        print(f"{model.name}: {res.status}: {res.message}")
        print(f"  {line.describe()}")
        print(f"  workpiece {workpiece_text(mass, defaulted)}")
        cs = res.constant_speed
        if cs is not None and res.success:
            print(f"  constant-speed stroke of the posture policy within the same limits: {cs['max_speed']:.4g} m/s at height "
                  f"{cs['height']:.4g} m, {cs['impulse_per_chip_mean']:.4g} N s per chip (optimised: {res.total_impulse / res.chip_impulse.size:.4g})")
        if res.between_knots is not None:
            from impulsekit.optimize.trajectory_check import describe

            print("  " + describe(res.between_knots))
        binding = sorted({f"{a['kind']} of {a['joint']}" if a["joint"] else a["kind"] for a in res.active_constraints})
        if binding:
            print("  active limits: " + ", ".join(binding))
        print_files(files)
    return 0 if res.success else 1


def register(sub) -> None:
    """Add the ``trajectory`` subcommand.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    t = sub.add_parser("trajectory", help="optimise the whole forward stroke under joint torque and velocity limits (IPOPT)",
                       description="The forward sawing stroke as an optimal control problem: the contact follows the saw line, the joint "
                       "trajectory, velocities and torques are decision variables within the joint position, velocity and effort limits; "
                       "chips one every d_saw (1 mm). Compared with the best constant-speed stroke of the posture policy within the same limits.")
    t.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    add_line_args(t)
    t.add_argument("--line", dest="x", default=argparse.SUPPRESS, metavar="X0,X1", help="the older spelling of --x")
    t.add_argument("--height", default="-0.3", metavar="H|HMIN,HMAX", help="the stroke height, m along --height-axis, or bounds on it (default -0.3)")
    t.add_argument("--torque-limits", metavar="spec|spec*F|none|T[,T,...]", help="effort limits, N m (default: the spec's)")
    t.add_argument("--velocity-limits", metavar="spec|spec*F|none|W[,W,...]", help="joint velocity limits, rad/s (default: the spec's)")
    t.add_argument("--objective", choices=("total", "min", "power"), default="total",
                   help="maximise the total (default) or the minimum impulse over the chips, or the mean power into them")
    t.add_argument("--knots", type=int, default=40, metavar="K", help="knots along the stroke (default 40)")
    t.add_argument("--cutting-force", metavar="N|chips", help="the workpiece's push back on the saw: a force in N, or chips (F_imp v / d_saw)")
    add_mass_arg(t)
    t.add_argument("--rest", action="store_true", help="start and end the stroke at rest")
    t.add_argument("--policy", metavar="POLICY", help="posture policy of the warm start and the constant-speed comparison")
    t.add_argument("--out", metavar="DIR", help="write the result as JSON, the trajectory as CSV and a figure into DIR")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.set_defaults(func=cmd_trajectory)
