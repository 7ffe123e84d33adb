"""The 3-D view (impulsekit.view, ``impulsekit view``): what it draws checked against independent
formulations, URDF meshes against the model's kinematics, bad input, and the real thing served
by the command line and drawn by headless Chromium."""

from __future__ import annotations

import base64
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

viser = pytest.importorskip("viser")

from impulsekit.cli import main  # noqa: E402
from impulsekit.core.errors import InputError  # noqa: E402
from impulsekit.viewer import ArmView, shapes  # noqa: E402
from impulsekit.viewer.content import geometry_drawing, map_drawing, read_optimum  # noqa: E402
from impulsekit.viewer.meshes import UrdfArm  # noqa: E402

UI_TIMEOUT_MS = 30_000  # a ceiling for the page to react, not a speed target: 5 s timed out on a loaded 2-core machine

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
Q = [0.3, 1.2, 0.0]

TINY_URDF = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="base"><visual><geometry><mesh filename="package://tiny/meshes/base.stl"/></geometry></visual></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <link name="upper"><inertial><mass value="1.2"/><origin xyz="0 0 0.15"/><inertia ixx="0.01" iyy="0.01" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><mesh filename="package://tiny/meshes/upper.stl"/></geometry></visual></link>
  <joint name="pitch" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0 0 0.3" rpy="0.2 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="5"/></joint>
  <link name="fore"><inertial><mass value="0.8"/><origin xyz="0.12 0 0"/><inertia ixx="0.001" iyy="0.006" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.12 0 0"/><geometry><mesh filename="package://tiny/meshes/fore.stl"/></geometry></visual></link>
</robot>
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, derive_spec):
    """A 2-joint spatial arm from a URDF with STL meshes found through package://, and the model derived from it."""
    import trimesh

    root = tmp_path_factory.mktemp("urdf") / "tiny"
    (root / "meshes").mkdir(parents=True)
    (root / "urdf").mkdir()
    for name, ext in (("base", (0.1, 0.1, 0.1)), ("upper", (0.05, 0.05, 0.3)), ("fore", (0.24, 0.04, 0.04))):
        trimesh.creation.box(ext).export(root / "meshes" / f"{name}.stl")
    urdf = root / "urdf" / "tiny.urdf"
    urdf.write_text(TINY_URDF)
    return urdf, derive_spec(urdf, contact_link="fore", contact_xyz=(0.25, 0.0, 0.0))


@pytest.fixture
def no_server(monkeypatch):
    """Counts viser servers started: bad input must be refused before one is."""
    started = []
    real = viser.ViserServer
    monkeypatch.setattr(viser, "ViserServer", lambda *a, **k: started.append(1) or real(*a, **k))
    return started


def test_capsule_and_arrow_span_their_points():
    p0, p1 = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.1, 0.0])
    V, F = shapes.capsule(p0, p1, 0.02)
    # every vertex is 0.02 m from the segment p0-p1 (a capsule), and both ends are reached
    t = np.clip((V - p0) @ (p1 - p0) / np.dot(p1 - p0, p1 - p0), 0, 1)
    dist = np.linalg.norm(V - (p0 + t[:, None] * (p1 - p0)), axis=1)
    assert np.allclose(dist, 0.02, atol=1e-12)
    assert np.isclose(((V - p0) @ (p1 - p0)).min() / np.linalg.norm(p1 - p0), -0.02) and F.max() < len(V)
    V, F = shapes.arrow(p0, [0, 0, 2.0], 0.3, 0.01)
    assert np.allclose(V[:, 2].max() - p0[2], 0.3) and np.allclose(V[:, :2].mean(axis=0), p0[:2], atol=1e-12)


def test_planar_geometry_drawing_matches_the_generated_impulse(human_arm):
    """Eq. (18) with the chip, read off the drawn fan along a direction n, times |v|, equals the
    generated impulse function (eq. 19, casadi, not the numpy path of impulse_geometry)."""
    g = geometry_drawing(human_arm, Q, "hard", 0.0, resolution=32)
    V, _ = g.meshes["normalized_workpiece"]
    center = V[0]
    for k in (0, 9, 50, 101):
        d = V[1 + k] - center
        r, n = np.linalg.norm(d), d / np.linalg.norm(d)
        assert np.isclose(r / g.scales["normalized_workpiece"] * 0.6, human_arm.impulse(Q, n[:2], 0.6, "hard"), rtol=1e-9)
    Vw, _ = g.meshes["walker"]  # Walker's ellipse: F^T G I*^-2 G^T F = 1 on the drawn curve
    A = g.geometry.walker_matrix
    F = (Vw[1:] - Vw[0])[:, :2] / g.scales["walker"]
    assert np.allclose(np.einsum("ki,ij,kj->k", F, A, F), 1.0, rtol=1e-9)


def test_spatial_geometry_surface_matches_the_generated_impulse(tiny):
    _, model = tiny
    q = [0.4, 0.7]
    g = geometry_drawing(model, q, 0.7, 0.2, resolution=12)
    V, F = g.meshes["normalized_workpiece"]
    assert F.max() < len(V) and len(V) == 12 * 24
    c = model.contact_position(q)
    for k in (30, 77, 200):
        d = V[k] - c
        r, n = np.linalg.norm(d), d / np.linalg.norm(d)
        if not g.clipped["normalized_workpiece"]:
            assert np.isclose(r / g.scales["normalized_workpiece"] * 0.5, model.impulse(q, n, 0.5, 0.7, 0.2), rtol=1e-9)


def test_map_tiles_carry_the_map(human_arm):
    from impulsekit.analysis import grid, impulse_map

    mp = impulse_map(human_arm, grid(0.35, 0.65, 0.1), grid(-0.4, 0.4, 0.2), None)
    md = map_drawing(mp)
    ok = mp.reachable & np.isfinite(mp.impulse)
    assert md.reachable == int(ok.sum()) and len(md.vertices) == 4 * md.reachable and len(md.faces) == 2 * md.reachable
    centers = md.vertices.reshape(-1, 4, 3).mean(axis=1)  # each tile is centred on its grid point, in z = 0
    X, Y = np.meshgrid(mp.x, mp.y)
    assert np.allclose(centers, np.c_[X[ok], Y[ok], np.zeros(ok.sum())])
    # the largest impulse is the brightest (viridis: yellow has the most red + green)
    bright = md.colors[::4].astype(int)[:, :2].sum(axis=1)
    assert np.argmax(bright) == np.argmax(mp.impulse[ok])


def test_urdf_meshes_follow_the_model(tiny, tmp_path, caplog):
    urdf, model = tiny
    arm = UrdfArm(model, urdf)
    assert len(arm.urdf.scene.geometry) == 3  # every mesh was found through package://
    rng = np.random.default_rng(3)
    for q in rng.uniform(-1.5, 1.5, (5, 2)):  # yourdfpy's forward kinematics against the derived model
        assert np.allclose(arm.link_origins(q), model.body_positions(q)[0][:, 1:], atol=1e-12)
    other = urdf.parent  # beside the first: the same meshes
    (other / "other.urdf").write_text(TINY_URDF.replace('xyz="0 0 0.3" rpy="0.2 0 0"', 'xyz="0 0 0.35" rpy="0.2 0 0"'))
    with pytest.raises(InputError, match="link fore is 0.05 m away from where"):
        UrdfArm(model, other / "other.urdf")
    (other / "renamed.urdf").write_text(TINY_URDF.replace('"pitch"', '"tilt"'))
    with pytest.raises(InputError, match="joints pitch of .* are not in this URDF"):
        UrdfArm(model, other / "renamed.urdf")
    (tmp_path / "alone.urdf").write_text(TINY_URDF)  # no meshes anywhere near it
    with pytest.raises(InputError, match="alone.urdf: no visual mesh could be loaded"):
        UrdfArm(model, tmp_path / "alone.urdf")


def _stroke(model, n=4):
    """A stroke result as ``impulsekit stroke --json`` writes it, from postures along a line."""
    qs = [np.array([0.1 + 0.1 * k, 1.3 - 0.1 * k, 0.0]) for k in range(n)]
    return {"model": model.name, "status": "optimal", "success": True, "objective": "mean", "impulse": 0.2, "height": -0.3,
            "points": [{"s": float(k), "contact_point": model.contact_position(q).tolist(), "impulse": model.impulse(q, (1, 0), 0.6, "soft"),
                        "joints": dict(zip(model.joints, q.tolist()))} for k, q in enumerate(qs)]}, qs


def test_stroke_is_animated_and_sliders_move_the_arm(human_arm):
    res, qs = _stroke(human_arm)
    import impulsekit as ik

    with ik.view(human_arm, optimum=res, geometry=False, animate=True) as v:  # the lazy entry of the package root
        assert isinstance(v, ArmView) and v.optimum.kind == "stroke" and np.allclose(v.q, qs[0])
        seen = set()
        t0 = time.monotonic()
        while len(seen) < 3 and time.monotonic() - t0 < 5:
            seen.add(int(np.argmin([np.linalg.norm(v.q - q) for q in qs])))
            time.sleep(0.05)
        assert len(seen) >= 3, "the stroke animation did not move through its postures"
        v._play.value = False
        time.sleep(0.25)
        v._sliders[1].value = 0.5  # what a browser's slider does: the posture and the impulse follow
        v._on_slider(None)
        assert np.isclose(v.q[1], 0.5)
        assert f"{human_arm.impulse(v.q, (1, 0), 0.6, 'soft'):.4g} N s" in v._readout.content


def test_results_of_another_model_or_without_answer_are_refused(human_arm, testbed, tmp_path, no_server):
    res, _ = _stroke(human_arm)
    p = tmp_path / "stroke.json"
    p.write_text(json.dumps(res))
    assert read_optimum(human_arm, p).kind == "stroke"
    with pytest.raises(InputError, match=r"stroke.json: model: expected 'testbed'"):
        ArmView(testbed, optimum=p)
    p.write_text(json.dumps({"model": "human_arm", "success": False, "status": "infeasible", "message": "no start"}))
    with pytest.raises(InputError, match="success: false"):
        ArmView(human_arm, optimum=p)
    p.write_text(json.dumps({"model": "human_arm", "joints": {"arm/shoulder": 0.1}}))
    with pytest.raises(InputError, match="joints: expected the joints of human_arm .* missing arm/elbow, arm/wrist"):
        ArmView(human_arm, optimum=p)
    assert not no_server


@pytest.mark.parametrize("argv, message", [
    (["--q", "1,2"], "--q: expected 3 numbers, got 2"),
    (["--optimum", "missing.json"], "missing.json: cannot read the result file"),
    (["--urdf", "none.urdf"], "--urdf none.urdf: no such file"),
    (["--map", "0,1,0"], "--map: expected 4 numbers, got 3"),
    (["--plane", "xy"], "--plane: only with --map"),
    (["--direction", "0,0"], "direction: expected a non-zero vector"),
])
def test_cli_bad_input_is_one_line_and_starts_nothing(argv, message, capsys, no_server, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["view", "human_arm", "--no-browser", "--port", "0", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"impulsekit view: {message}"] or (len(err) == 1 and message in err[0]), err
    assert not no_server


def _orange(img: np.ndarray) -> np.ndarray:
    """Pixels of the links' orange (235, 125, 35) under the scene's shading: red well above green above blue."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 120) & (r - g > 40) & (g - b > 35) & (g > 50)


def _red(img: np.ndarray) -> np.ndarray:
    """Pixels of the contact's red (200, 20, 20), also seen through the translucent red of eq. (18)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 120) & (r - g > 70) & (abs(g - b) < 30)


def test_the_command_line_serves_a_scene_that_chromium_draws(human_arm, tmp_path):
    """`impulsekit view` on a port the OS chose, opened in headless Chromium: the scene is drawn
    (the arm's orange, the contact's red), a posture typed into the page updates the impulse,
    nothing is fetched from elsewhere, and Ctrl-C stops the server."""
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} missing (apt-get install -y chromium)")
    from PIL import Image
    from playwright.sync_api import sync_playwright

    exe = shutil.which("impulsekit", path=str(Path(sys.executable).parent)) or "impulsekit"
    proc = subprocess.Popen([exe, "view", "human_arm", "--q", ",".join(map(str, Q)), "--geometry", "--port", "0", "--no-browser"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        line = proc.stdout.readline()  # --port 0: the OS picks a free port, the command prints it
        found = re.search(r" at (http://127\.0\.0\.1:\d+) ", line)
        assert found, (line, proc.stderr.read() if proc.poll() is not None else "")
        url = found.group(1)
        with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
                                                        viewport={"width": 1000, "height": 700})
            try:
                page = ctx.new_page()
                requests: list[str] = []
                page.on("request", lambda r: requests.append(r.url))
                page.goto(url)
                cdp = ctx.new_cdp_session(page)
                deadline = time.monotonic() + 30
                img = None
                while time.monotonic() < deadline:
                    png = base64.b64decode(cdp.send("Page.captureScreenshot", {"format": "png"})["data"])
                    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
                    if _orange(img[:, :600]).sum() > 400 and _red(img[:, :600]).sum() > 100:
                        break
                    time.sleep(0.3)
                (tmp_path / "view.png").write_bytes(png)
                assert img.std() > 10, "blank page"
                assert _orange(img[:, :600]).sum() > 400, f"the arm's orange is missing from the scene ({tmp_path / 'view.png'})"
                assert _red(img[:, :600]).sum() > 100, "the contact point's red is missing"
                # type a posture into the elbow's number box: the readout follows the model's impulse
                box = page.locator("input.mantine-NumberInput-input").nth(1)  # the elbow slider's number box
                box.fill("0.6", timeout=UI_TIMEOUT_MS)
                box.press("Tab")
                want = f"F_imp = {human_arm.impulse([0.3, 0.6, 0.0], (1, 0), 0.6, 'soft'):.4g} N s"
                page.get_by_text(want).wait_for(timeout=UI_TIMEOUT_MS)
                outside = [u for u in requests if not u.startswith((url, "blob:", "data:"))]
                assert not outside, f"the page fetched from elsewhere: {outside}"
            finally:
                ctx.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)  # the command gives the server STOP_TIMEOUT (5 s) to stop, then exits
        assert proc.returncode == 0 and err.strip().splitlines()[-1] == "impulsekit view: stopped", err
        with pytest.raises(OSError):
            urllib.request.urlopen(url, timeout=2)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()  # reaps it and closes the pipes


@pytest.mark.parametrize("how", ["blocked", "ignored"])
def test_ctrl_c_stops_the_command_even_when_sigint_was_blocked_or_ignored_by_its_parent(how):
    """A blocked or ignored SIGINT is inherited across exec (a test runner's worker, a job shell,
    a supervisor): the command restores it, so Ctrl-C still stops the server."""
    pytest.importorskip("viser")
    exe = shutil.which("impulsekit", path=str(Path(sys.executable).parent)) or "impulsekit"

    def inherit():
        if how == "blocked":
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        else:
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    proc = subprocess.Popen([exe, "view", "human_arm", "--q", "0.3,1.2,0", "--port", "0", "--no-browser"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=inherit)
    try:
        assert "serving human_arm at http://127.0.0.1:" in proc.stdout.readline()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0 and err.strip().splitlines()[-1] == "impulsekit view: stopped", err
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()


SPATIAL_RRR = """
name = "rrr_spatial"
gravity = [0, 0, -9.81]

[[chain]]
name = "arm"

[[chain.link]]
name = "turret"
joint = { name = "yaw", type = "revolute", axis = [0, 0, 1], limits = [-3, 3] }
mass = 1.0
com = [0, 0, 0.05]
inertia = [0.002, 0.002, 0.001]

[[chain.link]]
name = "upper"
joint = { name = "shoulder", type = "revolute", axis = [0, 1, 0], xyz = [0, 0, 0.1], limits = [-3, 3] }
mass = 1.5
com = [0.15, 0, 0]
inertia = [0.001, 0.012, 0.012]

[[chain.link]]
name = "fore"
joint = { name = "elbow", type = "revolute", axis = [0, 1, 0], xyz = [0.3, 0, 0], limits = [-2.8, 2.8] }
mass = 1.0
com = [0.125, 0, 0]
inertia = [0.0005, 0.006, 0.006]

[contact]
chain = "arm"
link = "fore"
xyz = [0.25, 0, 0]
"""


def _viridis_like(img: np.ndarray) -> np.ndarray:
    """Pixels of the map's viridis colours under the scene's lights: with the white the light adds
    taken out (each pixel less its smallest channel, over its chroma), nearest a colour of the
    scale within 0.12, and coloured enough (the grey grid, white background and slate joints are
    not; orange and red are off the scale)."""
    from matplotlib import colormaps

    scale = colormaps["viridis"](np.linspace(0, 1, 64))[:, :3] * 255
    scale = (scale - scale.min(axis=1, keepdims=True)) / np.ptp(scale, axis=1, keepdims=True)
    rgb = img[..., :3].astype(float)
    chroma = np.ptp(rgb, axis=-1)
    hue = (rgb - rgb.min(axis=-1, keepdims=True)) / np.maximum(chroma, 1)[..., None]
    near = np.min(np.linalg.norm(hue[..., None, :] - scale, axis=-1), axis=-1) < 0.12
    return near & (chroma > 25)


def test_tiles_are_instances_of_one_cell():
    corners = np.array([[[0, 0, 0], [0.1, 0, 0], [0.1, 0, 0.1], [0, 0, 0.1]]], float) + np.array([[0.3, 0, 0.2]])[:, None] * np.arange(3)[:, None, None]
    tile, faces, centers = shapes.tile_instances(corners)
    assert np.allclose(centers, corners.mean(axis=1)) and np.allclose(tile + centers[1], corners[1])
    bad = corners.copy()
    bad[2, 2, 2] += 0.01  # one cell of another shape: not a grid
    with pytest.raises(ValueError, match="not a regular grid"):
        shapes.tile_instances(bad)


def test_a_vertical_map_is_seen_from_the_default_camera_with_its_colour_bar(derive_spec, tmp_path):
    """A spatial arm's map on the vertical x-z plane, served by `impulsekit view` and drawn by
    headless Chromium from the default camera: the map's viridis colours fill part of the scene
    (the one-sided glTF tiles showed their culled back there, or black), the panel carries a
    colour bar whose ends are the map's range, a long policy string wraps inside the panel, and
    the joint sliders step 0.01 rad."""
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} missing (apt-get install -y chromium)")
    from PIL import Image
    from playwright.sync_api import sync_playwright

    from impulsekit.analysis import grid, impulse_map

    spec = tmp_path / "rrr_spatial.toml"
    spec.write_text(SPATIAL_RRR)
    model = derive_spec(spec)
    policy = "branch:arm/elbow>=0,branch:arm/shoulder<=0"  # long, without a space to break at
    box, q = (0.15, 0.45, -0.1, 0.3), [0.0, -0.6, 1.2]
    mp = impulse_map(model, grid(box[0], box[1], 0.03), grid(box[2], box[3], 0.03), policy, plane="xz")
    assert mp.reachable.mean() > 0.8
    with ArmView(model, q, geometry=False) as v:
        assert [s.step for s in v._sliders] == [0.01] * 3
    exe = shutil.which("impulsekit", path=str(Path(sys.executable).parent)) or "impulsekit"
    proc = subprocess.Popen([exe, "view", str(model.path), "--q", ",".join(map(str, q)), "--map", ",".join(map(str, box)), "--step", "0.03",
                             "--plane", "xz", "--policy", policy, "--port", "0", "--no-browser"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        line = proc.stdout.readline()
        found = re.search(r" at (http://127\.0\.0\.1:\d+) ", line)
        assert found, (line, proc.stderr.read() if proc.poll() is not None else "")
        with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
                                                        viewport={"width": 1000, "height": 700})
            try:
                page = ctx.new_page()
                page.goto(found.group(1))
                cdp = ctx.new_cdp_session(page)
                deadline, img = time.monotonic() + 30, None  # a software renderer on a busy machine: left as soon as drawn
                while time.monotonic() < deadline:
                    png = base64.b64decode(cdp.send("Page.captureScreenshot", {"format": "png"})["data"])
                    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
                    if _viridis_like(img[:, :600]).sum() > 3000:
                        break
                    time.sleep(0.3)
                (tmp_path / "vertical_map.png").write_bytes(png)
                page.locator(".ik-colour-bar").wait_for(timeout=UI_TIMEOUT_MS)
                bar = page.locator(".ik-colour-bar").inner_text()
                wraps = page.evaluate("[...document.querySelectorAll('.ik-wrap')].map(e => [e.scrollWidth, e.clientWidth, e.innerText])")
            finally:
                ctx.close()
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
    seen = int(_viridis_like(img[:, :600]).sum())
    assert seen > 3000, f"the vertical map's colours cover {seen} px of the scene ({tmp_path / 'vertical_map.png'})"
    lo, hi = np.nanmin(mp.impulse), np.nanmax(mp.impulse)
    assert f"{lo:.3g}" in bar and f"{hi:.3g}" in bar and "N s" in bar, bar
    assert wraps and any(policy in w[2].replace("\n", "") for w in wraps), wraps
    assert all(sw <= cw + 1 for sw, cw, _ in wraps), f"a panel line overflows: {wraps}"
