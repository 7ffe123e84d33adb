"""Subcommands ``map``, ``geometry`` and ``profile``: a model's impulse over the workspace
(Figs. 5, 6), its impulse geometry (Fig. 7) and the impulse along a sawing stroke (Fig. 9a)."""

from __future__ import annotations

from impulsekit.cli.common import MODEL_HELP, emit_json, floats_n, out_dir
from impulsekit.core.errors import InputError

POLICY_HELP = ("posture policy: a preset (straight_wrist, horizontal_tool for planar 3-joint arms; impulse_optimal, "
               "the IPOPT optimum with the contact pinned) or terms fix:JOINT=VALUE, tool:ANGLE, branch:JOINT>=0, "
               "impulse_optimal:NX/NY, comma-separated (default straight_wrist)")


def _common(p, speed: float = 0.6) -> None:
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    p.add_argument("--policy", metavar="POLICY", help=POLICY_HELP)
    p.add_argument("--mass", default="soft", metavar="KG|soft|hard|wall", help="workpiece effective mass (default soft, 0.35 kg)")
    p.add_argument("--speed", type=float, default=speed, metavar="V", help=f"saw speed, m/s (default {speed})")
    p.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution (default 0)")
    p.add_argument("--out", metavar="DIR", help="write figures and CSV files into DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _map_direction(args, model) -> list[float]:
    if args.direction is None:
        return [1.0] + [0.0] * (model.task_dim - 1)
    return floats_n(args.direction, "--direction", model.task_dim)


def _tag(model, policy, mass) -> str:
    return f"{model.name}_{policy.name.replace(':', '-').replace(',', '_').replace('/', '-')}_{mass}"


def _cmd_volume(args, model, d, out) -> int:
    """``map --grid3d``: F_imp over a 3-D grid of a spatial arm, written as CSV and drawn as slices."""
    from impulsekit.analysis import grid, impulse_volume, material_label

    if model.task_dim != 3:
        raise InputError(f"--grid3d: {model.name} is planar; give its map as --region XMIN,XMAX,YMIN,YMAX")
    b = floats_n(args.grid3d, "--grid3d", 6)
    vol = impulse_volume(model, grid(b[0], b[1], args.step), grid(b[2], b[3], args.step), grid(b[4], b[5], args.step), args.policy,
                         direction=d, speed=args.speed, workpiece_mass=args.mass, restitution=args.restitution)
    files = []
    if out:
        tag = _tag(model, vol.policy, args.mass)
        vol.to_csv(out / f"{tag}_grid3d.csv")
        files.append(str(out / f"{tag}_grid3d.csv"))
        from impulsekit.plotting import spatial

        files.append(str(spatial.plot_volume(vol, out / f"{tag}_grid3d_slices.png")))
    stats = {"model": model.name, "posture_policy": vol.policy.name, "workpiece": material_label(args.mass), "speed": args.speed,
             "direction": d, "grid3d": {"x": b[0:2], "y": b[2:4], "z": b[4:6], "step": args.step, "shape": list(vol.impulse.shape)},
             "reachable_fraction": float(vol.reachable.mean()), "mean_impulse": vol.mean(), "files": files}
    if vol.reachable.any():
        stats["max"] = dict(zip(("x", "y", "z", "impulse"), vol.argmax()))
    if args.json:
        emit_json(stats)
        return 0
    print(f"{model.name}: F_imp over the 3-D grid x {b[0]:g}..{b[1]:g}, y {b[2]:g}..{b[3]:g}, z {b[4]:g}..{b[5]:g} m (step {args.step:g}), "
          f"{stats['workpiece']}, {args.speed:g} m/s along {d}, policy {vol.policy.name}")
    print(f"  reachable {stats['reachable_fraction']:.0%} of {vol.impulse.size} points; mean {stats['mean_impulse']:.4g} N s")
    if "max" in stats:
        mx = stats["max"]
        print(f"  largest {mx['impulse']:.4g} N s at ({mx['x']:.3g}, {mx['y']:.3g}, {mx['z']:.3g}) m")
    for f in files:
        print(f"  wrote {f}")
    return 0


def cmd_map(args) -> int:
    from impulsekit.analysis import grid, impulse_map, material_label
    from impulsekit.model import load
    from impulsekit.planes import parse_plane, up_direction

    model = load(args.model)
    if not args.step > 0:
        raise InputError(f"--step: expected a positive grid step in m, got {args.step}")
    d = _map_direction(args, model)
    if args.grid3d:
        if args.plane:
            raise InputError("map: give --plane or --grid3d, not both")
        return _cmd_volume(args, model, d, out_dir(args))
    plane = None
    if model.task_dim == 3:
        if not args.plane:
            raise InputError(f"{model.name} is a spatial arm: give --plane xy|xz|yz|NX,NY,NZ:PX,PY,PZ for a map over a plane "
                             "or --grid3d XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX for a 3-D grid")
        plane = parse_plane(args.plane, up_direction(model))
    elif args.plane:
        raise InputError(f"--plane: {model.name} is planar; its map is in its own x-y plane (leave --plane out)")
    xmin, xmax, ymin, ymax = floats_n(args.region, "--region", 4)
    out = out_dir(args)
    mp = impulse_map(model, grid(xmin, xmax, args.step), grid(ymin, ymax, args.step), args.policy, direction=d,
                     speed=args.speed, workpiece_mass=args.mass, restitution=args.restitution, plane=plane)
    files = []
    if out:
        tag = _tag(model, mp.policy, args.mass)
        mp.to_csv(out / f"{tag}_map.csv")
        files.append(str(out / f"{tag}_map.csv"))
        from impulsekit.plotting import figures as plots

        for region in ("all", "upper", "lower") if ymin < 0 < ymax else ("all",):
            files.append(str(plots.plot_map(mp, out / f"{tag}_{region}.png", region=region, stroke="best")))
    stats = {
        "model": model.name, "posture_policy": mp.policy.name, "workpiece": material_label(args.mass), "speed": args.speed,
        "direction": d, "grid": {"x": [xmin, xmax], "y": [ymin, ymax], "step": args.step, "shape": list(mp.impulse.shape)},
        "reachable_fraction": float(mp.reachable.mean()),
        "mean_impulse": mp.mean(), "mean_impulse_upper": mp.mean(mp.region("upper")), "mean_impulse_lower": mp.mean(mp.region("lower")),
        "files": files,
    }
    if plane is not None:
        stats["plane"] = plane.to_dict()
    if mp.reachable.any():
        stats["max"] = dict(zip(("x", "y", "impulse"), mp.argmax()))
        if plane is not None:
            stats["max"]["point_m"] = plane.points(stats["max"]["x"], stats["max"]["y"]).tolist()
        try:
            stats["best_stroke_y"], stats["best_stroke_mean_impulse"] = mp.best_stroke()
        except InputError:
            stats["best_stroke_y"] = None
    if args.json:
        emit_json(stats)
        return 0
    uv = ("x", "y") if plane is None else ("u", "v")
    print(f"{model.name}: F_imp over {uv[0]} {xmin:g}..{xmax:g}, {uv[1]} {ymin:g}..{ymax:g} m (step {args.step:g}), {stats['workpiece']}, "
          f"{args.speed:g} m/s along {d}, policy {mp.policy.name}")
    if plane is not None:
        print(f"  {plane.describe()}")
    print(f"  reachable {stats['reachable_fraction']:.0%} of {mp.impulse.size} points; mean {stats['mean_impulse']:.4g} N s "
          f"(upper {stats['mean_impulse_upper']:.4g}, lower {stats['mean_impulse_lower']:.4g})")
    if "max" in stats:
        mx = stats["max"]
        at = f"({mx['x']:.3g}, {mx['y']:.3g})" if plane is None else "(" + ", ".join(f"{v:.3g}" for v in mx["point_m"]) + ")"
        print(f"  largest {mx['impulse']:.4g} N s at {at} m")
    if stats.get("best_stroke_y") is not None:
        print(f"  best stroke along {uv[0]} reachable over the whole {uv[0]} range: {uv[1]} = {stats['best_stroke_y']:.3g} m, "
              f"mean {stats['best_stroke_mean_impulse']:.4g} N s")
    for f in files:
        print(f"  wrote {f}")
    return 0


def cmd_geometry(args) -> int:
    from impulsekit.analysis import impulse_geometry
    from impulsekit.model import load
    from impulsekit.posture import PostureSolver

    model = load(args.model)
    geoms = []
    if args.q:
        for qt in args.q:
            q = floats_n(qt, "--q", model.n)
            geoms.append((f"q = [{qt}]", impulse_geometry(model, q, args.mass, args.restitution, samples=args.samples)))
    if args.point:
        solver = PostureSolver(model, args.policy)
        for pt in args.point:
            p = floats_n(pt, "--point", model.task_dim)
            q = solver.posture(p)
            geoms.append((f"point ({pt}), policy {solver.policy.name}", impulse_geometry(model, q, args.mass, args.restitution, samples=args.samples)))
    if not geoms:
        raise InputError("geometry: expected --q Q1,Q2,... or --point X,Y (each may repeat)")
    saw = floats_n(args.direction, "--direction", model.task_dim) if args.direction else [1.0] + [0.0] * (model.task_dim - 1)
    out = out_dir(args)
    files = []
    if out:
        from impulsekit.plotting import figures as plots

        files.append(str(plots.plot_geometry(model, geoms, out / f"{model.name}_geometry.png",
                                             f"{model.name}: impulse geometry (eqs. 15, 17, 18)", saw_direction=saw)))
    result = {"model": model.name, "workpiece_mass": args.mass, "restitution": args.restitution, "postures": []}
    for label, g in geoms:
        entry = {"label": label, "q": g.q, "contact_point": g.contact_point, "along_direction": g.radius_along(saw)}
        if model.task_dim == 2:
            entry["area_normalized"] = g.area("normalized")
            entry["area_with_chip"] = g.area("normalized_workpiece")
        result["postures"].append(entry)
    result["files"] = files
    if args.json:
        emit_json(result)
        return 0
    for e in result["postures"]:
        a = e["along_direction"]
        print(f"{model.name} {e['label']}: contact {[round(float(v), 4) for v in e['contact_point']]} m")
        print(f"  along {saw}: F_imp/|v| = {a['normalized_workpiece']:.4g} kg with the chip, {a['normalized']:.4g} kg without; "
              f"Walker radius {a['walker']:.4g}")
    for f in files:
        print(f"  wrote {f}")
    return 0


def cmd_profile(args) -> int:
    from impulsekit.analysis import stroke_profile
    from impulsekit.model import load

    model = load(args.model)
    heights = [float(h) for h in floats_n(args.height, "--height", tuple(range(1, 9)))]
    x0, x1 = floats_n(args.x, "--x", 2)
    line = {k: floats_n(v, f"--{k.replace('_', '-')}", model.task_dim) if v else None
            for k, v in (("origin", args.origin), ("axis", args.axis), ("height_axis", args.height_axis))}
    out = out_dir(args)
    profiles = []
    for k, h in enumerate(heights):
        p = stroke_profile(model, h, x0, x1, speed=args.speed, period=args.period, workpiece_mass=args.mass, policy=args.policy,
                           restitution=args.restitution, cycles=args.cycles, **line)
        profiles.append((f"stroke {k + 1}", p, ["-", "--", "-.", ":"][k % 4]))
    files = []
    if out:
        from impulsekit.plotting import figures as plots

        for _, p, _ in profiles:
            path = out / f"{model.name}_profile_y{p.height:+.3f}.csv"
            p.to_csv(path)
            files.append(str(path))
        files.append(str(plots.plot_profiles(profiles, out / f"{model.name}_profiles.png", f"{model.name}: impulse profile of a sawing stroke")))
    res = {"model": model.name, "posture_policy": profiles[0][1].policy.name, "chip_interval": profiles[0][1].chip_interval,
           "origin": list(profiles[0][1].origin), "axis": list(profiles[0][1].axis), "height_axis": list(profiles[0][1].height_axis),
           "period": profiles[0][1].period,
           "strokes": [{"height": p.height, "mean_impulse": p.mean(), "fully_reachable": p.fully_reachable(),
                        "chips": int(p.cutting.sum() // p.cycles)} for _, p, _ in profiles], "files": files}
    if args.json:
        emit_json(res)
        return 0
    p0 = profiles[0][1]
    print(f"{model.name}: stroke s {x0:g}..{x1:g} m along {list(p0.axis)} from {list(p0.origin)} m, height along {list(p0.height_axis)}, "
          f"at {args.speed:g} m/s, period {p0.period:g} s, chip every {p0.chip_interval * 1e3:.3g} ms, policy {p0.policy.name}")
    for s in res["strokes"]:
        note = "" if s["fully_reachable"] else "  (part of the stroke is unreachable)"
        print(f"  height {s['height']:g} m: mean impulse per chip {s['mean_impulse']:.4g} N s over {s['chips']} chips{note}")
    for f in files:
        print(f"  wrote {f}")
    return 0


def register(sub) -> None:
    m = sub.add_parser("map", help="workspace impulse map (Figs. 5, 6)", description="F_imp over a grid of contact points; postures from a policy.")
    _common(m)
    m.add_argument("--region", default="0.35,0.65,-0.4,0.4", metavar="XMIN,XMAX,YMIN,YMAX",
                   help="grid region, m (default the paper's); with --plane, in-plane coordinates UMIN,UMAX,VMIN,VMAX from the plane's point")
    m.add_argument("--plane", metavar="xy|xz|yz|NX,NY,NZ:PX,PY,PZ",
                   help="spatial arms: the plane of the map (a name through the origin, NAME:PX,PY,PZ, or a normal and a point). "
                        "In-plane axes: xy u=+x v=+y; xz u=+x v=+z; yz u=+y v=+z; by a normal n: v is up (-gravity) projected "
                        "into the plane and u = v x n (for a horizontal plane u is +x projected, v = n x u)")
    m.add_argument("--grid3d", metavar="XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX",
                   help="spatial arms: a 3-D grid instead of a plane (step --step), written as CSV and drawn as slices z = const")
    m.add_argument("--step", type=float, default=0.01, metavar="M", help="grid step, m (default 0.01)")
    m.add_argument("--direction", metavar="NX,NY[,NZ]", help="saw direction (default +x)")
    m.set_defaults(func=cmd_map)

    g = sub.add_parser("geometry", help="impulse geometry at postures (Fig. 7)",
                       description="Walker's ellipsoid (eq. 15) and the normalised impact geometry with and without the workpiece (eqs. 17, 18).")
    g.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    g.add_argument("--q", action="append", metavar="Q1,Q2,...", help="a posture (repeatable)")
    g.add_argument("--point", action="append", metavar="X,Y", help="a contact point, posture from --policy (repeatable)")
    g.add_argument("--policy", metavar="POLICY", help=POLICY_HELP)
    g.add_argument("--mass", default="soft", metavar="KG|soft|hard|wall", help="workpiece effective mass (default soft)")
    g.add_argument("--restitution", type=float, default=0.0, metavar="E")
    g.add_argument("--direction", metavar="NX,NY[,NZ]", help="saw direction to report along (default +x)")
    g.add_argument("--samples", type=int, default=360, metavar="K", help="directions sampled (default 360)")
    g.add_argument("--out", metavar="DIR", help="write the figure into DIR")
    g.add_argument("--json", action="store_true")
    g.set_defaults(func=cmd_geometry)

    p = sub.add_parser("profile", help="impulse profile of a sawing stroke (Fig. 9a)",
                       description="Impulse of every chip (dt_c = d_saw / v, eq. 9) along straight strokes at given heights: the points "
                       "origin + s axis + height height_axis for s from X0 to X1.")
    _common(p)
    p.add_argument("--height", required=True, metavar="H[,H2,...]", help="stroke heights, m along --height-axis")
    p.add_argument("--x", default="0.35,0.65", metavar="X0,X1", help="cutting stroke from X0 to X1, m along --axis from --origin (default 0.35,0.65)")
    p.add_argument("--origin", metavar="X,Y[,Z]", help="a point of the stroke line at s = 0, m (default the base origin)")
    p.add_argument("--axis", metavar="AX,AY[,AZ]", help="direction of the stroke, along which the saw moves (default +x made orthogonal to the height axis)")
    p.add_argument("--height-axis", metavar="HX,HY[,HZ]", help="direction the heights are measured along (default up, -gravity; +y for the paper's arms)")
    p.add_argument("--period", type=float, metavar="S", help="sawing period, s (default: twice the cutting time)")
    p.add_argument("--cycles", type=int, default=1, metavar="K", help="periods to show (default 1)")
    p.set_defaults(func=cmd_profile)
