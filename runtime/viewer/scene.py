"""The interactive 3-D scene in the browser: :class:`ArmView` serves a model with viser.

viser (https://viser.studio, the ``view`` extra) runs a small web server in a background
thread and ships its built client inside the wheel, so nothing is downloaded when a scene is
shown. The scene holds the arm (URDF meshes when a URDF is given, capsules from the model's
``body_positions`` otherwise), the contact point and the saw direction, Walker's ellipsoid and
the normalised impulse geometry (eqs. 15, 17, 18) as surfaces around the contact point, a
workspace map as coloured tiles, and the postures of an optimisation or a stroke (animated).
Joint sliders move the arm and update the impulse live.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import threading
import time
import webbrowser
from collections.abc import Callable

import numpy as np

import impulsekit.viewer.shapes as shapes
from impulsekit.core.errors import AssemblyError, ImpulsekitError, InputError
from impulsekit.model import Model, load
from impulsekit.planes import up_direction
from impulsekit.viewer.content import (
    SURFACES,
    arm_polylines,
    colour_bar_html,
    geometry_drawing,
    map_drawing,
    pad3,
    reach,
    read_optimum,
    wrapped_html,
)
from impulsekit.viewer.meshes import UrdfArm

log = logging.getLogger(__name__)

STOP_TIMEOUT = 5.0
"""Seconds the command line waits for the server to stop after Ctrl-C before it exits anyway."""

ARM = (235, 125, 35)  # links (and URDF meshes): orange
JOINT = (55, 60, 75)  # joints and bases: slate
CONTACT = (200, 20, 20)  # contact point and saw direction: red
OPTIMUM = (250, 200, 0)  # the optimum's contact point and the stroke: gold
SLIDER_STEP = 0.01
"""The joint sliders' step, rad (m for a prismatic joint)."""


def _viser():
    try:
        import viser
    except ImportError:
        raise ImpulsekitError('the 3-D view needs viser: pip install "impulsekit[view]"') from None
    return viser


def _vector(v, n: int, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.size != n or not np.all(np.isfinite(a)):
        raise InputError(f"{what}: expected {n} finite numbers, got {a.tolist()}")
    return a


def default_posture(model: Model) -> np.ndarray:
    """The middle of each joint's limits (0 where a limit is infinite).

    Parameters
    ----------
    model : Model
        The model (its ``limits``).

    Returns
    -------
    ndarray, shape (n,)
        The posture of the independent joints, rad (m for a prismatic joint).
    """
    lo, hi = model.limits[:, 0], model.limits[:, 1]
    return np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)


class ArmView:
    """A model in the browser: the arm at a posture with its impulse geometry, a map, an optimum.

    Everything is checked before the server starts: bad input raises
    :class:`~impulsekit.core.errors.InputError` and leaves nothing running. Call :meth:`stop`
    (or use the view as a context manager) to end the server.

    Parameters
    ----------
    model : Model or str or pathlib.Path
        A :class:`~impulsekit.model.Model`, or a name or folder for
        :func:`~impulsekit.model.load`.
    q : array_like, shape (n,), optional
        The independent joints, rad; default the optimum's posture, else the middle of the
        limits (:func:`default_posture`).
    geometry : bool, optional
        Draw Walker's ellipsoid (eq. 15), the normalised impact geometry (eq. 17) and the
        external impulse with the chip (eq. 18 + 1/M_c) around the contact point.
    map : ImpulseMap or ImpulseVolume, optional
        An :class:`~impulsekit.analysis.ImpulseMap` or
        :class:`~impulsekit.analysis.ImpulseVolume` drawn as coloured tiles (viridis,
        unreachable points left out).
    optimum : str, pathlib.Path, dict or result object, optional
        An optimize or stroke result (file, dict or result object); a stroke is animated.
    urdf : str or pathlib.Path, optional
        A URDF file with visual meshes for a serial model derived from it (link and joint
        names as in the model); without it links are drawn as capsules.
    direction : array_like, shape (task_dim,), optional
        The saw direction n in the base frame (any non-zero length; normalised); default +x.
    speed : float, optional
        Contact speed |v_I|, m/s (positive); default 0.6.
    workpiece_mass : float or str, optional
        M_c, kg, or a material name; default ``"soft"``.
    restitution : float, optional
        Coefficient of restitution e; default 0.
    animate : bool, optional
        A stroke result starts playing (the initial state of the "play the stroke" box).
    host : str, optional
        Where to serve; default 127.0.0.1.
    port : int, optional
        The TCP port; default 0, a free port chosen by the OS.

    Raises
    ------
    impulsekit.core.errors.InputError
        Bad input (a posture or direction of the wrong size or not finite, a zero direction,
        a non-positive speed, a bad optimum, URDF or map), before the server starts.
    impulsekit.core.errors.ImpulsekitError
        viser (the ``view`` extra) is not installed; or, from
        :meth:`~impulsekit.model.Model.impulse`, the task cannot be evaluated at ``q``
        (e.g. :class:`~impulsekit.core.errors.AssemblyError` when it does not assemble).
    """

    def __init__(self, model, q=None, *, geometry: bool = True, map=None, optimum=None, urdf=None, direction=None,
                 speed: float = 0.6, workpiece_mass: float | str = "soft", restitution: float = 0.0, animate: bool = True,
                 host: str = "127.0.0.1", port: int = 0):
        self.model = model if isinstance(model, Model) else load(model)
        m = self.model
        self.optimum = read_optimum(m, optimum) if optimum is not None else None
        if q is None:
            q = self.optimum.q[0] if self.optimum is not None else default_posture(m)
        self.q = _vector(q, m.n, "q")
        d = _vector([1.0] + [0.0] * (m.task_dim - 1) if direction is None else direction, m.task_dim, "direction")
        if not np.linalg.norm(d) > 0:
            raise InputError("direction: expected a non-zero vector")
        self.direction = d / np.linalg.norm(d)
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(f"speed: expected a positive speed in m/s, got {speed}")
        self.speed, self.workpiece_mass, self.restitution = float(speed), workpiece_mass, float(restitution)
        m.impulse(self.q, self.direction, self.speed, workpiece_mass, restitution)  # checks the task (and that q assembles)
        self.urdf = UrdfArm(m, urdf) if urdf is not None else None
        self._map = map_drawing(map) if map is not None else None
        self._reach = reach(m)
        self._radius = 0.025 * self._reach
        self._geometry = geometry
        self._scales = None
        if geometry:
            self._scales = geometry_drawing(m, self.q, workpiece_mass, restitution).scales
        self._lock = threading.RLock()
        self._syncing = False
        self._stop = threading.Event()
        self._player = None
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner; the library does not print
            self.server = _viser().ViserServer(host=host, port=port, verbose=False)
        try:
            self._build(animate)
        except BaseException:
            self.stop()
            raise

    # ------------------------------------------------------------------ serving
    @property
    def port(self) -> int:
        """The TCP port the scene is served on."""
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.port}"

    def open(self) -> None:
        """Open the scene in the default web browser."""
        webbrowser.open(self.url)

    def show(self, height: int = 500) -> None:
        """Embed the scene in a Jupyter notebook (viser's self-contained snapshot of the scene).

        Parameters
        ----------
        height : int, optional
            The height of the embedded scene, pixels.
        """
        self.server.scene.show(height=height)

    def _repr_html_(self) -> str:
        return f'<iframe src="{self.url}" width="100%" height="500" style="border:none"></iframe>'

    def stop(self) -> None:
        """Stop the stroke animation and the server."""
        self._stop.set()
        if self._player is not None and self._player is not threading.current_thread():
            self._player.join(timeout=2.0)
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    def __enter__(self) -> ArmView:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def __repr__(self) -> str:
        return f"<impulsekit view of {self.model.name!r} at {self.url}>"

    # ------------------------------------------------------------------ building
    def _build(self, animate: bool) -> None:
        m, sc = self.model, self.server.scene
        up = pad3(up_direction(m))
        sc.set_up_direction(tuple(up))
        # plain lights: shadows and the image-based environment light cost seconds per frame in a
        # software renderer (headless Chromium) and say nothing about the arm
        sc.configure_default_lights(enabled=True, cast_shadow=False)
        sc.configure_environment_map(hdri=None)
        sc.add_light_hemisphere("/lights/sky", intensity=1.6)
        sc.add_grid("/grid", width=4 * self._reach, height=4 * self._reach, cell_size=0.1, section_size=0.5,
                    plane="xy" if m.task_dim == 2 or abs(up[2]) > 0.9 else ("xz" if abs(up[1]) > 0.9 else "yz"),
                    position=(0.0, 0.0, -0.01 if m.task_dim == 2 else 0.0))
        self._camera(up)
        if self._map is not None:
            # instances of one tile, shaded on both sides: a glTF mesh (add_mesh_trimesh) is
            # one-sided, so a map on a vertical plane showed its culled back to the default
            # camera, and its front black (a metallic glTF material with no environment light)
            tile, faces, centers = shapes.tile_instances(self._map.vertices.reshape(-1, 4, 3))
            sc.add_batched_meshes_simple("/map", tile, faces, batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (len(centers), 1)),
                                         batched_positions=centers, batched_colors=self._map.colors[::4], lod="off",
                                         side="double", flat_shading=True, cast_shadow=False, receive_shadow=False,
                                         position=(0.0, 0.0, -0.004 if m.task_dim == 2 else 0.0))
        if self.urdf is not None:
            self.urdf.attach(self.server, "/arm/urdf", ARM)
        if self.optimum is not None:
            self._draw_optimum()
        self._gui(animate)
        self.set_posture(self.q)

    def _camera(self, up: np.ndarray) -> None:
        pts = np.concatenate(arm_polylines(self.model, self.q))
        center = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        if self.model.task_dim == 2:
            center = center + np.array([0.25 * self._reach, 0.0, 0.0])  # the arm left of the control panel
            eye = center + np.array([0.0, 0.0, 1.5 * self._reach])
        else:
            side = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
            side /= np.linalg.norm(side)
            eye = center + self._reach * (1.0 * side + 0.45 * up + 0.75 * np.cross(side, up))
        cam = self.server.initial_camera
        cam.position, cam.look_at, cam.up = tuple(eye), tuple(center), tuple(up if self.model.task_dim == 3 else (0.0, 1.0, 0.0))

    def _draw_optimum(self) -> None:
        opt, sc = self.optimum, self.server.scene
        sc.add_icosphere("/optimum/contact", radius=1.2 * self._radius, color=OPTIMUM, position=tuple(opt.points[0]))
        if opt.kind == "stroke" and len(opt.points) > 1:
            sc.add_line_segments("/optimum/stroke", shapes.polyline_segments(opt.points), OPTIMUM, thickness=0.6 * self._radius)

    def _gui(self, animate: bool) -> None:
        m, gui = self.model, self.server.gui
        kind = f"{m.n_joints} joints, {m.n} independent" if m.closed else f"{m.n} joints"
        gui.add_markdown(f"**{m.name}**: {kind}, {'planar' if m.planar else 'spatial'}"
                         + (", URDF meshes" if self.urdf is not None else ", links as capsules"))
        self._sliders = []
        with gui.add_folder("Posture (rad)"):
            for name, (lo, hi), v in zip(m.independent, m.limits, self.q):
                lo = min(lo if math.isfinite(lo) else -math.pi, v)
                hi = max(hi if math.isfinite(hi) else math.pi, v)
                # 0.01 rad (0.6 deg) a key press: the number box beside takes any value typed
                s = gui.add_slider(name, min=float(lo), max=float(hi), step=SLIDER_STEP, initial_value=float(v))
                s.on_update(self._on_slider)
                self._sliders.append(s)
        self._readout = gui.add_markdown("")
        if self._geometry:
            unit = {"walker": "", "normalized": " kg", "normalized_workpiece": " kg"}
            lines = [f"- {label} (drawn at {self._scales[key]:g} m per{unit[key] or ' unit'}{'' if key == 'walker' else ' of F_imp/|v|'})"
                     for key, label, _, _ in SURFACES]
            gui.add_markdown("**Impulse geometry** at the contact, red / blue / green:\n\n" + "\n".join(lines))
        if self._map is not None:  # HTML that wraps anywhere: a long policy string stays inside the panel
            gui.add_html(wrapped_html("Map", self._map.description))
            gui.add_html(colour_bar_html(self._map.low, self._map.high))
        if self.optimum is not None:
            gui.add_html(wrapped_html("Optimum", f"{self.optimum.label} (gold)"))
            if self.optimum.kind == "stroke":
                self._frame = gui.add_slider("stroke point", min=0, max=len(self.optimum.q) - 1, step=1, initial_value=0)
                self._frame.on_update(lambda _: self._show_frame(int(self._frame.value)))
                self._play = gui.add_checkbox("play the stroke", initial_value=animate)
                self._player = threading.Thread(target=self._animate, name="impulsekit-view-stroke", daemon=True)
                self._player.start()

    # ------------------------------------------------------------------ updating
    def _on_slider(self, _event) -> None:
        if not self._syncing:
            self.set_posture([s.value for s in self._sliders])

    def _show_frame(self, k: int) -> None:
        if not self._syncing:
            self.set_posture(self.optimum.q[k])

    def _animate(self) -> None:
        k = 0
        while not self._stop.wait(0.1):
            if self._play.value:
                k = (int(self._frame.value) + 1) % len(self.optimum.q)
                with self._lock:
                    self._syncing = True
                    try:
                        self._frame.value = k
                    finally:
                        self._syncing = False
                self.set_posture(self.optimum.q[k])

    def set_posture(self, q) -> None:
        """Move the arm to ``q`` and redraw the contact, the geometry and the impulse.

        A posture that does not assemble leaves the arm where it was and says so in the
        impulse readout.

        Parameters
        ----------
        q : array_like, shape (n,)
            The independent joints, rad.

        Raises
        ------
        impulsekit.core.errors.InputError
            ``q`` is not ``n`` finite numbers.
        """
        q = _vector(q, self.model.n, "q")
        with self._lock:
            try:
                self._redraw(q)
            except AssemblyError as exc:
                self._readout.content = f"**posture does not assemble**: {exc}"
                return
            self.q = q
            self._syncing = True
            try:
                for s, v in zip(self._sliders, q):
                    if abs(s.value - v) > 1e-9:
                        s.value = float(min(max(v, s.min), s.max))
            finally:
                self._syncing = False

    def _redraw(self, q: np.ndarray) -> None:
        m, sc, r = self.model, self.server.scene, self._radius
        chains = arm_polylines(m, q)  # raises AssemblyError first, before anything is redrawn
        if self.urdf is not None:
            self.urdf.update(q)
        else:
            for c, P in enumerate(chains):
                sc.add_box(f"/arm/chain{c}/base", color=JOINT, dimensions=(3 * r, 3 * r, 3 * r), position=tuple(P[0]))
                for i in range(len(P) - 1):
                    V, F = shapes.capsule(P[i], P[i + 1], r)
                    sc.add_mesh_simple(f"/arm/chain{c}/link{i}", V, F, color=ARM)
                    if i > 0:
                        sc.add_icosphere(f"/arm/chain{c}/joint{i}", radius=1.25 * r, color=JOINT, position=tuple(P[i]))
        p = pad3(m.contact_position(q))
        sc.add_icosphere("/contact/point", radius=1.5 * r, color=CONTACT, position=tuple(p))
        V, F = shapes.arrow(p, pad3(self.direction), 0.3 * self._reach, 0.25 * r)
        sc.add_mesh_simple("/contact/saw", V, F, color=CONTACT)
        if self._geometry:
            self._draw_geometry(q)
        self._readout.content = self._impulse_text(q, p)

    def _draw_geometry(self, q: np.ndarray) -> None:
        sc = self.server.scene
        g = geometry_drawing(self.model, q, self.workpiece_mass, self.restitution, scales=self._scales, target=self._reach / 5)
        planar = self.model.task_dim == 2
        for k, (key, _, color, opacity) in enumerate(SURFACES):
            V, F = g.meshes[key]
            if planar:
                V = V + np.array([0.0, 0.0, 0.002 * k])  # stacked: no z-fighting between the fans
            if key == "walker":
                ring = V[1:] if planar else V
                if planar:
                    sc.add_line_segments(f"/geometry/{key}", shapes.polyline_segments(np.r_[ring, ring[:1]]), color, thickness=0.2 * self._radius)
                else:
                    sc.add_mesh_simple(f"/geometry/{key}", V, F, color=color, wireframe=True)
            else:
                sc.add_mesh_simple(f"/geometry/{key}", V, F, color=color, opacity=opacity, side="double")

    def _impulse_text(self, q: np.ndarray, p: np.ndarray) -> str:
        m = self.model
        imp = float(m.impulse(q, self.direction, self.speed, self.workpiece_mass, self.restitution))
        arm = float(m.effective_mass(q, self.direction))
        n = ", ".join(f"{v:.3g}" for v in self.direction)
        where = ", ".join(f"{v:.3f}" for v in p[: m.task_dim])
        imp_text = "unbounded (singular posture along n)" if not math.isfinite(imp) else f"{imp:.4g} N s"
        return (f"**F_imp = {imp_text}** at {self.speed:g} m/s along [{n}], {self.workpiece_mass} workpiece  \n"
                f"arm effective mass along n: {arm:.4g} kg; contact at ({where}) m")


def view(model, q=None, *, open_browser: bool = False, **options) -> ArmView:
    """Serve ``model`` as an interactive 3-D scene in the browser; see :class:`ArmView`.

    In a notebook, ``v`` displays the live scene in an iframe; ``v.show()`` embeds a
    self-contained snapshot instead.

    Parameters
    ----------
    model : Model or str or pathlib.Path
        A :class:`~impulsekit.model.Model`, or a name or folder for
        :func:`~impulsekit.model.load`.
    q : array_like, shape (n,), optional
        The independent joints, rad; default as in :class:`ArmView`.
    open_browser : bool, optional
        Also open the scene in the default web browser.
    **options
        The keyword arguments of :class:`ArmView` (geometry, map, optimum, urdf, direction,
        speed, workpiece_mass, restitution, animate, host, port).

    Returns
    -------
    ArmView
        The running view; call its :meth:`~ArmView.stop` to end the server.

    Raises
    ------
    impulsekit.core.errors.InputError
        As :class:`ArmView`.

    Examples
    --------
    >>> v = view("human_arm", [0.3, 1.2, 0.0])  # doctest: +SKIP
    >>> v.url, v.stop()  # doctest: +SKIP
    """
    v = ArmView(model, q, **options)
    if open_browser:
        v.open()
    return v


def serve_forever(v: ArmView, poll: float = 0.5, on_ready: Callable[[], None] | None = None) -> bool:
    """Block until interrupted (Ctrl-C), then stop the view (the command line's loop).

    Parameters
    ----------
    v : ArmView
        The view to keep serving, stopped on the way out.
    poll : float, optional
        How long each sleep of the loop lasts, s.
    on_ready : callable, optional
        Called once inside the loop's Ctrl-C handling (the command line prints the address
        there), so that an interrupt from the moment it runs stops the view cleanly.

    Returns
    -------
    bool
        True when the server stopped within ``STOP_TIMEOUT``; False when its threads may still
        be running (the caller should then end the process without waiting for them).
    """
    try:
        if on_ready is not None:
            on_ready()
        while True:
            time.sleep(poll)
    except KeyboardInterrupt:
        pass
    finally:
        # Ctrl-C must end the command even when the server's own shutdown stalls (seen under
        # heavy load): stop it on a daemon thread and give it STOP_TIMEOUT seconds; the
        # process exit closes the port in any case
        stopper = threading.Thread(target=v.stop, name="impulsekit-view-stop", daemon=True)
        stopper.start()
        stopper.join(timeout=STOP_TIMEOUT)
        stopped = not stopper.is_alive()
        if not stopped:
            log.warning("the view server did not stop within %g s; exiting anyway", STOP_TIMEOUT)
    return stopped
