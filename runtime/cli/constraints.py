"""Arguments of the optimisation subcommands (``optimize``, ``stroke``): regions, joint limits,
fixed joints, tool angle and internal-impulse bounds into :class:`impulsekit.optimize.Constraints`,
and the task (direction, speed, workpiece, restitution)."""

from __future__ import annotations

import math

from impulsekit.cli.common import floats
from impulsekit.core import sizes
from impulsekit.core.errors import InputError

# ----------------------------------------------------------------------------- parsing


def parse_box(text: str, model):
    """``--box XMIN,XMAX,YMIN,YMAX[,ZMIN,ZMAX]`` (m) as a :class:`Box`.

    Parameters
    ----------
    text : str
        The option's value: 4 numbers for a planar model, 6 for a spatial one (inf and -inf
        for an unbounded side; four on a spatial model are refused, not read as z free).
    model : Model
        The loaded model.

    Returns
    -------
    Box
        The box, base frame, m.

    Raises
    ------
    InputError
        A wrong count, or a MIN not below its MAX.
    """
    from impulsekit.optimize import Box

    v = _box_numbers(text)
    dims = 4 if model.planar else 6
    if len(v) != dims:
        if not model.planar and len(v) == 4:  # z was left free without a word: say so, and how to ask for it
            raise InputError(f"--box: expected 6 numbers XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX for the spatial model {model.name}, got 4 "
                             "(z unbounded is ZMIN,ZMAX = -inf,inf)")
        raise InputError(f"--box: expected {dims} numbers XMIN,XMAX,YMIN,YMAX{'' if model.planar else ',ZMIN,ZMAX'}, got {len(v)}")
    lo, hi = v[0::2], v[1::2]
    for k, (a, b) in enumerate(zip(lo, hi)):
        if not a < b:
            ax = "XYZ"[k]
            raise InputError(f"--box: expected {ax}MIN < {ax}MAX, got {a:g} and {b:g}")
    return Box(tuple(lo), tuple(hi))


def _box_numbers(text: str) -> list[float]:
    """A box's bounds: numbers, -inf and inf (an unbounded side); never nan."""
    try:
        v = [float(t) for t in text.replace(",", " ").split()]
    except ValueError:
        raise InputError(f"--box: expected comma-separated numbers (inf or -inf for an unbounded side), got {text!r}") from None
    if not v or any(math.isnan(x) for x in v):
        raise InputError(f"--box: expected comma-separated numbers (inf or -inf for an unbounded side), got {text!r}")
    return v


def parse_polygon(text: str, model):
    """``--polygon X1,Y1,X2,Y2,...`` (m, planar) as a :class:`Polytope`.

    Parameters
    ----------
    text : str
        The option's value.
    model : Model
        The loaded (planar) model.

    Returns
    -------
    Polytope
        The convex polygon, base frame, m.

    Raises
    ------
    InputError
        A spatial model, or fewer than 3 vertices (or an odd count of numbers).
    """
    from impulsekit.optimize import Polytope

    if not model.planar:
        raise InputError("--polygon: for planar models (a spatial region is a --box)")
    v = floats(text, "--polygon")
    if len(v) < 6 or len(v) % 2:
        raise InputError(f"--polygon: expected at least 3 vertices X1,Y1,X2,Y2,X3,Y3,..., got {len(v)} numbers")
    return Polytope.from_vertices([(v[i], v[i + 1]) for i in range(0, len(v), 2)])


def parse_point(text: str, model):
    """``--point X,Y[,Z]`` (m) as a :class:`Point`.

    Parameters
    ----------
    text : str
        The option's value.
    model : Model
        The loaded model (its task dimension).

    Returns
    -------
    Point
        The point, base frame, m.

    Raises
    ------
    InputError
        A wrong number of coordinates.
    """
    from impulsekit.optimize import Point

    v = floats(text, "--point")
    if len(v) != model.task_dim:
        raise InputError(f"--point: expected {model.task_dim} coordinates, got {len(v)}")
    return Point(tuple(v))


def parse_limits(text: str, model):
    """``LO:HI,LO:HI,...`` one pair per joint, every joint of a closed chain (``*`` keeps the spec's), LO < HI.

    Parameters
    ----------
    text : str
        The option's value.
    model : Model
        The loaded model.

    Returns
    -------
    list of (float, float)
        Every joint's limits, rad or m.

    Raises
    ------
    InputError
        A wrong count of pairs, a pair that is not LO:HI, or LO >= HI.
    """
    parts = [t.strip() for t in text.split(",")]
    if len(parts) != model.n_joints:
        raise InputError(f"--limits: expected {model.n_joints} LO:HI pairs ({', '.join(model.joints)}), got {len(parts)}")
    out = []
    for j, (part, spec) in enumerate(zip(parts, model.joint_limits)):
        if part == "*":
            out.append((float(spec[0]), float(spec[1])))
            continue
        lo_s, sep, hi_s = part.partition(":")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            lo = hi = math.nan
        if not sep or math.isnan(lo) or math.isnan(hi):
            raise InputError(f"--limits: expected LO:HI (or *) for {model.joints[j]}, got {part!r}")
        if not lo < hi:
            raise InputError(f"--limits: expected LO < HI for {model.joints[j]}, got {lo:g}:{hi:g}")
        out.append((lo, hi))
    return out


def parse_direction(text: str | None, model):
    """``--direction``: ``"x"`` when not given, ``tool``/``+tool``/``-tool``, or a unit vector.

    Parameters
    ----------
    text : str or None
        The option's value.
    model : Model
        The loaded model (its task dimension).

    Returns
    -------
    str or list of float
        The direction for the optimisers (a vector normalised).

    Raises
    ------
    InputError
        A wrong number of components, or a zero vector.
    """
    if text is None:
        return "x"
    t = text.strip().lower()
    if t in ("tool", "+tool", "-tool"):
        return t
    v = floats(text, "--direction")
    if len(v) != model.task_dim:
        raise InputError(f"--direction: expected {model.task_dim} components (or tool / -tool), got {len(v)}")
    norm = math.sqrt(sum(x * x for x in v))
    if norm < 1e-12:
        raise InputError(f"--direction: expected a non-zero vector, got {text}")
    return [x / norm for x in v]


def parse_internal(force: list[str] | None, moment: list[str] | None, model):
    """``--max-force`` and ``--max-moment`` ``JOINT=LIMIT`` terms as internal-impulse bounds.

    Parameters
    ----------
    force : list of str or None
        The ``--max-force`` values (N s).
    moment : list of str or None
        The ``--max-moment`` values (N m s).
    model : Model
        The loaded model.

    Returns
    -------
    tuple of InternalBound
        One per joint, sorted by joint.

    Raises
    ------
    InputError
        A term that is not JOINT=LIMIT with a positive limit, an unknown joint, or two limits
        of one kind for a joint.
    """
    from impulsekit.optimize import InternalBound, joint_index

    bounds: dict[int, dict] = {}
    for opt, items, kind in (("--max-force", force, "force"), ("--max-moment", moment, "moment")):
        for item in items or []:
            for term in [t for t in item.split(",") if t.strip()]:
                name, sep, val = term.partition("=")
                try:
                    lim = float(val)
                except ValueError:
                    lim = math.nan
                if not sep or not (math.isfinite(lim) and lim > 0):
                    raise InputError(f"{opt}: expected JOINT=LIMIT with a positive limit, got {term!r}")
                j = joint_index(model, name, opt)
                if kind in bounds.get(j, {}):
                    raise InputError(f"{opt}: two limits for {model.joints[j]}")
                bounds.setdefault(j, {})[kind] = lim
    return tuple(InternalBound(j, force=b.get("force"), moment=b.get("moment")) for j, b in sorted(bounds.items()))


def parse_constraints(args, model):
    """The :class:`Constraints` of the constraint options (:func:`add_constraint_args`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    model : Model
        The loaded model.

    Returns
    -------
    Constraints
        Region, limits (``--fix`` as lo == hi), tool angle and internal bounds.

    Raises
    ------
    InputError
        More than one region, a bad ``--fix`` term, a ``--tool-angle`` on a spatial model or not
        LO <= HI < LO + 2 pi, or any option the parsers below refuse.
    """
    from impulsekit.optimize import Constraints

    region = None
    given = [(o, getattr(args, o, None)) for o in ("box", "polygon", "point")]
    given = [(o, v) for o, v in given if v is not None]
    if len(given) > 1:
        raise InputError(f"region: expected one of --box, --polygon, --point, got {', '.join('--' + o for o, _ in given)}")
    if given:
        o, val = given[0]
        region = {"box": parse_box, "polygon": parse_polygon, "point": parse_point}[o](val, model)
    limits = parse_limits(args.limits, model) if args.limits else None
    if args.fix:
        from impulsekit.optimize import joint_index

        limits = {model.joints[j]: tuple(v) for j, v in enumerate(limits)} if limits is not None else {}
        for item in args.fix:
            for term in [t for t in item.split(",") if t.strip()]:
                name, sep, val = term.partition("=")
                try:
                    x = float(val)
                except ValueError:
                    x = math.nan
                if not sep or not math.isfinite(x):
                    raise InputError(f"--fix: expected JOINT=VALUE with a finite value, got {term!r}")
                limits[model.joints[joint_index(model, name, "--fix")]] = (x, x)
    tool = None
    if args.tool_angle:
        if not model.planar:
            raise InputError("--tool-angle: for planar models")
        v = floats(args.tool_angle, "--tool-angle")
        if len(v) != 2 or not v[0] <= v[1] or v[1] - v[0] >= 2 * math.pi:
            raise InputError(f"--tool-angle: expected LO,HI in rad with LO <= HI < LO + 2 pi, got {args.tool_angle}")
        tool = (v[0], v[1])
    internal = parse_internal(args.max_force, args.max_moment, model)
    return Constraints(limits=limits, region=region, tool_angle=tool, internal=internal)


def task_from_args(args, model) -> dict:
    """The task the optimisers take; ``args.mass_defaulted`` is set for the outputs (the default workpiece is stated).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (task options and ``--starts``).
    model : Model
        The loaded model.

    Returns
    -------
    dict
        ``direction``, ``speed`` (m/s), ``workpiece_mass`` and ``restitution``.

    Raises
    ------
    InputError
        A negative or non-finite speed, a restitution outside [0, 1], or fewer than 1 start.
    """
    from impulsekit.cli.common import mass_arg
    from impulsekit.inputs import restitution

    mass, args.mass_defaulted = mass_arg(args)
    if not (math.isfinite(args.speed) and args.speed >= 0):
        raise InputError(f"--speed: expected a non-negative speed in m/s, got {args.speed}")
    restitution(args.restitution, "--restitution")
    if args.starts < 1:
        raise InputError(f"--starts: expected at least 1 start, got {args.starts}")
    sizes.check_count(args.starts, "--starts", sizes.MAX_STARTS, "starts", "an IPOPT solve each")
    if getattr(args, "map_step", None) is not None:
        sizes.check_floor(args.map_step, "--map-step", 1e-4, "m", "the figure's map points")
    return {"direction": parse_direction(args.direction, model), "speed": args.speed, "workpiece_mass": mass, "restitution": args.restitution}


# ----------------------------------------------------------------------------- arguments


def add_constraint_args(p, region: bool = True) -> None:
    """Add the constraint options: region (``--box``, ``--polygon``, ``--point``), ``--limits``, ``--fix``, ``--tool-angle``, ``--max-force``, ``--max-moment``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The (sub)command's parser.
    region : bool, default True
        Add the region options too.
    """
    if region:
        g = p.add_argument_group("region of the contact point (one of)")
        g.add_argument("--box", metavar="XMIN,XMAX,YMIN,YMAX[,ZMIN,ZMAX]",
                       help="axis-aligned box, m: 4 numbers for a planar model, 6 for a spatial one (-inf or inf for an unbounded side)")
        g.add_argument("--polygon", metavar="X1,Y1,X2,Y2,...", help="convex polygon by its vertices, m (planar)")
        g.add_argument("--point", metavar="X,Y[,Z]", help="the contact pinned at a point, m")
    p.add_argument("--limits", metavar="LO:HI,LO:HI,...", help="joint limits overriding the spec's, one pair per joint (* keeps one), rad or m")
    p.add_argument("--fix", action="append", metavar="JOINT=VALUE", help="hold a joint at a value, rad or m (repeatable; e.g. wrist=0)")
    p.add_argument("--tool-angle", metavar="LO,HI", help="planar: bounds on the tool (contact link) angle, rad")
    p.add_argument("--max-force", action="append", metavar="JOINT=LIMIT", help="bound on |internal force impulse| at a joint, N s (repeatable)")
    p.add_argument("--max-moment", action="append", metavar="JOINT=LIMIT", help="bound on |internal moment impulse| at a joint, N m s (repeatable)")


def add_task_args(p, direction_help: str) -> None:
    """Add the task options: ``--direction``, ``--speed``, ``--mass``, ``--restitution``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The (sub)command's parser.
    direction_help : str
        The help text of ``--direction`` (``; a vector is normalised`` is appended).
    """
    p.add_argument("--direction", metavar="NX,NY[,NZ]|tool|-tool", help=direction_help + "; a vector is normalised")
    p.add_argument("--speed", type=float, default=0.6, metavar="V", help="contact speed along the direction, m/s (default 0.6)")
    from impulsekit.cli.common import add_mass_arg

    add_mass_arg(p)
    p.add_argument("--restitution", type=float, default=0.0, metavar="E", help="coefficient of restitution (default 0)")
