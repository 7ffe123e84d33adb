"""`impulsekit paper`: the findings asserted from the numbers it writes, recomputed from its CSV files."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


# The paper's grid is 0.01 m (`impulsekit paper` keeps it); a 0.02 m grid gives the same verdict for
# every finding under every policy (best stroke y = -0.32 against -0.31 m) in about a third of the time.
STEP = "0.02"


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("paper")
    # with --json: the one run of the paper in the suite also gives the JSON document its schema test checks
    proc = subprocess.run([sys.executable, "-m", "impulsekit.cli", "paper", "--out", str(out), "--step", STEP, "--json"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    (out / "stdout.json").write_text(proc.stdout)
    return out


def test_json_output_follows_its_schema(paper_out):
    """`paper --json` as tests/cli/test_json_schemas.py checks every other command (it runs here, on this module's run)."""
    import jsonschema

    from tests.support.schemas import check_conventions, command_schema, schema_registry

    doc = json.loads((paper_out / "stdout.json").read_text())
    registry = schema_registry()
    jsonschema.Draft202012Validator(command_schema("paper"), registry=registry).validate(doc)
    check_conventions(doc, registry)
    summary = json.loads((paper_out / "summary.json").read_text())
    assert doc["summary"] == str(paper_out / "summary.json") and doc["findings"] == json.loads(json.dumps(summary["findings"]))


def read_map(path: Path) -> dict[tuple[float, float], float]:
    rows = [r for r in csv.reader(l for l in path.read_text().splitlines() if not l.startswith("#"))]
    head, body = rows[0], rows[1:]
    ix, iy, ir, ii = (head.index(k) for k in ("x_m", "y_m", "reachable", "impulse_Ns"))
    return {(float(r[ix]), float(r[iy])): (float(r[ii]) if r[ir] == "1" else np.nan) for r in body}


def test_summary_has_the_contract_keys(paper_out):
    s = json.loads((paper_out / "summary.json").read_text())
    for key in ("posture_policy", "lower_over_upper", "hard_over_soft", "best_stroke_y", "findings"):
        assert key in s
    assert s["posture_policy"] == "straight_wrist"
    assert s["setup"]["human_arm"]["step"] == float(STEP)
    assert {f["id"] for f in s["findings"]} >= {"a", "b", "c", "d", "testbed", "dual"}
    assert all(f["posture_policy"] and f["where"] for f in s["findings"])
    assert "horizontal_tool" in s["other_policies"]


def test_findings_a_b_c_hold_and_agree_with_the_csv(paper_out):
    s = json.loads((paper_out / "summary.json").read_text())
    soft = read_map(paper_out / "human_arm_straight_wrist_soft_map.csv")
    hard = read_map(paper_out / "human_arm_straight_wrist_hard_map.csv")
    up = [v for (x, y), v in soft.items() if y > 0 and not np.isnan(v)]
    lo = [v for (x, y), v in soft.items() if y < 0 and not np.isnan(v)]
    assert s["lower_over_upper"] == pytest.approx(np.mean(lo) / np.mean(up), rel=1e-9)
    assert s["lower_over_upper"] > 1  # finding (a)
    ratios = [hard[k] / v for k, v in soft.items() if k[1] < 0 and not np.isnan(v)]
    assert s["hard_over_soft"] == pytest.approx(np.mean(ratios), rel=1e-9)
    assert s["hard_over_soft"] > 1  # finding (b)
    # (c): the best stroke over x in 0.35..0.65 recomputed from the CSV rows
    ys = sorted({y for _, y in soft})
    rows = {y: [soft[(x, y2)] for (x, y2) in soft if y2 == y] for y in ys}
    full = {y: np.mean(v) for y, v in rows.items() if not np.any(np.isnan(v))}
    best = max(full, key=full.get)
    assert s["best_stroke_y"] == pytest.approx(best, abs=1e-9)
    assert abs(s["best_stroke_y"] + 0.3) <= 0.05
    by_id = {f["id"]: f for f in s["findings"]}
    assert by_id["a"]["holds"] and by_id["b"]["holds"] and by_id["c"]["holds"]


def test_testbed_optimal_height_beats_non_optimal(paper_out):
    s = json.loads((paper_out / "summary.json").read_text())
    t = s["testbed"]
    for mat in ("soft", "hard"):
        def cutting(label, mat=mat):
            a = np.genfromtxt(paper_out / f"testbed_straight_wrist_{mat}_{label}_profile.csv", delimiter=",", skip_header=2)
            return a[~np.isnan(a[:, 1]), 2]  # rows with a position: the cutting stroke

        opt, non = cutting("optimal"), cutting("nonoptimal")
        assert len(opt) == 101
        assert t[mat]["optimal"]["mean"] == pytest.approx(np.mean(opt), rel=1e-12)
        assert np.nanmax(non) < np.nanmax(opt)
        assert t[mat]["optimal_over_nonoptimal"] > 1


def test_figures_and_report(paper_out):
    for name in ("fig5a_soft_upper", "fig5b_soft_lower", "fig6_hard_lower", "fig7_sensitivity_geometry", "stroke_profiles", "fig5_fig6_surfaces"):
        png = paper_out / f"human_arm_straight_wrist_{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    for name in ("human_arm_horizontal_tool_fig7_geometry", "human_arm_impulse_optimal_fig7_geometry", "testbed_straight_wrist_fig9a_soft_profiles",
                 "testbed_straight_wrist_fig10a_single_arm_hard_profiles", "dual_arm_straight_wrist_fig10a_hard_profiles"):
        assert (paper_out / f"{name}.png").stat().st_size > 10_000
    # Fig. 7 is drawn at the paper's points only under the policies that reach them
    assert not (paper_out / "human_arm_straight_wrist_fig7_geometry.png").exists()
    from impulsekit.studies.paper import report

    text = report(json.loads((paper_out / "summary.json").read_text()))  # what the command prints without --json
    assert "findings of the paper:" in text and "under the posture policy horizontal_tool" in text
    assert "sensitivity study: finding (d) inside the test workspace" in text
    assert text.count("HOLDS") >= 3


def _geometry_cli(policy: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "impulsekit.cli", "geometry", "human_arm", "--point", "0.3,-0.3", "--point", "0.3,-0.1",
                           "--mass", "soft", "--policy", policy, "--json"], capture_output=True, text=True, cwd=ROOT)


def test_finding_d_at_the_papers_points_against_single_point_geometry(paper_out):
    """(d) at Fig. 7's (0.3, -0.3) vs (0.3, -0.1): the summary's numbers against `impulsekit geometry`
    at each point, the radius along the saw against 1 / (n^T G I*^-1 G^T n + 1/M_c) from the
    model's inertia and Jacobian, and the verdict recomputed from them."""
    from impulsekit.model import load

    s = json.loads((paper_out / "summary.json").read_text())
    d = next(f for f in s["findings"] if f["id"] == "d")
    assert d["where"].startswith("Fig. 7's points (0.3, -0.3) vs (0.3, -0.1)")
    assert set(d["posture_policy"]) == {"horizontal_tool", "impulse_optimal"} and set(d["not_reached"]) == {"straight_wrist"}
    m = load("human_arm")
    n = np.array([1.0, 0.0])
    verdicts = []
    for pol in d["posture_policy"]:
        ev = (s["human_arm"] if pol == s["posture_policy"] else s["other_policies"][pol]["human_arm"])["paper_points"]
        proc = _geometry_cli(pol)
        assert proc.returncode == 0, proc.stderr
        cli = json.loads(proc.stdout)["postures"]
        for entry, lab, pt in zip(cli, ("optimal", "non-optimal"), ((0.3, -0.3), (0.3, -0.1))):
            mine = ev["geometry"][lab]
            np.testing.assert_allclose(m.contact_position(np.array(mine["q"])), pt, atol=1e-8)
            G, inertia = m.contact_jacobian(np.array(mine["q"])), m.inertia(np.array(mine["q"]))
            along = 1.0 / (n @ G @ np.linalg.solve(inertia, G.T) @ n + 1 / 0.35)
            assert mine["along_saw_per_speed"]["normalized_workpiece"] == pytest.approx(along, rel=1e-9)
            assert entry["along_direction_kg"]["normalized_workpiece"] == pytest.approx(along, rel=1e-6)
            assert entry["area_normalized"] == pytest.approx(mine["area_normalized"], rel=1e-6)
        larger = (cli[0]["along_direction_kg"]["normalized_workpiece"] > cli[1]["along_direction_kg"]["normalized_workpiece"]
                  and cli[0]["area_normalized"] > cli[1]["area_normalized"])
        assert ev["holds"] is larger
        verdicts.append(larger)
    assert d["holds"] is all(verdicts) and d["holds"]  # the finding holds where the paper states it


def test_straight_wrist_cannot_reach_the_papers_points(paper_out):
    """The reason given is checked against a brute-force sweep of the straight-wrist postures."""
    from impulsekit.model import load

    s = json.loads((paper_out / "summary.json").read_text())
    ev = s["human_arm"]["paper_points"]
    assert s["posture_policy"] == "straight_wrist" and ev["holds"] is None and "outside the reach" in ev["reason"]
    proc = _geometry_cli("straight_wrist")
    assert proc.returncode == 2 and "not reachable" in proc.stderr
    m = load("human_arm")
    lo, hi = m.joint_limits[1]
    elbow = np.linspace(max(lo, 0.0), hi, 2001)
    reach = np.linalg.norm(m.contact_position(np.c_[np.zeros_like(elbow), elbow, np.zeros_like(elbow)]), axis=1)
    assert ev["reach_m"][0] == pytest.approx(reach.min(), abs=1e-4)
    assert max(ev["distance_from_shoulder"].values()) < reach.min()


def test_finding_d_sensitivity_inside_the_workspace(paper_out):
    """The current (workspace) evaluation is kept beside, one per policy, recomputed through the API."""
    from impulsekit.analysis import impulse_geometry
    from impulsekit.model import load
    from impulsekit.posture import PostureSolver

    s = json.loads((paper_out / "summary.json").read_text())
    sens = {e["posture_policy"]: e for e in s["sensitivity"]["d"]}
    assert set(sens) == {"straight_wrist", "horizontal_tool", "impulse_optimal"}
    m = load("human_arm")
    y_best = s["best_stroke_y"]
    q = PostureSolver(m, "straight_wrist").solve(np.array([[0.5, y_best], [0.5, -0.1]])).q
    g = [impulse_geometry(m, qk, "soft") for qk in q]
    larger = g[0].radius_along((1, 0))["normalized_workpiece"] > g[1].radius_along((1, 0))["normalized_workpiece"] and g[0].area() > g[1].area()
    assert sens["straight_wrist"]["holds"] is larger is False  # inside the workspace, with a straight wrist, it does not


def _profile(path: Path) -> tuple[np.ndarray, np.ndarray]:
    a = np.genfromtxt(path, delimiter=",", skip_header=2)
    cut = ~np.isnan(a[:, 1])
    return a[cut, 1], a[cut, 2]


def test_fig10_dual_arm_reading_from_the_csv(paper_out):
    """Fig. 10a read as the dual arm: the verdict recomputed from the CSV over the chips both
    heights reach; chips checked against the dual arm evaluated by itself (its own assembly from
    the closed-form straight-wrist posture), and never below the single arm at that posture."""
    from impulsekit.model import load

    s = json.loads((paper_out / "summary.json").read_text())
    f = next(f for f in s["findings"] if f["id"] == "dual")
    xo, io = _profile(paper_out / "dual_arm_straight_wrist_hard_optimal_profile.csv")
    xn, inn = _profile(paper_out / "dual_arm_straight_wrist_hard_nonoptimal_profile.csv")
    np.testing.assert_allclose(xo, xn)
    both = ~np.isnan(io) & ~np.isnan(inn)
    ratio = np.mean(io[both]) / np.mean(inn[both])
    c = s["human_arm"]["dual_arm"]["dual"]["comparison"]
    assert c["common_chips"] == both.sum() and c["optimal_over_nonoptimal"] == pytest.approx(ratio, rel=1e-12)
    assert f["holds"] is bool(ratio > 1) and f["posture_policy"] == "straight_wrist"
    dual, single = load("dual_arm"), load("human_arm")
    l1, l2 = 0.33, 0.26 + 0.5  # straight wrist: a two-link arm, elbow >= 0
    for y, x, v in [(-0.3, xo[k], io[k]) for k in (5, 150, 300)] + [(-0.1, xn[k], inn[k]) for k in (150, 300)]:
        c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        q2 = np.arccos(c2)
        q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        q = np.array([q1, q2, 0.0])
        assert dual.impulse(q, (1, 0), 0.6, "hard") == pytest.approx(v, rel=1e-9)
        assert v > single.impulse(q, (1, 0), 0.6, "hard")  # the second arm only adds inertia


def test_summary_lists_every_figure_of_the_paper(paper_out):
    s = json.loads((paper_out / "summary.json").read_text())
    figs = {f["figure"]: f for f in s["figures"]}
    assert list(figs) == ["5a", "5b", "6", "7a/b", "9a", "10a"]
    for f in figs.values():
        assert f["files"] and all((paper_out / name).is_file() for name in f["files"])
        assert f["posture_policy"] and f["differs_from_paper"]
    assert figs["5a"]["posture_policy"] == "straight_wrist" and "human_arm_straight_wrist_fig5a_soft_upper.png" in figs["5a"]["files"]
    assert figs["7a/b"]["posture_policy"] == ["horizontal_tool", "impulse_optimal"]
    assert figs["7a/b"]["files"] == ["human_arm_horizontal_tool_fig7_geometry.png", "human_arm_impulse_optimal_fig7_geometry.png"]
    readings = figs["10a"]["readings"]
    assert "dual arm" in figs["10a"]["ambiguity"] and [r["reading"].split(":")[0] for r in readings] == ["single arm", "dual arm"]
    for r in readings:
        assert r["differs_from_paper"] and all((paper_out / name).is_file() for name in r["files"])
    assert "testbed_straight_wrist_fig10a_single_arm_hard_profiles.png" in readings[0]["files"]
    assert "dual_arm_straight_wrist_fig10a_hard_profiles.png" in readings[1]["files"]


def test_the_command_keeps_the_papers_grid():
    from impulsekit.cli import build_parser
    from impulsekit.studies.paper import HUMAN

    assert build_parser().parse_args(["paper"]).step is None
    assert HUMAN["step"] == 0.01


def test_the_halves_apart_give_what_one_process_gives(tmp_path):
    """The maps, the best height's work and the fixed points with solvers of their own (as in two
    processes), joined, give :func:`analyse_human`'s result key for key, and the same CSV and PNG bytes."""
    from impulsekit.model import load
    from impulsekit.studies import paper_maps as ph
    from impulsekit.studies.paper import HUMAN, analyse_human

    human, dual = load("human_arm"), load("dual_arm")
    cfg = HUMAN | {"step": 0.05}
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    ref = analyse_human(human, "straight_wrist", one, True, lambda m: None, cfg, dual=dual)
    # as run_paper splits them: the maps, then (a process's later job) the best height, the fixed points beside
    fixed = ph.fixed_part(human, ph.solver_for(human, "straight_wrist"), cfg, two, True, lambda m: None, dual=dual)
    half = ph.maps_half(human, ph.solver_for(human, "straight_wrist"), cfg, two, lambda m: None)
    ph.map_figures(cfg, half, two)
    part = ph.join_map_halves(half, ph.best_height_half(human, ph.solver_for(human, "straight_wrist"), cfg, half["findings"]["best_stroke_y"]))
    ph.workspace_figure(human, part, two)
    got = ph.assemble(part, fixed, cfg, two, True, True)
    assert json.dumps(got) == json.dumps(ref)
    assert {"paper_points", "workspace_geometry", "stroke_mean_impulse", "dual_arm"} <= set(got)
    names = sorted(p.name for p in one.iterdir())
    assert names == sorted(p.name for p in two.iterdir()) and "human_arm_straight_wrist_stroke_profiles.png" in names
    for name in names:
        assert (one / name).read_bytes() == (two / name).read_bytes(), name


def _twice(x: float) -> float:
    return 2 * x


def _fail(x: float) -> float:
    raise ValueError(f"no {x}")


def test_a_job_hands_its_follow_up_to_the_same_child_and_errors_reach_the_caller():
    from impulsekit.studies import second_process

    job = second_process.Job(_twice, 1.5)
    job.then(_twice, lambda r: (r + 1,))
    assert job.result() == 3.0 and job.next_result() == 8.0
    bad = second_process.Job(_fail, 1.0)
    bad.then(_twice, lambda r: (r,))
    with pytest.raises(ValueError, match="no 1.0"):
        bad.result()
    with pytest.raises(ValueError, match="no 1.0"):  # the follow-up never ran: the first job's error
        bad.next_result()
