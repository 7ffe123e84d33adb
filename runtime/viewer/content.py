"""What the 3-D view draws, computed from a model in numpy: the arm's polylines, the impulse
geometry as surfaces (eqs. 15, 17, 18), a workspace map as coloured tiles, and the postures of
an optimisation or a stroke read from its result.

Nothing here talks to the browser (:mod:`impulsekit.viewer.scene` does); every position is in
metres in the model's base frame, planar models in their x-y plane at z = 0.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import impulsekit.viewer.shapes as shapes
from impulsekit.analysis import ImpulseGeometry, ImpulseMap, ImpulseVolume, impulse_geometry, material_label
from impulsekit.core.errors import InputError
from impulsekit.plotting.spatial import arm_points


def pad3(points: np.ndarray) -> np.ndarray:
    """Points in 2-D or 3-D as 3-D points: a planar model's plane is z = 0.

    Parameters
    ----------
    points : array_like, shape (..., 2) or (..., 3)
        Points, m.

    Returns
    -------
    ndarray, shape (..., 3)
        The same points, z = 0 appended to 2-D ones (3-D ones unchanged).
    """
    P = np.asarray(points, float)
    return P if P.shape[-1] == 3 else np.concatenate([P, np.zeros(P.shape[:-1] + (3 - P.shape[-1],))], axis=-1)


def arm_polylines(model, q) -> list[np.ndarray]:
    """The arm as polylines, one per chain.

    Parameters
    ----------
    model : impulsekit.model.Model
        The model.
    q : array_like, shape (n,)
        The independent joints, rad (m for a prismatic joint).

    Returns
    -------
    list of ndarray, shape (k, 3)
        Per chain, its base -> joint frames (-> contact point on the contact chain), m, base
        frame.
    """
    return [pad3(p.T) for p in arm_points(model, q)]


def reach(model) -> float:
    """A length scale of the arm: the summed link offsets of every chain.

    Parameters
    ----------
    model : impulsekit.model.Model
        The model (its spec's joint offsets and contact point are summed).

    Returns
    -------
    float
        The length, m: the norms of every joint's ``xyz`` offset and of the contact point's
        offset, added; at least 0.1.
    """
    total = 0.0
    for ch in model.spec.get("chains", []):
        total += sum(float(np.linalg.norm(lk["joint"]["xyz"])) for lk in ch["links"])
    c = model.spec.get("contact", {}).get("xyz")
    total += float(np.linalg.norm(c)) if c else 0.0
    return max(total, 0.1)


def round_down(x: float) -> float:
    """The largest 1, 2 or 5 x 10^k not above ``x``.

    Parameters
    ----------
    x : float
        A positive number.

    Returns
    -------
    float
        The largest m x 10^k, m in {1, 2, 5} and k an integer, not above ``x`` (to a relative
        1e-12).
    """
    k = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k <= x * (1 + 1e-12):
            return m * 10**k
    return 10.0 ** (k - 1)  # pragma: no cover - 1 x 10^k always fits


# The three surfaces of the impulse geometry: key of ImpulseGeometry.radii, label, colour, opacity.
SURFACES = (
    ("normalized_workpiece", "external impulse with the chip, eq. (18) + 1/M_c", (214, 39, 40), 0.30),
    ("normalized", "normalised impact geometry, eq. (17): (1+e) / (n^T G I*^-1 G^T n)", (31, 119, 180), 0.65),
    ("walker", "Walker's dynamic impulse ellipsoid, eq. (15)", (20, 140, 60), 1.0),
)


@dataclass
class GeometryDrawing:
    """The impulse geometry at one posture as meshes, around the contact point.

    The keys are those of :data:`SURFACES`: ``"normalized_workpiece"`` (eq. 18),
    ``"normalized"`` (eq. 17) and ``"walker"`` (eq. 15).

    Parameters
    ----------
    geometry : ImpulseGeometry
        The impulse geometry the meshes come from.
    meshes : dict of str to tuple of (ndarray, ndarray)
        ``meshes[key] = (vertices, faces)``: vertices (V, 3) in m, base frame, faces (F, 3)
        int (see :mod:`impulsekit.viewer.shapes`).
    scales : dict of str to float
        ``scales[key]``: the surface is drawn at that many m per unit of the radius (kg for
        eqs. 17/18, kg/(m/s)... for Walker's).
    clipped : dict of str to bool
        ``clipped[key]``: some radius of the surface was clipped at twice the target length
        (an unbounded eq. (17) radius at a singular posture).
    """

    geometry: ImpulseGeometry
    meshes: dict[str, tuple[np.ndarray, np.ndarray]]
    scales: dict[str, float]
    clipped: dict[str, bool]


def geometry_scales(geom: ImpulseGeometry, target: float) -> dict[str, float]:
    """Round drawing scales that bring each surface's largest finite radius within ``target`` m.

    Parameters
    ----------
    geom : ImpulseGeometry
        The impulse geometry at one posture.
    target : float
        The largest drawn radius wanted, m.

    Returns
    -------
    dict of str to float
        For each key of :data:`SURFACES`, m per unit radius: a 1, 2 or 5 x 10^k
        (:func:`round_down`); 1.0 for a surface without a finite positive radius.
    """
    out = {}
    for key, *_ in SURFACES:
        r = getattr(geom, key)
        r = r[np.isfinite(r) & (r > 0)]
        out[key] = round_down(target / float(r.max())) if r.size else 1.0
    return out


def geometry_drawing(model, q, workpiece_mass="soft", restitution: float = 0.0, scales: dict[str, float] | None = None,
                     target: float | None = None, resolution: int = 32) -> GeometryDrawing:
    """Walker's ellipsoid and the normalised impulse geometry at posture ``q`` as meshes.

    The three surfaces of :data:`SURFACES` (eqs. 15, 17, 18), around the contact point.
    Radii are clipped at twice the target length (an unbounded eq. (17) radius at a singular
    posture); ``clipped[key]`` says where that happened.

    Parameters
    ----------
    model : impulsekit.model.Model
        The model.
    q : array_like, shape (n,)
        The posture (independent joints), rad (m for a prismatic joint).
    workpiece_mass : float or str, optional
        M_c, kg, or a material name (``"soft"``, ``"hard"``, ``inf``/``"wall"``).
    restitution : float, optional
        Coefficient of restitution e.
    scales : dict of str to float, optional
        m per unit radius for each surface; default: :func:`geometry_scales` at this posture
        with ``target``.
    target : float, optional
        The drawn size of the largest radius, m; default a fifth of :func:`reach`.
    resolution : int, optional
        Directions per half turn (spatial: a ``resolution x 2 resolution`` grid; planar:
        ``4 resolution`` directions around the circle).

    Returns
    -------
    GeometryDrawing
        The meshes, their scales and where they were clipped.
    """
    geom = impulse_geometry(model, q, workpiece_mass, restitution, samples=max(8 * resolution, 64))
    target = target or reach(model) / 5
    scales = scales or geometry_scales(geom, target)
    center = pad3(geom.contact_point)
    meshes, clipped = {}, {}
    if model.task_dim == 3:
        D = shapes.sphere_grid(resolution)
        radii = geom.radii(D.reshape(-1, 3))
    else:
        th = np.linspace(-math.pi, math.pi, 4 * resolution, endpoint=False)
        D = np.c_[np.cos(th), np.sin(th)]
        radii = geom.radii(D)
    for key, *_ in SURFACES:
        r = radii[key] * scales[key]
        bad = ~np.isfinite(r) | (r > 2 * target)
        clipped[key] = bool(bad.any())
        r = np.where(bad, 2 * target, r)
        if model.task_dim == 3:
            meshes[key] = shapes.radial_surface(center, D, r.reshape(D.shape[:2]))
        else:
            meshes[key] = shapes.radial_fan(center, th, r)
    return GeometryDrawing(geom, meshes, scales, clipped)


# ----------------------------------------------------------------------------- maps


def viridis(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Colours of matplotlib's viridis for ``values`` on [lo, hi].

    Parameters
    ----------
    values : array_like, shape (N,)
        The values.
    lo, hi : float
        The ends of the colour scale (values outside are clipped to them; a range with
        ``hi <= lo`` is taken as length 1).

    Returns
    -------
    ndarray of uint8, shape (N, 3)
        RGB, 0-255.
    """
    from matplotlib import colormaps

    t = np.clip((np.asarray(values, float) - lo) / (hi - lo if hi > lo else 1.0), 0.0, 1.0)
    return (255 * np.asarray(colormaps["viridis"](t))[:, :3]).round().astype(np.uint8)


@dataclass
class MapDrawing:
    """A workspace map as coloured tiles, one per reachable grid point (unreachable points are left out).

    Parameters
    ----------
    vertices : ndarray, shape (4N, 3)
        The tiles' corners, m, base frame.
    faces : ndarray of int, shape (2N, 3)
        Two triangles per tile.
    colors : ndarray of uint8, shape (4N, 3)
        RGB per vertex: viridis on [``low``, ``high``].
    low, high : float
        The smallest and largest F_imp drawn, N s (the ends of the colour scale).
    reachable : int
        The number of reachable points (N).
    total : int
        The number of grid points.
    description : str
        One line saying what is drawn: where, material, speed, policy, colour scale and how
        many points are reachable.
    """

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    low: float
    high: float
    reachable: int
    total: int
    description: str


def _steps(a: np.ndarray) -> float:
    return float(np.min(np.diff(a))) if len(a) > 1 else 0.02


def map_drawing(mp: ImpulseMap | ImpulseVolume) -> MapDrawing:
    """The tiles of a workspace map: one tile per grid point, one colour scale.

    Parameters
    ----------
    mp : ImpulseMap or ImpulseVolume
        An :class:`ImpulseMap` (planar, or over a spatial arm's plane) or an
        :class:`ImpulseVolume` (a tile layer for every z-slice).

    Returns
    -------
    MapDrawing
        The tiles of the reachable points, coloured by F_imp (eq. 19).

    Raises
    ------
    impulsekit.core.errors.InputError
        No point of the map is reachable.
    """
    if isinstance(mp, ImpulseVolume):
        Z, Y, X = np.meshgrid(mp.z, mp.y, mp.x, indexing="ij")
        centers = np.stack([X, Y, Z], -1).reshape(-1, 3)
        du, dv = _steps(mp.x) / 2, _steps(mp.y) / 2
        offsets = np.array([[-du, -dv, 0], [du, -dv, 0], [du, dv, 0], [-du, dv, 0]])
        corners = centers[:, None, :] + offsets[None]
        where = f"{len(mp.z)} slices z = const"
    else:
        U, V = np.meshgrid(mp.x, mp.y)
        du, dv = _steps(mp.x) / 2, _steps(mp.y) / 2
        cu = np.stack([U - du, U + du, U + du, U - du], -1)
        cv = np.stack([V - dv, V - dv, V + dv, V + dv], -1)
        if mp.plane is None:
            corners = pad3(np.stack([cu, cv], -1)).reshape(-1, 4, 3)
            where = "the x-y plane"
        else:
            corners = mp.plane.points(cu, cv).reshape(-1, 4, 3)
            where = mp.plane.describe()
    imp = np.asarray(mp.impulse, float).reshape(-1)
    ok = np.asarray(mp.reachable, bool).reshape(-1) & np.isfinite(imp)
    if not ok.any():
        raise InputError(f"map: no point of the {mp.model} map is reachable; nothing to draw")
    lo, hi = float(imp[ok].min()), float(imp[ok].max())
    V, F = shapes.tiles(corners[ok])
    colors = np.repeat(viridis(imp[ok], lo, hi), 4, axis=0)
    desc = (f"F_imp over {where}, {material_label(mp.workpiece_mass)}, {mp.speed:g} m/s, policy {mp.policy.name}: "
            f"{lo:.3g} (violet) to {hi:.3g} N s (yellow); {int(ok.sum())} of {ok.size} points reachable")
    return MapDrawing(V, F, colors, lo, hi, int(ok.sum()), ok.size, desc)


def colour_bar_html(lo: float, hi: float, unit: str = "N s", stops: int = 11) -> str:
    """The map's colour scale as a small HTML bar for the control panel: viridis from ``lo``
    (left) to ``hi`` (right), the ends and the middle labelled.

    Parameters
    ----------
    lo, hi : float
        The ends of the scale (the map's smallest and largest F_imp).
    unit : str, optional
        The values' unit, shown with the labels.
    stops : int, optional
        The gradient's colour stops (viridis at evenly spaced values).

    Returns
    -------
    str
        HTML: a ``div`` with a CSS linear gradient and the three labels.
    """
    values = np.linspace(lo, hi, stops)
    rgb = viridis(values, lo, hi)
    grad = ", ".join(f"rgb({r}, {g}, {b}) {100 * k / (stops - 1):.0f}%" for k, (r, g, b) in enumerate(rgb))
    label = '<span style="flex: 1; text-align: {}">{:.3g}</span>'
    labels = "".join(label.format(a, v) for a, v in zip(("left", "center", "right"), (lo, 0.5 * (lo + hi), hi)))
    return (f'<div class="ik-colour-bar" style="margin: 0.3em 0">'
            f'<div style="height: 0.9em; border-radius: 2px; background: linear-gradient(to right, {grad})"></div>'
            f'<div style="display: flex; font-size: 0.85em">{labels}</div>'
            f'<div style="font-size: 0.85em; text-align: center">F_imp, {html.escape(unit)}</div></div>')


def wrapped_html(markdown_bold: str, text: str) -> str:
    """A panel line that wraps anywhere (a long policy string or file name stays inside the
    panel): ``<b>markdown_bold</b>: text``, both escaped.

    Parameters
    ----------
    markdown_bold : str
        The line's heading.
    text : str
        The rest of the line.

    Returns
    -------
    str
        HTML.
    """
    return (f'<div class="ik-wrap" style="overflow-wrap: anywhere; word-break: break-word; font-size: 0.875em">'
            f"<b>{html.escape(markdown_bold)}</b>: {html.escape(text)}</div>")


# ----------------------------------------------------------------------------- results


@dataclass
class Optimum:
    """Postures to show from an optimisation result.

    Parameters
    ----------
    kind : {"posture", "stroke"}
        One posture, or a sequence to animate.
    q : ndarray, shape (K, n)
        The independent joints, rad.
    points : ndarray, shape (K, 3)
        The contact points, m, base frame.
    impulse : ndarray, shape (K,)
        F_imp, N s (NaN where the result gives none).
    label : str
        A one-line description for the view.
    """

    kind: str
    q: np.ndarray
    points: np.ndarray
    impulse: np.ndarray
    label: str


def _joints(model, entry, where: str) -> np.ndarray:
    if not isinstance(entry, dict):
        raise InputError(f"{where}: expected an object joint name -> angle, got {type(entry).__name__}")
    missing = [j for j in model.joints if j not in entry]
    if missing:
        raise InputError(f"{where}: expected the joints of {model.name} ({', '.join(model.joints)}), missing {', '.join(missing)}")
    try:
        q = np.array([float(entry[j]) for j in model.joints])
    except (TypeError, ValueError):
        raise InputError(f"{where}: expected numbers") from None
    if not np.all(np.isfinite(q)):
        raise InputError(f"{where}: expected finite angles, got {q.tolist()}")
    return q[model.independent_index]


def _read(source) -> tuple[dict, str]:
    if isinstance(source, dict):
        return source, "optimum"
    if hasattr(source, "to_dict"):
        return source.to_dict(), "optimum"
    path = Path(source)
    try:
        return json.loads(path.read_text()), str(path)
    except OSError as exc:
        raise InputError(f"{path}: cannot read the result file ({exc.strerror or type(exc).__name__})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a JSON result file ({exc})") from None


def read_optimum(model, source) -> Optimum:
    """The posture (``impulsekit optimize``) or the stroke (``impulsekit stroke``) of a result.

    Parameters
    ----------
    model : impulsekit.model.Model
        The model shown; the result must be of it.
    source : str, pathlib.Path, dict or result object
        A result file written by ``--out`` or printed by ``--json``, its dict, or an
        :class:`~impulsekit.optimize.OptimizationResult` /
        :class:`~impulsekit.optimize.StrokeResult`.

    Returns
    -------
    Optimum
        ``kind`` "stroke" for a result with ``points``, "posture" for one with ``joints``.

    Raises
    ------
    impulsekit.core.errors.InputError
        Naming the file and the field: the file cannot be read or is not JSON; the result is of
        another model, or has no answer (``success: false``, no ``joints`` nor ``points``); or
        its joints are missing or not finite numbers.
    """
    d, name = _read(source)
    if not isinstance(d, dict):
        raise InputError(f"{name}: expected a JSON object (an optimize or stroke result)")
    if d.get("model") not in (None, model.name):
        raise InputError(f"{name}: model: expected {model.name!r} (the model shown), got {d.get('model')!r}")
    if d.get("success") is False:
        raise InputError(f"{name}: success: false (status {d.get('status')!r}: {d.get('message', '')}); no posture to show")
    if isinstance(d.get("points"), list):
        pts = d["points"]
        if not pts:
            raise InputError(f"{name}: points: empty stroke")
        q = np.array([_joints(model, p.get("joints") if isinstance(p, dict) else None, f"{name}: points[{k}].joints") for k, p in enumerate(pts)])
        P = pad3(np.array([model.contact_position(qk) for qk in q]))
        imp = np.array([float(p.get("impulse", math.nan)) for p in pts])
        label = f"stroke ({d.get('objective', 'mean')} F_imp {d.get('impulse', math.nan):.4g} N s) at height {d.get('height', math.nan):.3g} m"
        return Optimum("stroke", q, P, imp, label)
    if "joints" in d:
        q = _joints(model, d["joints"], f"{name}: joints")[None, :]
        imp = float(d["impulse"]) if isinstance(d.get("impulse"), (int, float)) else math.nan
        return Optimum("posture", q, pad3(model.contact_position(q[0]))[None, :], np.array([imp]), f"impulse-optimal posture, F_imp {imp:.4g} N s")
    raise InputError(f"{name}: expected an optimize result (field joints) or a stroke result (field points)")
