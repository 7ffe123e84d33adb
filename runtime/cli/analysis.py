"""Subcommands ``map``, ``geometry`` and ``profile``: a model's impulse over the workspace
(Figs. 5, 6), its impulse geometry (Fig. 7) and the impulse along a sawing stroke (Fig. 9a)."""

from __future__ import annotations

import numpy as np

from impulsekit.cli.common import (
    IGNORE_LIMITS_HELP,
    JSON_HELP,
    MODEL_HELP,
    OUT_HELP,
    Writer,
    add_line_args,
    add_mass_arg,
    direction_arg,
    direction_text,
    emit_json,
    floats_n,
    line_arg,
    mass_arg,
    out_dir,
    print_files,
    safe_name,
    workpiece_json,
    workpiece_text,
)
from impulsekit.core import sizes
from impulsekit.core.errors import InputError

POLICY_HELP = ("posture policy: a preset (straight_wrist, horizontal_tool for planar 3-joint arms; impulse_optimal, "
               "the IPOPT optimum with the contact pinned) or terms fix:JOINT=VALUE, tool:ANGLE, branch:JOINT>=0, "
               "impulse_optimal:NX/NY, comma-separated (default straight_wrist)")


def _common(p, command: str, files: str, speed: float = 0.6) -> None:
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    p.add_argument("--policy", metavar="POLICY", help=POLICY_HELP)
    add_mass_arg(p)
    p.add_argument("--speed", type=float, default=speed, metavar="V", help=f"saw speed, m/s (default {speed})")
    p.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution (default 0)")
    p.add_argument("--out", metavar="DIR", help=OUT_HELP.format(files=files))
    p.add_argument("--json", action="store_true", help=JSON_HELP.format(command=command))


def _commit(w: Writer | None) -> list[str]:
    return w.commit() if w is not None else []


MAP_UNITS = {"speed_m_s": "m/s", "grid.x_m, grid.y_m, grid.step_m": "m", "mean_impulse_Ns*": "N s", "max.x_m, max.y_m": "m",
             "max.impulse_Ns": "N s", "best_stroke.y_m": "m", "best_stroke.mean_impulse_Ns": "N s"}


def _map_direction(args, model) -> list[float]:
    if args.direction is None:
        return [1.0] + [0.0] * (model.task_dim - 1)
    return floats_n(args.direction, "--direction", model.task_dim)


def _tag(model, policy, mass) -> str:
    return f"{model.name}_{policy.name.replace(':', '-').replace(',', '_').replace('/', '-')}_{mass}"


def _cmd_volume(args, model, d, given, out) -> int:
    """``map --grid3d``: F_imp over a 3-D grid of a spatial arm, written as CSV and drawn as slices."""
    from impulsekit.analysis import grid, impulse_volume

    if model.task_dim != 3:
        raise InputError(f"--grid3d: {model.name} is planar; give its map as --region XMIN,XMAX,YMIN,YMAX")
    mass, defaulted = mass_arg(args)
    b = floats_n(args.grid3d, "--grid3d", 6)
    sizes.check_grid(tuple(sizes.grid_size(b[k], b[k + 1], args.step) for k in (0, 2, 4)), "--step")
    vol = impulse_volume(model, grid(b[0], b[1], args.step), grid(b[2], b[3], args.step), grid(b[4], b[5], args.step), args.policy,
                         direction=d, speed=args.speed, workpiece_mass=mass, restitution=args.restitution)
    w = Writer(out) if out else None
    try:
        if w is not None:
            tag = safe_name(f"{model.name}_{vol.policy.name}_{workpiece_json(mass)['name']}")
            vol.to_csv(w.path(f"{tag}_grid3d.csv"))
            from impulsekit.plotting import spatial

            spatial.plot_volume(vol, w.path(f"{tag}_grid3d_slices.png"))
        files = _commit(w)
    finally:
        if w is not None:
            w.discard()
    stats = {"model": model.name, "posture_policy": vol.policy.name, "workpiece": workpiece_json(mass, defaulted), "speed_m_s": args.speed,
             "direction": d, "restitution": args.restitution,
             "grid3d": {"x_m": b[0:2], "y_m": b[2:4], "z_m": b[4:6], "step_m": args.step, "shape": list(vol.impulse.shape)},
             "reachable_fraction": float(vol.reachable.mean()), "mean_impulse_Ns": vol.mean(), "max": None, "files": files}
    if vol.reachable.any():
        x, y, z, imp = vol.argmax()
        stats["max"] = {"x_m": x, "y_m": y, "z_m": z, "impulse_Ns": imp}
    if args.json:
        emit_json(stats)
        return 0
    print(f"{model.name}: F_imp over the 3-D grid x {b[0]:g}..{b[1]:g}, y {b[2]:g}..{b[3]:g}, z {b[4]:g}..{b[5]:g} m (step {args.step:g}), "
          f"workpiece {workpiece_text(mass, defaulted)}, {args.speed:g} m/s along {direction_text(d, given)}, policy {vol.policy.name}")
    print(f"  reachable {stats['reachable_fraction']:.0%} of {vol.impulse.size} points; mean {stats['mean_impulse_Ns']:.4g} N s")
    if stats["max"]:
        mx = stats["max"]
        print(f"  largest {mx['impulse_Ns']:.4g} N s at ({mx['x_m']:.3g}, {mx['y_m']:.3g}, {mx['z_m']:.3g}) m")
    print_files(files)
    return 0


def cmd_map(args) -> int:
    from impulsekit.analysis import grid, impulse_map
    from impulsekit.model import load
    from impulsekit.planes import parse_plane, up_direction

    model = load(args.model)
    if not args.step > 0:
        raise InputError(f"--step: expected a positive grid step in m, got {args.step}")
    d, given = direction_arg(args.direction, model.task_dim)
    mass, defaulted = mass_arg(args)
    if args.grid3d:
        if args.plane:
            raise InputError("map: give --plane or --grid3d, not both")
        return _cmd_volume(args, model, d, given, out_dir(args, create=False))
    plane = None
    if model.task_dim == 3:
        if not args.plane:
            raise InputError(f"{model.name} is a spatial arm: give --plane xy|xz|yz|NX,NY,NZ:PX,PY,PZ for a map over a plane "
                             "or --grid3d XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX for a 3-D grid")
        plane = parse_plane(args.plane, up_direction(model))
    elif args.plane:
        raise InputError(f"--plane: {model.name} is planar; its map is in its own x-y plane (leave --plane out)")
    xmin, xmax, ymin, ymax = floats_n(args.region, "--region", 4)
    sizes.check_grid((sizes.grid_size(xmin, xmax, args.step), sizes.grid_size(ymin, ymax, args.step)), "--step")
    out = out_dir(args, create=False)
    mp = impulse_map(model, grid(xmin, xmax, args.step), grid(ymin, ymax, args.step), args.policy, direction=d,
                     speed=args.speed, workpiece_mass=mass, restitution=args.restitution, plane=plane)
    w = Writer(out) if out else None
    try:
        if w is not None:
            tag = safe_name(f"{model.name}_{mp.policy.name}_{workpiece_json(mass)['name']}")
            mp.to_csv(w.path(f"{tag}_map.csv"))
            from impulsekit.plotting import figures as plots

            for region in ("all", "upper", "lower") if ymin < 0 < ymax else ("all",):
                plots.plot_map(mp, w.path(f"{tag}_{region}.png"), region=region, stroke="best")
        files = _commit(w)
    finally:
        if w is not None:
            w.discard()
    stats = {
        "model": model.name, "posture_policy": mp.policy.name, "workpiece": workpiece_json(mass, defaulted), "speed_m_s": args.speed,
        "direction": d, "restitution": args.restitution,
        "grid": {"x_m": [float(mp.x[0]), float(mp.x[-1])], "y_m": [float(mp.y[0]), float(mp.y[-1])], "step_m": args.step,
                 "shape": list(mp.impulse.shape)},
        "reachable_fraction": float(mp.reachable.mean()),
        "mean_impulse_Ns": mp.mean(), "mean_impulse_upper_Ns": mp.mean(mp.region("upper")), "mean_impulse_lower_Ns": mp.mean(mp.region("lower")),
        "max": None, "best_stroke": None, "units": MAP_UNITS, "files": files,
    }
    if plane is not None:
        stats["plane"] = plane.to_dict()
    if mp.reachable.any():
        x, y, imp = mp.argmax()
        i, j = int(np.argmin(abs(mp.y - y))), int(np.argmin(abs(mp.x - x)))
        stats["max"] = {"x_m": x, "y_m": y, "impulse_Ns": imp, "joints": dict(zip(model.independent, mp.postures[i, j].tolist()))}
        if plane is not None:
            stats["max"]["point_m"] = plane.points(x, y).tolist()
        try:
            by, bm = mp.best_stroke()
            stats["best_stroke"] = {"y_m": by, "mean_impulse_Ns": bm}
        except InputError:
            pass
    if args.json:
        emit_json(stats)
        return 0
    uv = ("x", "y") if plane is None else ("u", "v")
    print(f"{model.name}: F_imp over {uv[0]} {xmin:g}..{xmax:g}, {uv[1]} {ymin:g}..{ymax:g} m (step {args.step:g}), "
          f"workpiece {workpiece_text(mass, defaulted)}, {args.speed:g} m/s along {direction_text(d, given)}, policy {mp.policy.name}")
    if plane is not None:
        print(f"  {plane.describe()}")
    print(f"  reachable {stats['reachable_fraction']:.0%} of {mp.impulse.size} points; mean {stats['mean_impulse_Ns']:.4g} N s "
          f"(upper {stats['mean_impulse_upper_Ns']:.4g}, lower {stats['mean_impulse_lower_Ns']:.4g})")
    if stats["max"]:
        mx = stats["max"]
        at = f"({mx['x_m']:.3g}, {mx['y_m']:.3g})" if plane is None else "(" + ", ".join(f"{v:.3g}" for v in mx["point_m"]) + ")"
        print(f"  largest {mx['impulse_Ns']:.4g} N s at {at} m")
    if stats["best_stroke"]:
        bs = stats["best_stroke"]
        print(f"  best stroke along {uv[0]} reachable over the whole {uv[0]} range: {uv[1]} = {bs['y_m']:.3g} m, mean {bs['mean_impulse_Ns']:.4g} N s")
    print_files(files)
    return 0


def cmd_geometry(args) -> int:
    from impulsekit.analysis import impulse_geometry
    from impulsekit.model import load
    from impulsekit.optimize.policy import posture_solver

    sizes.check_count(args.samples, "--samples", sizes.MAX_SAMPLES, "samples")
    model = load(args.model)
    mass, defaulted = mass_arg(args)
    check = not args.ignore_limits
    geoms = []
    if args.q:
        for qt in args.q:
            q = floats_n(qt, "--q", model.n)
            geoms.append(("q = [" + ", ".join(f"{v:g}" for v in q) + "]",
                          impulse_geometry(model, q, mass, args.restitution, samples=args.samples, check_limits=check)))
    if args.point:
        solver = posture_solver(model, args.policy)
        for pt in args.point:
            p = floats_n(pt, "--point", model.task_dim)
            q = solver.posture(p)
            geoms.append((f"point ({', '.join(f'{v:g}' for v in p)}) m, policy {solver.policy.name}",
                          impulse_geometry(model, q, mass, args.restitution, samples=args.samples)))
    if not geoms:
        raise InputError("geometry: expected --q Q1,Q2,... or --point X,Y (each may repeat)")
    saw, given = direction_arg(args.direction, model.task_dim)
    out = out_dir(args, create=False)
    w = Writer(out) if out else None
    try:
        if w is not None:
            from impulsekit.plotting import figures as plots

            plots.plot_geometry(model, geoms, w.path(f"{model.name}_geometry.png"), f"{model.name}: impulse geometry (eqs. 15, 17, 18)",
                                saw_direction=saw)
        files = _commit(w)
    finally:
        if w is not None:
            w.discard()
    result = {"model": model.name, "workpiece": workpiece_json(mass, defaulted), "restitution": args.restitution, "direction": saw,
              "limits_checked": check, "postures": [], "units": GEOMETRY_UNITS}
    for label, g in geoms:
        entry = {"label": label, "joints": dict(zip(model.independent, np.asarray(g.q, float).tolist())), "contact_point_m": g.contact_point,
                 "along_direction_kg": g.radius_along(saw),
                 "axes": {which: [{"direction": d.tolist(), "radius": float(r)} for d, r in zip(*g.axes(which))]
                          for which in ("normalized", "normalized_workpiece", "walker")}}
        if model.task_dim == 2:
            entry["area_normalized"] = g.area("normalized")
            entry["area_with_chip"] = g.area("normalized_workpiece")
        result["postures"].append(entry)
    result["files"] = files
    if args.json:
        emit_json(result)
        return 0
    print(f"{model.name}: impulse geometry, workpiece {workpiece_text(mass, defaulted)}, restitution {args.restitution:g}")
    for e in result["postures"]:
        a = e["along_direction_kg"]
        print(f"  {e['label']}: contact {[round(float(v), 4) for v in e['contact_point_m']]} m")
        print(f"    along {direction_text(saw, given)}: F_imp/|v| = {a['normalized_workpiece']:.4g} kg with the chip, {a['normalized']:.4g} kg without; "
              f"Walker radius {a['walker']:.4g}")
        axes = e["axes"]["normalized_workpiece"]
        print("    principal axes with the chip: " + "; ".join(f"{ax['radius']:.4g} kg along {[round(v, 3) for v in ax['direction']]}" for ax in axes))
    print_files(files)
    return 0


GEOMETRY_UNITS = {"contact_point_m": "m", "along_direction_kg.normalized, along_direction_kg.normalized_workpiece": "kg (F_imp / |v|, eqs. 17, 18)",
                  "along_direction_kg.walker": "1/kg (radius of F^T G I*^-2 G^T F <= 1, eq. 15; N s per unit joint-velocity norm)",
                  "axes.normalized, axes.normalized_workpiece": "kg along each principal direction (eigenvectors of G I*^-1 G^T)",
                  "axes.walker": "1/kg along each principal direction (eigenvectors of G I*^-2 G^T)",
                  "area_normalized, area_with_chip": "kg^2 (area of the planar polar curve, closed form)"}
PROFILE_UNITS = {"speed_m_s": "m/s", "x_m": "m", "period_s, chip_interval_s": "s", "strokes.height_m": "m", "strokes.mean_impulse_Ns": "N s"}


def cmd_profile(args) -> int:
    from impulsekit.analysis import stroke_profile
    from impulsekit.model import load

    model = load(args.model)
    mass, defaulted = mass_arg(args)
    heights = [float(h) for h in floats_n(args.height, "--height", tuple(range(1, 9)))]
    line = line_arg(args, model)
    x0, x1 = line.x0, line.x1
    out = out_dir(args, create=False)
    profiles = []
    for k, h in enumerate(heights):
        p = stroke_profile(model, h, x0, x1, speed=args.speed, period=args.period, workpiece_mass=mass, policy=args.policy,
                           restitution=args.restitution, cycles=args.cycles, origin=line.origin, axis=line.axis, height_axis=line.height_axis)
        profiles.append((f"stroke {k + 1}", p, ["-", "--", "-.", ":"][k % 4]))
    w = Writer(out) if out else None
    try:
        if w is not None:
            from impulsekit.plotting import figures as plots

            for _, p, _ in profiles:
                p.to_csv(w.path(f"{model.name}_profile_y{p.height:+.3f}.csv"))
            plots.plot_profiles(profiles, w.path(f"{model.name}_profiles.png"), f"{model.name}: impulse profile of a sawing stroke")
        files = _commit(w)
    finally:
        if w is not None:
            w.discard()
    p0 = profiles[0][1]
    res = {"model": model.name, "posture_policy": p0.policy.name, "workpiece": workpiece_json(mass, defaulted), "speed_m_s": args.speed,
           "restitution": args.restitution, "x_m": [x0, x1], "chip_interval_s": p0.chip_interval, "period_s": p0.period,
           "origin_m": list(p0.origin), "axis": list(p0.axis), "height_axis": list(p0.height_axis), "line": line.to_dict(),
           "strokes": [{"height_m": p.height, "mean_impulse_Ns": p.mean(), "fully_reachable": p.fully_reachable(),
                        "chips": int(p.cutting.sum() // p.cycles)} for _, p, _ in profiles], "units": PROFILE_UNITS, "files": files}
    if args.json:
        emit_json(res)
        return 0
    print(f"{model.name}: stroke at {args.speed:g} m/s, period {p0.period:g} s, chip every {p0.chip_interval * 1e3:.3g} ms, "
          f"policy {p0.policy.name}, workpiece {workpiece_text(mass, defaulted)}")
    print(f"  {line.describe()}")
    for s in res["strokes"]:
        note = "" if s["fully_reachable"] else "  (part of the stroke is unreachable)"
        print(f"  height {s['height_m']:g} m: mean impulse per chip {s['mean_impulse_Ns']:.4g} N s over {s['chips']} chips{note}")
    print_files(files)
    return 0


def register(sub) -> None:
    """Add the ``map``, ``geometry`` and ``profile`` subcommands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    m = sub.add_parser("map", help="workspace impulse map (Figs. 5, 6)", description="F_imp over a grid of contact points; postures from a policy.")
    _common(m, "map", "writes MODEL_POLICY_MATERIAL_map.csv and _all.png (with _upper.png, _lower.png when the region spans y = 0)")
    m.add_argument("--region", default="0.35,0.65,-0.4,0.4", metavar="XMIN,XMAX,YMIN,YMAX",
                   help="grid region, m (default the paper's); with --plane, in-plane coordinates UMIN,UMAX,VMIN,VMAX from the plane's point")
    m.add_argument("--plane", metavar="xy|xz|yz|NX,NY,NZ:PX,PY,PZ",
                   help="spatial arms: the plane of the map (a name through the origin, NAME:PX,PY,PZ, or a normal and a point). "
                        "In-plane axes: xy u=+x v=+y; xz u=+x v=+z; yz u=+y v=+z; by a normal n: v is up (-gravity) projected "
                        "into the plane and u = v x n (for a horizontal plane u is +x projected, v = n x u)")
    m.add_argument("--grid3d", metavar="XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX",
                   help="spatial arms: a 3-D grid instead of a plane (step --step), written as CSV and drawn as slices z = const")
    m.add_argument("--step", type=float, default=0.01, metavar="M", help="grid step, m (default 0.01)")
    m.add_argument("--direction", metavar="NX,NY[,NZ]", help="saw direction, normalised (default +x)")
    m.set_defaults(func=cmd_map)

    g = sub.add_parser("geometry", help="impulse geometry at postures (Fig. 7)",
                       description="Walker's ellipsoid (eq. 15) and the normalised impact geometry with and without the workpiece (eqs. 17, 18).")
    g.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    g.add_argument("--q", action="append", metavar="Q1,Q2,...", help="a posture, rad or m per joint (repeatable)")
    g.add_argument("--point", action="append", metavar="X,Y", help="a contact point, m; the posture from --policy (repeatable)")
    g.add_argument("--policy", metavar="POLICY", help=POLICY_HELP)
    add_mass_arg(g)
    g.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution in [0, 1] (default 0)")
    g.add_argument("--direction", metavar="NX,NY[,NZ]", help="saw direction to report along, normalised (default +x)")
    g.add_argument("--samples", type=int, default=360, metavar="K", help="directions sampled (default 360)")
    g.add_argument("--ignore-limits", action="store_true", help=IGNORE_LIMITS_HELP)
    g.add_argument("--out", metavar="DIR", help=OUT_HELP.format(files="writes MODEL_geometry.png"))
    g.add_argument("--json", action="store_true", help=JSON_HELP.format(command="geometry"))
    g.set_defaults(func=cmd_geometry)

    p = sub.add_parser("profile", help="impulse profile of a sawing stroke (Fig. 9a)",
                       description="Impulse of every chip (dt_c = d_saw / v, eq. 9) along straight strokes at given heights: the points "
                       "origin + s axis + height height_axis for s from X0 to X1.")
    _common(p, "profile", "writes MODEL_profile_yHEIGHT.csv per stroke and MODEL_profiles.png")
    p.add_argument("--height", required=True, metavar="H[,H2,...]", help="stroke heights, m along --height-axis")
    add_line_args(p)
    p.add_argument("--period", type=float, metavar="S", help="sawing period, s (default: twice the cutting time)")
    p.add_argument("--cycles", type=int, default=1, metavar="K", help="periods to show (default 1)")
    p.set_defaults(func=cmd_profile)
