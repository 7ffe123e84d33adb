"""Spatial arms as first-class as planar ones: maps over planes and 3-D grids, stroke lines with
gravity-derived defaults, and the figures (issue 12, "Spatial arms" and "Figures").

The reference for every number is a single-point evaluation: the posture solver at the same
contact point (computed here from the documented plane / line rule, not by the code under
test), then the impulse written out from the contact Jacobian and the inertia matrix (eq. 19),
F_imp = |v| / (n^T G I*^-1 G^T n + 1/M_c), with numpy.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from impulsekit.analysis import impulse_geometry, impulse_map, impulse_volume, stroke_profile
from impulsekit.core.errors import InputError
from impulsekit.planes import intervals, parse_plane
from impulsekit.posture import PostureSolver

ARM4 = """\
# a spatial 4-DOF arm: shoulder yaw (z), shoulder pitch (y), elbow (y), wrist (y); gravity -z
name = "arm4"
gravity = [0, 0, -9.81]

[[chain]]
name = "arm"

[[chain.link]]
name = "base"
joint = { name = "yaw", type = "revolute", axis = [0, 0, 1], limits = [-3.1416, 3.1416] }
mass = 1.0
com = [0, 0, 0.05]
inertia = [0.004, 0.004, 0.002]

[[chain.link]]
name = "upper"
joint = { name = "shoulder", type = "revolute", axis = [0, 1, 0], xyz = [0, 0, 0.1], limits = [-3.1416, 3.1416] }
mass = 2.0
com = [0.15, 0, 0]
inertia = [0.002, 0.015, 0.015]

[[chain.link]]
name = "fore"
joint = { name = "elbow", type = "revolute", axis = [0, 1, 0], xyz = [0.3, 0, 0], limits = [-2.8, 0.0] }
mass = 1.2
com = [0.12, 0, 0]
inertia = [0.001, 0.006, 0.006]

[[chain.link]]
name = "hand"
joint = { name = "wrist", type = "revolute", axis = [0, 1, 0], xyz = [0.25, 0, 0], limits = [-1.2, 1.2] }
mass = 0.8
com = [0.1, 0, 0]
inertia = [0.0005, 0.003, 0.003]

[contact]
chain = "arm"
link = "hand"
xyz = [0.2, 0, 0]
"""
POLICY = "fix:arm/wrist=0"
SOFT = 0.35


@pytest.fixture(scope="session")
def arm4(derive_spec, tmp_path_factory):
    path = tmp_path_factory.mktemp("arm4") / "arm4.toml"
    path.write_text(ARM4)
    return derive_spec(path)


def reference_impulse(model, q, n, speed=0.6, mass=SOFT) -> float:
    """eq. (19) from G and I* (numpy), for one posture."""
    G, inertia = model.contact_jacobian(q), model.inertia(q)
    n = np.asarray(n, float) / np.linalg.norm(n)
    return speed / (n @ G @ np.linalg.solve(inertia, G.T) @ n + 1.0 / mass)


def single_point(model, point, n, mass=SOFT) -> float:
    q = PostureSolver(model, POLICY).posture(point)
    np.testing.assert_allclose(model.contact_position(q), point, atol=1e-9)
    return reference_impulse(model, q, n, mass=mass)


# ----------------------------------------------------------------------------- planes and maps


def test_plane_axes_follow_the_documented_rule():
    up = np.array([0.0, 0.0, 1.0])
    n = np.array([1.0, 1.0, 0.5]) / np.linalg.norm([1.0, 1.0, 0.5])
    pl = parse_plane("1,1,0.5:0.1,0,0.2", up)
    v = up - (up @ n) * n
    v /= np.linalg.norm(v)
    np.testing.assert_allclose(pl.v, v, atol=1e-12)  # v: up projected into the plane
    np.testing.assert_allclose(pl.u, np.cross(v, n), atol=1e-12)  # u = v x n
    np.testing.assert_allclose(pl.normal, n, atol=1e-12)
    np.testing.assert_allclose(pl.point, [0.1, 0, 0.2])
    named = {"xy": ([1, 0, 0], [0, 1, 0]), "xz": ([1, 0, 0], [0, 0, 1]), "yz": ([0, 1, 0], [0, 0, 1])}
    for name, (u, vv) in named.items():
        p = parse_plane(name, up)
        np.testing.assert_array_equal(p.u, u)
        np.testing.assert_array_equal(p.v, vv)
    horizontal = parse_plane("0,0,1:0,0,0.3", up)  # up along n: u is +x, v = n x u = +y
    np.testing.assert_allclose(horizontal.u, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(horizontal.v, [0, 1, 0], atol=1e-12)
    for bad in ("xw", "1,0:0,0,0", "0,0,0:0,0,0", "xy:1,2"):
        with pytest.raises(InputError):
            parse_plane(bad, up)


def test_map_over_an_oblique_plane_matches_single_point_evaluations(arm4):
    n = (1.0, 0.2, 0.0)
    u, v = np.array([0.0, 0.1, 0.2]), np.array([-0.1, 0.1])
    mp = impulse_map(arm4, u, v, POLICY, direction=n, workpiece_mass=SOFT, plane="1,1,0.5:0.25,0.2,0.1")
    assert mp.impulse.shape == (2, 3) and mp.reachable.all()
    pl = parse_plane("1,1,0.5:0.25,0.2,0.1", [0, 0, 1])
    for i in range(2):
        for j in range(3):
            point = pl.point + u[j] * pl.u + v[i] * pl.v
            np.testing.assert_allclose(arm4.contact_position(mp.postures[i, j]), point, atol=1e-9)
            assert mp.impulse[i, j] == pytest.approx(single_point(arm4, point, n), rel=1e-9)


def test_a_3d_grid_matches_single_points_and_its_slices_are_maps(arm4, tmp_path):
    x, y, z = np.array([0.3, 0.45]), np.array([-0.1, 0.1]), np.array([0.0, 0.15])
    vol = impulse_volume(arm4, x, y, z, POLICY, workpiece_mass=SOFT)
    assert vol.impulse.shape == (2, 2, 2) and vol.reachable.all()
    for k, i, j in np.ndindex(vol.impulse.shape):
        assert vol.impulse[k, i, j] == pytest.approx(single_point(arm4, [x[j], y[i], z[k]], (1, 0, 0)), rel=1e-9)
    sl = vol.slice(1)
    np.testing.assert_allclose(sl.points[0, 1], [x[1], y[0], z[1]])
    np.testing.assert_array_equal(sl.impulse, vol.impulse[1])
    vol.to_csv(tmp_path / "v.csv")
    rows = (tmp_path / "v.csv").read_text().splitlines()
    assert rows[1].startswith("x_m,y_m,z_m,reachable,impulse_Ns") and len(rows) == 2 + 8


def test_a_spatial_map_asks_for_a_plane_and_a_planar_one_refuses_it(arm4, human_arm):
    with pytest.raises(InputError, match="plane"):
        impulse_map(arm4, [0.3], [0.1], POLICY)
    with pytest.raises(InputError, match="planar"):
        impulse_map(human_arm, [0.4], [0.1], plane="xy")
    with pytest.raises(InputError, match="spatial"):
        impulse_volume(human_arm, [0.4], [0.1], [0.0])


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "impulsekit.cli", *map(str, args)], capture_output=True, text=True)


def test_cli_map_over_a_plane_and_a_3d_grid(arm4, tmp_path):
    r = run_cli("map", arm4.path, "--plane", "xz:0,0,0.05", "--policy", POLICY, "--region", "0.3,0.4,-0.05,0.05", "--step", "0.05",
                "--mass", SOFT, "--json")
    assert r.returncode == 0, r.stderr
    import json

    d = json.loads(r.stdout)
    assert d["plane"]["u"] == [1.0, 0.0, 0.0] and d["plane"]["v"] == [0.0, 0.0, 1.0]
    point = d["max"]["point_m"]
    assert point[1] == pytest.approx(0.0) and d["max"]["impulse_Ns"] == pytest.approx(single_point(arm4, point, (1, 0, 0)), rel=1e-9)
    r = run_cli("map", arm4.path, "--grid3d", "0.3,0.4,-0.05,0.05,0,0.1", "--step", "0.05", "--policy", POLICY, "--out", tmp_path / "g")
    assert r.returncode == 0, r.stderr
    assert sorted(p.suffix for p in (tmp_path / "g").iterdir() if p.name != ".impulsekit-outputs.json") == [".csv", ".png"]
    r = run_cli("map", arm4.path, "--policy", POLICY)
    assert r.returncode == 2 and "--plane" in r.stderr and "--grid3d" in r.stderr and len(r.stderr.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- strokes


def test_stroke_profile_defaults_to_height_along_minus_gravity(arm4):
    p = stroke_profile(arm4, 0.12, 0.3, 0.45, policy=POLICY, workpiece_mass=SOFT)
    assert p.height_axis == (0.0, 0.0, 1.0) and p.axis == (1.0, 0.0, 0.0)
    cut = p.cutting
    s, imp = p.position[cut], p.impulse[cut]
    for k in (0, len(s) // 2, len(s) - 1):
        assert imp[k] == pytest.approx(single_point(arm4, [s[k], 0.0, 0.12], (1, 0, 0)), rel=1e-9)


def test_stroke_profile_along_a_given_line(arm4):
    axis, hax, origin = np.array([1.0, 1.0, 0.0]) / math.sqrt(2), np.array([0.0, 0.0, 1.0]), np.array([0.1, -0.1, 0.0])
    p = stroke_profile(arm4, 0.05, 0.25, 0.35, policy=POLICY, workpiece_mass=SOFT, origin=origin, axis=[1, 1, 0], height_axis=hax)
    s = p.position[p.cutting]
    pt = origin + s[-1] * axis + 0.05 * hax
    assert p.impulse[p.cutting][-1] == pytest.approx(single_point(arm4, pt, axis), rel=1e-9)


def test_stroke_optimizer_line_defaults_on_a_spatial_arm(arm4):
    from impulsekit.optimize import Constraints, StrokeOptimizer

    cons = Constraints(limits={"arm/wrist": (0.0, 0.0)})
    res = StrokeOptimizer(arm4).solve((0.3, 0.4), 4, (0.0, 0.2), cons, workpiece_mass=SOFT, starts=2)
    assert res.success, res.message
    np.testing.assert_allclose(res.constraints["normal"], [0, 0, 1])  # up = -gravity, not y
    np.testing.assert_allclose(res.constraints["axis"], [1, 0, 0])
    np.testing.assert_allclose(res.points[:, 2], res.height, atol=1e-9)
    np.testing.assert_allclose(res.points[:, 1], 0.0, atol=1e-9)
    for k in range(4):
        np.testing.assert_allclose(arm4.contact_position(res.q[k]), res.points[k], atol=1e-7)
        assert res.impulse[k] == pytest.approx(reference_impulse(arm4, res.q[k], (1, 0, 0)), rel=1e-7)


def test_cli_stroke_states_its_line_and_takes_options(arm4, tmp_path):
    r = run_cli("stroke", arm4.path, "--x", "0.3,0.4", "--points", 3, "--height", "0.1", "--fix", "arm/wrist=0", "--starts", 2,
                "--height-axis", "0,0,2", "--axis", "1,1,0", "--mass", SOFT, "--out", tmp_path / "s")
    assert r.returncode == 0, r.stderr
    assert "stroke line: origin [0, 0, 0] m + s [0.7071, 0.7071, 0] + height [0, 0, 1]" in r.stdout
    assert (tmp_path / "s" / "arm4_stroke.png").is_file()  # a spatial arm gets its figure


def run_json(capsys, *args) -> dict:
    """One command in this process, its --json object (exit status 0 asserted)."""
    import json

    from impulsekit.cli import main

    assert main([*map(str, args), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_every_stroke_command_places_one_line_the_same_way(arm4, capsys):
    """trajectory cut at y = 0.2, z = 0 while stroke and profile cut at z = 0.2 (height along -gravity):
    the same --x, --height and no axes must give one line, printed and in JSON, and contacts on it."""
    common = ("--x", "0.3,0.4", "--height", "0.1")
    traj = run_json(capsys, "trajectory", arm4.path, *common, "--knots", 3, "--torque-limits", "30,30,30,30", "--velocity-limits", "5,5,5,5",
                    "--policy", POLICY)
    stroke = run_json(capsys, "stroke", arm4.path, *common, "--points", 3, "--fix", "arm/wrist=0", "--starts", 1)
    prof = run_json(capsys, "profile", arm4.path, *common, "--policy", POLICY)
    expected = {"s_m": [0.3, 0.4], "origin_m": [0, 0, 0], "axis": [1, 0, 0], "height_axis": [0, 0, 1]}  # up = -gravity = +z
    assert traj["line"] == stroke["line"] == prof["line"] == expected
    assert traj["success"] and stroke["success"]
    # the contacts themselves, from the model's forward kinematics: on x in [0.3, 0.4], y = 0, z = 0.1
    pts = [arm4.contact_position(q) for q in traj["joint_values"]]
    pts += [arm4.contact_position([p["joints"][j] for j in arm4.joints]) for p in stroke["points"]]
    for pt in pts:
        assert 0.3 - 1e-7 <= pt[0] <= 0.4 + 1e-7
        np.testing.assert_allclose(pt[1:], [0.0, 0.1], atol=1e-6)
    # the text output of each states that line in the same words
    texts = []
    from impulsekit.cli import main

    for cmd, extra in (("trajectory", ("--knots", 3, "--torque-limits", "30,30,30,30", "--velocity-limits", "5,5,5,5", "--policy", POLICY)),
                       ("stroke", ("--points", 3, "--fix", "arm/wrist=0", "--starts", 1)), ("profile", ("--policy", POLICY))):
        assert main([cmd, str(arm4.path), *common, *map(str, extra)]) == 0
        texts.append([ln.strip() for ln in capsys.readouterr().out.splitlines() if ln.strip().startswith("stroke line:")])
    assert texts[0] == texts[1] == texts[2] == ["stroke line: origin [0, 0, 0] m + s [1, 0, 0] + height [0, 0, 1], s from 0.3 to 0.4 m"]


def test_trajectory_library_defaults_put_the_height_along_minus_gravity(arm4):
    """TrajectoryOptimizer without axes measured the height along base y (z = 0 on a spatial arm)."""
    from impulsekit.optimize.trajectory import TrajectoryOptimizer

    res = TrajectoryOptimizer(arm4).solve(x=(0.3, 0.4), height=0.1, knots=3, effort=[30.0] * 4, velocity=[5.0] * 4, policy=POLICY, compare=False)
    assert res.success, res.message
    for q in res.joints:
        np.testing.assert_allclose(arm4.contact_position(q)[1:], [0.0, 0.1], atol=1e-6)


def test_stroke_trajectory_and_profile_csvs_share_their_column_names(arm4, tmp_path):
    """stroke wrote q_arm/joint1 and impulse_Ns, trajectory q:arm/joint1 and impulse_N_s, and x_m meant the
    contact's x in one file and the position along the line in another."""
    import csv

    from impulsekit.optimize import Constraints, StrokeOptimizer
    from impulsekit.optimize.trajectory import TrajectoryOptimizer

    traj = TrajectoryOptimizer(arm4).solve(x=(0.3, 0.4), height=0.1, knots=3, effort=[30.0] * 4, velocity=[5.0] * 4, policy=POLICY, compare=False)
    stroke = StrokeOptimizer(arm4).solve((0.3, 0.4), 3, (0.1, 0.1), Constraints(limits={"arm/wrist": (0.0, 0.0)}), workpiece_mass=SOFT, starts=1)
    traj.write_csv(tmp_path / "t.csv")
    stroke.to_csv(tmp_path / "s.csv")
    stroke_profile(arm4, 0.1, 0.3, 0.4, policy=POLICY).to_csv(tmp_path / "p.csv")
    head = {}
    for k in "tsp":
        with (tmp_path / f"{k}.csv").open(newline="") as fh:
            head[k] = next(r for r in csv.reader(fh) if not r[0].startswith("#"))
    q = [f"q_{j}" for j in arm4.joints]
    assert set(q) <= set(head["t"]) and set(q) <= set(head["s"])
    for k in "tsp":
        assert {"s_m", "impulse_Ns"} <= set(head[k]) and not any(":" in c for c in head[k]), head[k]
    assert {"x_m", "y_m", "z_m"} <= set(head["s"]) and "x_m" not in head["t"] + head["p"]  # x_m: the contact's x only
    with (tmp_path / "t.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    np.testing.assert_allclose([float(r["s_m"]) for r in rows], traj.x)
    np.testing.assert_allclose([float(r["impulse_Ns"]) for r in rows], traj.impulse)


def test_no_default_policy_names_impulse_optimal(arm4):
    """map/trajectory on a redundant spatial arm refused with 'give --policy (e.g. fix:JOINT=VALUE,...)', not naming
    impulse_optimal, the one policy that works on any arm."""
    from impulsekit.posture.policies import default_policy

    with pytest.raises(InputError, match="give --policy: impulse_optimal") as err:
        default_policy(arm4)
    assert "fix:JOINT=VALUE" in str(err.value)


def test_a_four_number_box_on_a_spatial_arm_is_refused_not_read_as_z_free(arm4, capsys):
    """optimize xarm7 --box 0.3,0.5,-0.2,0.2 was accepted with z left free, without a word."""
    import math

    from impulsekit.cli import main
    from impulsekit.cli.constraints import parse_box

    assert main(["optimize", str(arm4.path), "--box", "0.3,0.5,-0.2,0.2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["impulsekit optimize: --box: expected 6 numbers XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX for the spatial model arm4, got 4 "
                   "(z unbounded is ZMIN,ZMAX = -inf,inf)"]
    box = parse_box("0.3,0.5,-0.2,0.2,-inf,inf", arm4)  # asked for: z free
    assert box.lower == (0.3, -0.2, -math.inf) and box.upper == (0.5, 0.2, math.inf)
    with pytest.raises(InputError, match="--box: expected comma-separated numbers"):
        parse_box("0.3,0.5,-0.2,0.2,nan,1", arm4)


def test_the_default_stroke_is_continuous_and_says_where_its_bound_binds(arm4, capsys):
    """stroke's default --max-step was unbounded: on an xArm7 the posture jumped 4.15 rad between neighbouring points.
    Here, unbounded, arm4's wrist jumps from one limit to the other (2.4 rad) between two points; by default every
    revolute joint turns at most max(pi/4, 10 rad/m x spacing) between neighbours, and the output says where that binds."""
    from impulsekit.cli import main
    from impulsekit.optimize import StrokeOptimizer
    from impulsekit.optimize.stroke import AUTO_STEP

    free = StrokeOptimizer(arm4).solve((0.2, 0.5), 5, (0.2, 0.2), max_step=None, workpiece_mass=SOFT, starts=2)
    assert free.success and np.abs(free.posture_change).max() > 2.0  # the jump the default must not make
    bound = max(AUTO_STEP[0], AUTO_STEP[1] * 0.075)  # spacing 0.3 m / 4
    assert main(["stroke", str(arm4.path), "--x", "0.2,0.5", "--height", "0.2", "--points", "5", "--starts", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    largest = next(ln for ln in out if "largest posture change" in ln).split(":", 1)[1].split()
    assert max(float(v) for v in largest[1::2]) <= round(bound, 4)  # printed to 4 digits
    assert next(ln for ln in out if "posture change bounded by" in ln).strip() == \
        "posture change bounded by " + "  ".join(f"{j} {bound:.4g}" for j in arm4.joints) + " (--max-step auto, the default)"
    binding = [ln.strip() for ln in out if "at its bound:" in ln]
    assert binding and all(b.startswith("at its bound: posture change of arm/") for b in binding)


def test_the_stroke_options_are_one_set_with_one_help(arm4):
    """Every stroke-taking command has --x, --origin, --axis, --height-axis with the same defaults and the same words."""
    from impulsekit.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command").choices
    opts = {}
    for cmd in ("profile", "stroke", "trajectory"):
        acts = {a.option_strings[0]: a for a in sub[cmd]._actions if a.option_strings}
        opts[cmd] = {o: (acts[o].default, acts[o].help.split(" (default")[0]) for o in ("--x", "--origin", "--axis", "--height-axis")}
    assert opts["profile"] == opts["stroke"] == opts["trajectory"]


# ----------------------------------------------------------------------------- figures


@pytest.fixture
def figures(monkeypatch):
    """Every Figure the plotting modules save, in order (still written to disk)."""
    from impulsekit.plotting import figures as fmod
    from impulsekit.plotting import spatial

    saved = []
    orig = fmod.save_figure

    def keep(fig, path):
        saved.append(fig)
        return orig(fig, path)

    monkeypatch.setattr(fmod, "save_figure", keep)
    monkeypatch.setattr(spatial, "save_figure", keep)
    return saved


def test_optimize_figure_draws_the_spatial_arm_at_the_optimum(arm4, tmp_path, figures):
    from impulsekit.optimize import Box, Constraints, PostureOptimizer
    from impulsekit.plotting import spatial

    cons = Constraints(region=Box((0.3, -0.1, 0.0), (0.5, 0.1, 0.2)), limits={"arm/wrist": (0.0, 0.0)})
    res = PostureOptimizer(arm4).solve(cons, starts=4, workpiece_mass=SOFT)
    assert res.success
    spatial.plot_optimum_3d(arm4, res, tmp_path / "o.png", region=cons.region)
    ax = figures[-1].axes[0]
    arm = ax.get_lines()[0]
    x, y, z = arm.get_data_3d()
    np.testing.assert_allclose([x[-1], y[-1], z[-1]], res.contact_point, atol=1e-9)  # the arm ends at the contact point
    region_lines = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert len(region_lines) == 12  # the box's edges
    lims = np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()])
    np.testing.assert_allclose(np.ptp(lims, axis=1), np.ptp(lims[0]))  # equal axes


def test_3d_geometry_figure_has_surfaces_and_equal_axes(arm4, tmp_path, figures):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from impulsekit.plotting import figures as plots

    q = PostureSolver(arm4, POLICY).posture([0.4, 0.0, 0.1])
    g = impulse_geometry(arm4, q, SOFT, samples=200)
    plots.plot_geometry(arm4, [("p", g)], tmp_path / "g.png", "t", saw_direction=(1, 0, 0))
    ax = figures[-1].axes[0]
    assert sum(isinstance(c, Poly3DCollection) for c in ax.collections) >= 2  # the chip's and eq. (17)'s surfaces
    lims = np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()])
    assert np.allclose(lims, lims[0])
    # the surfaces are the radii of the geometry: the chip's radius along x is the value the API reports
    assert g.radii(np.array([[1.0, 0, 0]]))["normalized_workpiece"][0] == pytest.approx(reference_impulse(arm4, q, (1, 0, 0)) / 0.6, rel=1e-9)
    legend = " ".join(t.get_text() for t in figures[-1].legends[0].get_texts())
    assert "eq. (15)" in legend and "eq. (17)" in legend and "eq. (18)" in legend


def test_fig7_keeps_every_curve_inside_its_axes(human_arm, tmp_path, figures):
    from impulsekit.plotting import figures as plots

    solver = PostureSolver(human_arm, "straight_wrist")
    geoms = [(f"y = {y}", impulse_geometry(human_arm, solver.posture([0.5, y]), "soft")) for y in (-0.32, -0.1)]
    assert max(float(np.max(g.normalized)) for _, g in geoms) > 4  # the eq. (17) curve is far larger than the chip's
    plots.plot_geometry(human_arm, geoms, tmp_path / "f7.png", "t", missing=[("third", "its point is unreachable")])
    fig = figures[-1]
    for ax in fig.axes[:2]:
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        for ln in ax.get_lines():
            xd, yd = (np.asarray(a, float) for a in ln.get_data())
            if xd.size > 2:
                assert x0 <= xd.min() and xd.max() <= x1 and y0 <= yd.min() and yd.max() <= y1, ln.get_label()
    legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "eq. (17)" in legend and "drawn x" in legend  # scaled, and said so
    assert any("not drawn" in t.get_text() and "unreachable" in t.get_text() for ax in fig.axes for t in ax.texts)


def test_fig7_panel_titles_carry_one_letter_and_fit_their_panel(human_arm, tmp_path, figures):
    """The paper's own labels, "(a) optimal region (x, y) = ...", are long and lettered: one letter
    per title, and no title line wider than its panel (they overlapped before)."""
    from impulsekit.plotting import figures as plots

    solver = PostureSolver(human_arm, "straight_wrist")
    geoms = [(f"({k}) {what} region (x, y) = (0.5, {y})", impulse_geometry(human_arm, solver.posture([0.5, y]), "soft"))
             for k, what, y in (("a", "optimal", -0.32), ("b", "non-optimal", -0.1))]
    plots.plot_geometry(human_arm, geoms, tmp_path / "f7.png", "t")
    fig = figures[-1]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # the figure was saved without a canvas of its own
    canvas.draw()
    renderer = canvas.get_renderer()
    for ax, letter in zip(fig.axes[:2], "ab"):
        title = ax.title.get_text()
        assert title.startswith(f"({letter}) ") and title.count(f"({letter})") == 1, title
        box, panel = ax.title.get_window_extent(renderer), ax.get_window_extent(renderer)
        assert box.width <= panel.width * 1.15, title
    t0, t1 = (ax.title.get_window_extent(renderer) for ax in fig.axes[:2])
    assert t0.x1 < t1.x0  # the two titles do not overlap


def test_map_halves_share_one_colour_scale_and_the_stroke_is_a_line(human_arm, tmp_path, figures):
    from impulsekit.plotting import figures as plots

    mp = impulse_map(human_arm, np.linspace(0.35, 0.65, 7), np.linspace(-0.4, 0.4, 9), "straight_wrist")
    plots.plot_map(mp, tmp_path / "u.png", region="upper")
    plots.plot_map(mp, tmp_path / "l.png", region="lower", stroke="best")
    norms = [fig.axes[0].collections[0].norm for fig in figures[-2:]]
    assert (norms[0].vmin, norms[0].vmax) == (norms[1].vmin, norms[1].vmax)
    ax = figures[-1].axes[0]
    y, _ = mp.best_stroke()
    line = [ln for ln in ax.get_lines() if "best stroke" in ln.get_label()][0]
    assert line.get_xdata()[0] <= 0.35 and line.get_xdata()[-1] >= 0.65 and set(line.get_ydata()) == {y}
    cax = ax.child_axes[0]
    assert cax.get_position().height == pytest.approx(ax.get_position().height)  # colour bar the height of the map


def test_optimisation_figure_colour_bar_is_the_height_of_the_map(human_arm, tmp_path, figures):
    from impulsekit.optimize import Box, Constraints, PostureOptimizer
    from impulsekit.plotting import optimize as plots_optimize

    cons = Constraints(region=Box((0.35, -0.4), (0.65, 0.4)))
    task = {"direction": (1.0, 0.0), "speed": 0.6, "workpiece_mass": "soft", "restitution": 0.0}
    opt = PostureOptimizer(human_arm)
    res = opt.solve(cons, starts=4, **task)
    grid = plots_optimize.optimum_map(opt, res, cons, task, step=0.1)
    import impulsekit.plotting.optimize as po

    saved = []
    orig = po.save_figure
    po.save_figure = lambda fig, path: (saved.append(fig), orig(fig, path))[1]
    try:
        plots_optimize.plot_optimum(human_arm, res, grid, tmp_path / "o.png", region=cons.region)
    finally:
        po.save_figure = orig
    fig = saved[0]
    ax = fig.axes[0]
    cax = ax.child_axes[0] if ax.child_axes else fig.axes[1]
    assert cax.get_position().height == pytest.approx(ax.get_position().height, rel=1e-3)
    width = fig.get_figwidth() * fig.dpi
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    title = ax.title.get_window_extent(renderer)
    assert title.x0 >= 0 and title.x1 <= width  # the title fits the figure


def test_profiles_mean_over_one_reachable_span_and_say_so(human_arm, tmp_path, figures):
    from impulsekit.plotting import figures as plots

    solver = PostureSolver(human_arm, "horizontal_tool")
    a = stroke_profile(human_arm, -0.18, 0.35, 0.65, solver=solver)
    b = stroke_profile(human_arm, -0.1, 0.35, 0.65, solver=solver)
    assert a.fully_reachable() and not b.fully_reachable()
    plots.plot_profiles([("a", a, "-"), ("b", b, "--")], tmp_path / "p.png", "t")
    texts = [t.get_text() for t in figures[-1].axes[0].get_legend().get_texts()]
    both = b.reachable[b.cutting]
    assert f"mean {np.mean(a.impulse[a.cutting][both]):.4g} N s" in texts[0]  # a's mean over b's reachable span
    assert "out of reach" in texts[1] and "out of reach" not in texts[0]
    assert any("every stroke reaches" in t for t in texts)


def test_intervals_keep_gaps():
    x = np.round(np.arange(0.35, 0.655, 0.01), 2)
    mask = (x >= 0.4) & (x != 0.5)
    assert intervals(x, mask) == [[0.4, 0.49], [0.51, 0.65]]
    assert intervals(x, np.zeros_like(mask)) == []
