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
    proc = subprocess.run([sys.executable, "-m", "impulsekit.cli", "paper", "--out", str(out), "--step", STEP],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    (out / "stdout.txt").write_text(proc.stdout)
    return out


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
    assert {f["id"] for f in s["findings"]} >= {"a", "b", "c", "d", "testbed"}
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
    for name in ("fig5a_soft_upper", "fig5b_soft_lower", "fig6_hard_lower", "fig7_geometry", "stroke_profiles", "fig5_fig6_surfaces"):
        png = paper_out / f"human_arm_straight_wrist_{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert (paper_out / "testbed_straight_wrist_fig9a_soft_profiles.png").is_file()
    text = (paper_out / "stdout.txt").read_text()
    assert "findings of the paper:" in text and "under the posture policy horizontal_tool" in text
    assert text.count("HOLDS") >= 3


def test_the_command_keeps_the_papers_grid():
    from impulsekit.cli import build_parser
    from impulsekit.studies.paper import HUMAN

    assert build_parser().parse_args(["paper"]).step is None
    assert HUMAN["step"] == 0.01
