"""Helpers shared by the subcommands: the argument parser class, number lists, JSON on
stdout, output directories and an all-or-nothing file writer.

Nothing here knows a subcommand; every ``impulsekit.cli.<group>`` module imports from here
and never from :mod:`impulsekit.cli` itself (which holds ``main`` and the table of groups).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import tempfile
from pathlib import Path

from impulsekit.core.destination import check_output, record_outputs
from impulsekit.core.errors import InputError, UsageError
from impulsekit.core.jsonout import json_clean

MODEL_HELP = "model name (searched in $IMPULSEKIT_PATH, ./generated, then the bundled models; see impulsekit models) or a model folder"
MASS_HELP = ("workpiece effective mass M_c: kg, soft (0.35), hard (0.7) or wall (rigid, eq. 13); "
             "default soft (0.35 kg, the paper's plastic: the same default in every command and the API)")
JSON_HELP = "print one JSON object on stdout (its schema: impulsekit/schemas/{command}.schema.json, see the README)"
OUT_HELP = "output folder, created if missing; {files}; every file written is listed at the end of the output"
IGNORE_LIMITS_HELP = "evaluate a posture outside the joint limits anyway (by default that is an error naming the joint)"
SAFE_NAME = re.compile(r"[^A-Za-z0-9_.+-]+")


def safe_name(text: str) -> str:
    """A file-name part without shell metacharacters: ``j2>=0`` -> ``j2-ge-0``.

    Parameters
    ----------
    text : str
        The text (a policy, a constraint, ...).

    Returns
    -------
    str
        The file-name part (``"x"`` when nothing is left).
    """
    text = text.replace(">=", "-ge-").replace("<=", "-le-").replace("=", "-")
    return SAFE_NAME.sub("_", text).strip("_") or "x"


def add_mass_arg(p, help: str = MASS_HELP) -> None:
    """Add ``--mass KG|soft|hard|wall`` to a parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The (sub)command's parser.
    help : str, default MASS_HELP
        The option's help text.
    """
    p.add_argument("--mass", default=None, metavar="KG|soft|hard|wall", help=help)


def mass_arg(args) -> tuple[float | str, bool]:
    """(the workpiece mass to use, whether it is the default), validated.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (its ``mass``).

    Returns
    -------
    mass : float or str
        The workpiece, kg or ``"soft"``, ``"hard"``, ``"wall"`` (``DEFAULT_WORKPIECE`` when not given).
    defaulted : bool
        Whether it is the default.
    """
    from impulsekit.model import DEFAULT_WORKPIECE, workpiece_inverse_mass

    defaulted = args.mass is None
    mass = DEFAULT_WORKPIECE if defaulted else args.mass
    workpiece_inverse_mass(mass)
    return mass, defaulted


def workpiece_json(mass, defaulted: bool = False) -> dict:
    """The workpiece as every JSON output writes it: ``{"name", "mass_kg", "default"}``.

    Parameters
    ----------
    mass : float or str
        The workpiece, kg or ``"soft"``, ``"hard"``, ``"wall"``.
    defaulted : bool, default False
        Whether it is the default.

    Returns
    -------
    dict
        ``name``, ``mass_kg`` and ``default``.
    """
    from impulsekit.model import workpiece

    return workpiece(mass) | {"default": bool(defaulted)}


def workpiece_text(mass, defaulted: bool = False) -> str:
    """``soft material (M_c = 0.35 kg, the default)``, ``rigid wall``, ``M_c = 1.2 kg``.

    Parameters
    ----------
    mass : float or str
        The workpiece, kg or ``"soft"``, ``"hard"``, ``"wall"``.
    defaulted : bool, default False
        Whether it is the default (then said).

    Returns
    -------
    str
        The workpiece in words.
    """
    w = workpiece_json(mass, defaulted)
    what = "rigid wall" if w["name"] == "wall" else (f"{w['name']} material (M_c = {w['mass_kg']:g} kg" if w["name"] in ("soft", "hard")
                                                    else f"M_c = {w['mass_kg']:g} kg")
    if w["name"] in ("soft", "hard"):
        return what + (", the default)" if defaulted else ")")
    return what + (" (the default)" if defaulted else "")


def direction_arg(text: str | None, dim: int, what: str = "--direction") -> tuple[list[float], list[float] | None]:
    """(the unit direction used, the direction as given or None): ``2,0`` -> ``[1.0, 0.0]``; default +x.

    Parameters
    ----------
    text : str or None
        The option's value, comma-separated numbers; None for the default +x.
    dim : int
        The components expected (the task dimension).
    what : str, default "--direction"
        The option named in errors.

    Returns
    -------
    used : list of float
        The unit direction.
    given : list of float or None
        The direction as given, or None for the default.

    Raises
    ------
    InputError
        A wrong number of components, or a zero vector.
    """
    if text is None:
        return [1.0] + [0.0] * (dim - 1), None
    d = floats(text, what)
    if len(d) != dim:
        raise InputError(f"{what}: expected {dim} components, got {len(d)}")
    norm = math.sqrt(sum(x * x for x in d))
    if norm < 1e-12:
        raise InputError(f"{what}: expected a non-zero vector, got {text}")
    return [x / norm for x in d], d


def direction_text(used: list[float], given: list[float] | None) -> str:
    """``[1, 0]`` or ``[0.6, 0.8] (normalised from 3,4)``.

    Parameters
    ----------
    used : list of float
        The unit direction used.
    given : list of float or None
        The direction as given (None: the default).

    Returns
    -------
    str
        The direction, saying when it was normalised.
    """
    s = fmt(used)
    if given is not None and any(abs(a - b) > 1e-12 for a, b in zip(used, given)):
        s += f" (normalised from {','.join(f'{v:g}' for v in given)})"
    return s


LINE_HELP = {
    "x": "the stroke from X0 to X1, m along --axis from --origin (default 0.35,0.65)",
    "origin": "the point of the stroke line at s = 0 and height 0, m (default the base origin)",
    "axis": "direction of the stroke line, along which the saw moves (default +x made orthogonal to the height axis{direction})",
    "height_axis": "direction the height is measured along (default up, -gravity: +y for the paper's arms, +z for gravity along -z)",
}


def add_line_args(p, direction: bool = False) -> None:
    """Add the stroke line's options, the same in every stroke-taking command: ``--x``, ``--origin``,
    ``--axis`` and ``--height-axis``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The (sub)command's parser.
    direction : bool, default False
        Whether the command takes a saw ``--direction`` (then the axis defaults to it, made
        orthogonal to the height axis).
    """
    p.add_argument("--x", default="0.35,0.65", metavar="X0,X1", help=LINE_HELP["x"])
    p.add_argument("--origin", metavar="X,Y[,Z]", help=LINE_HELP["origin"])
    p.add_argument("--axis", metavar="AX,AY[,AZ]", help=LINE_HELP["axis"].format(
        direction="; with --direction, that direction so made" if direction else ""))
    p.add_argument("--height-axis", metavar="HX,HY[,HZ]", help=LINE_HELP["height_axis"])


def line_arg(args, model, direction=None):
    """The stroke line of :func:`add_line_args`' options (:class:`impulsekit.planes.StrokeLine`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``x``, ``origin``, ``axis``, ``height_axis``).
    model : Model
        The loaded model (its task dimension and up direction).
    direction : array_like, optional
        The saw direction, the axis's default when given.

    Returns
    -------
    StrokeLine
        The line, axes resolved and unit.

    Raises
    ------
    InputError
        Options that are not a line (naming the option).
    """
    from impulsekit.planes import stroke_line

    x = floats_n(args.x, "--x", 2)
    if x[0] == x[1]:
        raise InputError(f"--x: expected two different numbers X0,X1, got {args.x}")
    vec = {k: floats_n(v, f"--{k.replace('_', '-')}", model.task_dim) if v else None
           for k, v in (("origin", args.origin), ("axis", args.axis), ("height_axis", args.height_axis))}
    try:
        return stroke_line(model, x, direction=None if isinstance(direction, str) else direction, **vec)
    except InputError as exc:
        raise InputError(f"--axis, --height-axis: {exc}") from None


class Parser(argparse.ArgumentParser):
    """An argparse parser whose usage errors are one line and exit status 2.

    Parameters
    ----------
    prog : str, optional
        As for :class:`argparse.ArgumentParser`.
    usage : str, optional
        As for :class:`argparse.ArgumentParser`.
    description : str, optional
        As for :class:`argparse.ArgumentParser`.
    epilog : str, optional
        As for :class:`argparse.ArgumentParser`.
    parents : list of argparse.ArgumentParser, default []
        As for :class:`argparse.ArgumentParser`.
    formatter_class : type, default argparse.HelpFormatter
        As for :class:`argparse.ArgumentParser`.
    prefix_chars : str, default '-'
        As for :class:`argparse.ArgumentParser`.
    fromfile_prefix_chars : str, optional
        As for :class:`argparse.ArgumentParser`.
    argument_default : object, optional
        As for :class:`argparse.ArgumentParser`.
    conflict_handler : str, default 'error'
        As for :class:`argparse.ArgumentParser`.
    add_help : bool, default True
        As for :class:`argparse.ArgumentParser`.
    allow_abbrev : bool, default True
        As for :class:`argparse.ArgumentParser`.
    exit_on_error : bool, default True
        As for :class:`argparse.ArgumentParser`.
    """

    def error(self, message: str):  # one line, exit 2 (argparse's own convention too)
        """Print ``PROG: error: MESSAGE`` on one line and exit with status 2 (argparse's own convention too).

        Parameters
        ----------
        message : str
            What is wrong with the command line.
        """
        self.exit(2, f"{self.prog}: error: {message}\n")


def floats(text: str, what: str) -> list[float]:
    """``"0.3,1.2 -0.2"`` -> ``[0.3, 1.2, -0.2]``; finite numbers only, at least one.

    Parameters
    ----------
    text : str
        Numbers separated by commas or spaces.
    what : str
        The option named in errors.

    Returns
    -------
    list of float
        The numbers.

    Raises
    ------
    UsageError
        A non-number, nothing, or a non-finite number.
    """
    try:
        vals = [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise UsageError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not vals:
        raise UsageError(f"{what}: expected comma-separated numbers, got nothing")
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{what}: expected finite numbers, got {text!r}")
    return vals


def floats_n(text: str, what: str, n: int | tuple[int, ...]) -> list[float]:
    """:func:`floats` with a required count (one of ``n``).

    Parameters
    ----------
    text : str
        Numbers separated by commas or spaces.
    what : str
        The option named in errors.
    n : int or tuple of int
        The counts accepted.

    Returns
    -------
    list of float
        The numbers.

    Raises
    ------
    InputError
        Another count.
    """
    v = floats(text, what)
    ns = (n,) if isinstance(n, int) else n
    if len(v) not in ns:
        raise InputError(f"{what}: expected {' or '.join(map(str, ns))} numbers, got {len(v)}")
    return v


def fmt(v, digits: int = 6) -> str:
    """A vector as ``[a, b, c]`` with ``digits`` significant digits.

    Parameters
    ----------
    v : iterable of float
        The vector.
    digits : int, default 6
        Significant digits.

    Returns
    -------
    str
        The text.
    """
    return "[" + ", ".join(f"{x:.{digits}g}" for x in v) + "]"


def emit_json(obj) -> None:
    """One JSON object on stdout, cleaned by :func:`impulsekit.core.jsonout.json_clean` (strict JSON).

    Parameters
    ----------
    obj : object
        The JSON-able object (NaN and inf cleaned).
    """
    print(json.dumps(json_clean(obj), indent=2))


def print_files(files: list[str]) -> None:
    """The files a command wrote, last in its output (one ``wrote`` line each).

    Parameters
    ----------
    files : list of str
        The paths written.
    """
    for f in files:
        print(f"  wrote {f}")


def out_dir(args, create: bool = True) -> Path | None:
    """``--out DIR`` checked (not a file); made at once when ``create``, else left to :class:`Writer`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (its ``out``).
    create : bool, default True
        Make the folder now.

    Returns
    -------
    pathlib.Path or None
        The folder, or None without ``--out``.

    Raises
    ------
    InputError
        If ``--out`` names a file.
    """
    if not args.out:
        return None
    p = Path(args.out)
    if p.exists() and not p.is_dir():
        raise InputError(f"--out: expected a directory, got the file {p}")
    for parent in p.parents:
        if os.path.lexists(parent):
            if not parent.is_dir():
                raise InputError(f"--out {p}: expected a folder path, got the file {parent} on the way")
            break
    if create:
        p.mkdir(parents=True, exist_ok=True)
    return p


class Writer:
    """Files written to temporaries and moved into place only when everything succeeded.

    Parameters
    ----------
    out : pathlib.Path or None
        The output folder (made on first :meth:`path`).
    """

    def __init__(self, out: Path | None):
        self.out = out
        self.pending: list[tuple[Path, Path]] = []
        self.tmp = None

    def path(self, name: str) -> Path:
        """Where to write the file ``name``: a temporary in the output folder, moved on :meth:`commit`.

        Parameters
        ----------
        name : str
            The file's name in the output folder.

        Returns
        -------
        pathlib.Path
            The temporary path to write.
        """
        check_output(self.out / name, "--out")
        if self.tmp is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=".impulsekit-", dir=self.out))
        p = self.tmp / name
        self.pending.append((p, self.out / name))
        return p

    def commit(self) -> list[str]:
        """Move every file written into place and remove the temporary folder.

        Returns
        -------
        list of str
            The final paths of the files moved.
        """
        done = []
        for tmp, final in self.pending:
            if tmp.exists():
                os.replace(tmp, final)
                done.append(str(final))
        self.discard()
        record_outputs(done)
        return done

    def discard(self) -> None:
        """Remove the temporary folder and whatever was written into it."""
        if self.tmp is not None and self.tmp.exists():
            for p in self.tmp.iterdir():
                p.unlink()
            self.tmp.rmdir()
        self.tmp = None
