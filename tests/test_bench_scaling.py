"""The scaling benchmark's fits, targets and table on synthetic rows (no derive, no compiler)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"
sys.path.insert(0, str(BENCH))
import scaling_report as report  # noqa: E402

sys.path.remove(str(BENCH))

JOINTS = (3, 6, 7, 9, 12, 15, 20)


def synthetic(n: int, p_derive: float = 3.0, ours_over_direct: float = 0.9, pin_over_ours: float = 5.0, noise: float = 1.0) -> dict:
    """A row whose quantities follow c n^p exactly (times ``noise``)."""
    direct_ns = 10.0 * n**2
    return {
        "n": n,
        "derive": {"status": "ok", "derive_s": 0.05 * n**p_derive * noise, "wall_s": 1.0 + 0.05 * n**p_derive, "rss_mb": 100.0 * n,
                   "model_mb": 0.1 * n**2.0, "c_lines": 500.0 * n**2.5},  # fmt: skip
        "direct": {"status": "ok", "ours_instr": 80.0 * n * ours_over_direct * n, "direct_instr": 80.0 * n**2},
        "make": {"status": "ok", "make_s": 0.02 * n**4.0},
        "ctime": {"status": "ok", "best_ns": {"ours": direct_ns * ours_over_direct, "direct": direct_ns, "pin": direct_ns * ours_over_direct * pin_over_ours}},
    }


def test_fit_recovers_exponents_of_power_laws():
    rng = np.random.default_rng(3)
    for p in (1.0, 2.5, 3.7):
        ns = np.array(JOINTS, float)
        assert report.fit_exponent(ns, 4.2 * ns**p) == pytest.approx(p, abs=1e-12)
        noisy = 4.2 * ns**p * np.exp(rng.normal(scale=0.02, size=ns.size))
        assert report.fit_exponent(ns, noisy) == pytest.approx(p, abs=0.1)


def test_exponents_over_the_issue_ranges_and_the_doubling_measure():
    rows = [synthetic(n, p_derive=3.5) for n in JOINTS]
    assert report.exponent(rows, "derive_s", 6, 12) == pytest.approx(3.5)
    assert report.exponent(rows, "derive_s", 6, 20) == pytest.approx(3.5)
    assert report.exponent(rows, "make_s", 6, 12) == pytest.approx(4.0)
    assert report.exponent(rows, "c_lines", 6, 20) == pytest.approx(2.5)
    assert report.doubling_exponent(rows) == pytest.approx(3.5)
    # a range whose end was not measured (timed out) has no exponent rather than a shorter fit
    rows[-1]["derive"] = {"status": "timeout", "limit_s": 600.0}
    assert report.exponent(rows, "derive_s", 6, 20) is None
    assert report.exponent(rows, "derive_s", 6, 12) == pytest.approx(3.5)


def test_doubling_exponent_uses_only_the_two_ends():
    rows = [synthetic(n) for n in JOINTS]
    by_n = {r["n"]: r for r in rows}
    by_n[6]["derive"]["derive_s"] = 2.0
    by_n[12]["derive"]["derive_s"] = 2.0 * 2**2.4
    by_n[9]["derive"]["derive_s"] = 1000.0  # a middle point moves the fit, not this measure
    assert report.doubling_exponent(rows) == pytest.approx(2.4)
    assert report.exponent(rows, "derive_s", 6, 12) != pytest.approx(2.4, abs=0.1)


def verdict(rows, text: str) -> report.Verdict:
    (v,) = [v for v in report.verdicts(rows) if text in v.target]
    return v


def test_verdicts_pass_and_fail_against_the_issue_targets():
    good = [synthetic(n, p_derive=2.0, ours_over_direct=0.9, pin_over_ours=5.0) for n in JOINTS]
    for r in good:
        r["make"]["make_s"] = 5.0 if r["n"] <= 7 else 50.0
    assert all(v.ok for v in report.verdicts(good) if v.ok is not None)
    assert verdict(good, "log(t12/t6)").ok is True
    assert verdict(good, "at 30 joints").ok is None  # 30 not in the run: not measured, not passed
    bad = [synthetic(n, p_derive=3.0, ours_over_direct=1.2, pin_over_ours=1.2) for n in JOINTS]
    assert verdict(bad, "log(t12/t6)").ok is False
    assert verdict(bad, "C time ours / direct").ok is False
    assert verdict(bad, "instructions ours / direct").ok is False
    assert verdict(bad, ">= 4 at 6-7").ok is False
    assert verdict(bad, ">= 1.5 at 12-20").ok is False

def test_speed_up_verdict_fails_below_the_bound_at_one_size():
    rows = [synthetic(n, pin_over_ours=2.0) for n in JOINTS]
    assert verdict(rows, ">= 1.5 at 12-20").ok is True
    rows[JOINTS.index(15)]["ctime"]["best_ns"]["pin"] = 1.4 * rows[JOINTS.index(15)]["ctime"]["best_ns"]["ours"]
    v = verdict(rows, ">= 1.5 at 12-20")
    assert v.ok is False and "n = 15" in v.measured and "1.40" in v.measured


def test_a_timed_out_stage_is_shown_as_past_its_limit_and_fails_its_target():
    rows = [synthetic(n) for n in (3, 6, 7, 12, 30)]
    rows[-1]["derive"] = {"status": "timeout", "limit_s": 300.0, "rss_mb": 1000.0}
    rows[-1]["make"] = {"status": "skipped", "reason": "no model"}
    rows[3]["make"] = {"status": "timeout", "limit_s": 600.0}
    table = "\n".join(report.main_table(rows))
    line30 = [ln for ln in table.splitlines() if ln.startswith("| 30 |")][0]
    assert "> 300 s" in line30 and "| - |" in line30
    assert "> 600 s" in [ln for ln in table.splitlines() if ln.startswith("| 12 |")][0]
    assert verdict(rows, "derive <= 60 s at 30").ok is False
    assert verdict(rows, "<= 60 s at 12").ok is False


def test_table_cells_round_like_the_issue():
    assert report.number(10_800) == "10.8k"
    assert report.number(1_480_000) == "1.48M"
    assert report.number(2_035) == "2,035"
    assert report.number(3.14159) == "3.14"
    assert report.number(8.0) == "8.00" and report.number(16.62) == "16.6" and report.number(101.4) == "101"
    row = synthetic(6)
    lines = report.main_table([synthetic(12), row])
    assert [ln.split("|")[1].strip() for ln in lines[2:]] == ["6", "12"]  # sorted by joints
    assert report.cell(row, "ours_ns") == report.number(0.9 * 360)


def test_problems_lists_errors_and_disagreements_not_timeouts():
    rows = [synthetic(3), synthetic(6)]
    rows[0]["ctime"]["errors"] = ["pin C and the direct build disagree (max relative difference 1e-3 > 1e-09)"]
    rows[1]["direct"] = {"status": "error", "message": "exit status 1: boom"}
    rows[1]["derive"] = {"status": "timeout", "limit_s": 10.0}
    got = report.problems(rows)
    assert len(got) == 2 and got[0].startswith("3 joints, ctime: pin C") and got[1] == "6 joints, direct: exit status 1: boom"


@pytest.mark.parametrize("n", [4, 8])
def test_direct_crba_build_agrees_with_pinocchio(n):
    """The benchmark's comparator (bench/run.py crba_spatial) computes Pinocchio's impulse."""
    pin = pytest.importorskip("pinocchio")
    from tests.support.randomarms import spatial_arm

    sys.path.insert(0, str(BENCH))
    try:
        from run import crba_spatial
    finally:
        sys.path.remove(str(BENCH))
    arm = spatial_arm(14000 + n, n)
    f = crba_spatial(arm.urdf_path(), arm.contact_link, arm.contact_xyz)["ldl"]
    model, fid = arm.pinocchio()
    data = model.createData()
    rng = np.random.default_rng(n)
    for q in arm.random_q(rng, 8):
        d = rng.normal(size=3)
        speed, e, inv_m = rng.uniform(0.1, 2), rng.uniform(0, 1), rng.uniform(0, 3)
        pin.crba(model, data, q)
        m = np.triu(data.M) + np.triu(data.M, 1).T
        w = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3].T @ (d / np.linalg.norm(d))
        mob = float(w @ np.linalg.solve(m, w))
        got = f(q=q, direction=d, speed=speed, restitution=e, workpiece_inverse_mass=inv_m)
        assert float(got["mobility"]) == pytest.approx(mob, rel=1e-10)
        assert float(got["impulse"]) == pytest.approx((1 + e) * speed / (mob + inv_m), rel=1e-10)
