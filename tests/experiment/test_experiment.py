"""Force data to impulse, the model beside it, and effective-mass identification (paper section 5.2).

The integration is checked against analytic integrals; the import against the same samples
written in other units and layouts; identification against the effective mass that made the
synthetic data (within the uncertainty it states, and with z-scores over many seeds); bad
files against the error each must produce (tests/data/bad_forces/*.error, regexes).
"""

from __future__ import annotations

import importlib.util
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from impulsekit.analysis import D_SAW, stroke_profile
from impulsekit.core.errors import ImpulsekitError, InputError
from impulsekit.experiment import (
    ForceDataError,
    ForceRecord,
    Stroke,
    StrokeModel,
    analyse_experiment,
    cumulative_impulse,
    detect_stroke_start,
    estimate_bias,
    format_forces_csv,
    read_forces,
    synthesize_forces,
    window_edges,
    window_impulses,
)
from impulsekit.model import MATERIALS
from impulsekit.posture import PostureSolver

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "examples" / "data"
BAD = ROOT / "tests" / "data" / "bad_forces"
BAD_CASES = sorted(BAD.glob("*.csv"))


def _script():
    spec = importlib.util.spec_from_file_location("make_synthetic_forces", ROOT / "examples" / "make_synthetic_forces.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


SCRIPT = _script()


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "impulsekit.cli", *args], capture_output=True, text=True, cwd=ROOT)


@pytest.fixture(scope="module")
def solver(testbed):
    return PostureSolver(testbed, None)


def contains(est, truth: float) -> bool:
    lo, hi = est.interval
    return lo <= truth <= hi


# ----------------------------------------------------------------------------- integration


def _nonuniform_times(rng, n: int, h: float = 1e-3) -> np.ndarray:
    return np.cumsum(rng.uniform(0.4 * h, 1.6 * h, n))


def test_windows_exact_on_piecewise_constant_force():
    """Jumps midway between samples, window edges off the samples: the analytic integral, exactly."""
    rng = np.random.default_rng(3)
    t = _nonuniform_times(rng, 1500)
    W, anchor = 0.010, t[0] + 0.00337
    edges = window_edges(t[0], t[-1], W, anchor)
    # a jump may sit in any sample interval that holds no window edge
    holds_edge = np.zeros(t.size - 1, dtype=bool)
    holds_edge[np.clip(np.searchsorted(t, edges) - 1, 0, t.size - 2)] = True
    free = np.nonzero(~holds_edge)[0]
    k = np.sort(rng.choice(free, 40, replace=False))
    jumps = 0.5 * (t[k] + t[k + 1])
    levels = rng.normal(0.0, 5.0, jumps.size + 1)
    f = levels[np.searchsorted(jumps, t)]
    # analytic: level times overlap of each constant stretch with each window
    bounds = np.r_[t[0], jumps, t[-1]]
    a, b = edges[:-1, None], edges[1:, None]
    exact = (levels[None, :] * np.clip(np.minimum(b, bounds[None, 1:]) - np.maximum(a, bounds[None, :-1]), 0, None)).sum(axis=1)
    got = window_impulses(t, f, edges)
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-14 * np.abs(levels).max())
    # a window edge inside a jump's sample interval: off by at most |jump| * spacing / 8
    i = int(np.nonzero(holds_edge)[0][5])
    g = np.where(t > 0.5 * (t[i] + t[i + 1]), 1.0, 0.0)
    e = edges[(edges > t[i]) & (edges < t[i + 1])][0]
    err = cumulative_impulse(t, g, e) - max(0.0, e - 0.5 * (t[i] + t[i + 1]))
    assert abs(err) <= (t[i + 1] - t[i]) / 8 + 1e-15


def test_windows_exact_on_linear_force_and_add_up():
    rng = np.random.default_rng(4)
    t = _nonuniform_times(rng, 800)
    f = 2.0 - 3.0 * t
    edges = window_edges(t[0], t[-1], 0.0137, t[0] + 0.005)
    exact = 2.0 * np.diff(edges) - 1.5 * np.diff(edges**2)
    np.testing.assert_allclose(window_impulses(t, f, edges), exact, rtol=1e-12, atol=1e-15)
    # windows add up to the trapezoid rule over the samples between the outer edges
    g = rng.normal(size=t.size)
    inner = (t >= edges[0]) & (t <= edges[-1])
    tt = np.r_[edges[0], t[inner], edges[-1]]
    gg = np.r_[np.interp(edges[0], t, g), g[inner], np.interp(edges[-1], t, g)]
    assert window_impulses(t, g, edges).sum() == pytest.approx(np.trapezoid(gg, tt), rel=1e-12)
    # a constant force: F W in every window
    np.testing.assert_allclose(window_impulses(t, np.full(t.size, 4.2), edges), 4.2 * np.diff(edges), rtol=1e-12)


# ----------------------------------------------------------------------------- import


def _write(path: Path, header: str, rows, delim=",") -> Path:
    path.write_text(header + "\n" + "\n".join(delim.join(f"{float(v):.17g}" for v in r) for r in rows) + "\n")
    return path


def test_units_and_layouts_convert_to_the_same_record(tmp_path):
    rng = np.random.default_rng(5)
    t = _nonuniform_times(rng, 50)
    F = rng.normal(0, 3, (50, 3))
    ref = read_forces(_write(tmp_path / "si.csv", "time [s],Fx [N],Fy [N],Fz [N]", [(a, *b) for a, b in zip(t, F)]))
    lbf, kgf = 4.4482216152605, 9.80665
    variants = [
        ("ms_kN.csv", "t (ms),Fx_kN,Fy_kN,Fz_kN", t * 1e3, F / 1e3, ",", {}),
        ("us_lbf.csv", "Time [us];F_x [lbf];F_y [lbf];F_z [lbf]", t * 1e6, F / lbf, ";", {}),
        ("mixed.csv", "timestamp/s\tforce x [mN]\tforce y [kgf]\tforce z [N]", t, F / np.array([1e-3, kgf, 1.0]), "\t", {}),
        ("options.csv", "a,b,c,d", t * 1e3, F, ",", dict(time_column="a", force_columns=["b", "c", "d"], time_unit="ms", force_unit="N")),
    ]
    for name, head, tt, FF, delim, kw in variants:
        rec = read_forces(_write(tmp_path / name, head, [(a, *b) for a, b in zip(tt, FF)], delim=delim), **kw)
        np.testing.assert_allclose(rec.time, ref.time, rtol=1e-13, err_msg=name)
        np.testing.assert_allclose(rec.force, ref.force, rtol=1e-12, atol=1e-12, err_msg=name)
        assert rec.axes == ("x", "y", "z")
    # no header: columns by number, units by option
    p = tmp_path / "bare.csv"
    p.write_text("\n".join(f"{a:.17g} {b[0]:.17g} {b[1]:.17g}" for a, b in zip(t * 1e3, F)) + "\n")
    rec = read_forces(p, header=False, time_column=1, force_columns=[2, 3], time_unit="ms", force_unit="N")
    np.testing.assert_allclose(rec.force, F[:, :2], rtol=1e-13)
    assert rec.units == {"time": "ms", "x": "N", "y": "N"}
    # a unit option that contradicts the header is an error, naming the column
    with pytest.raises(ForceDataError, match=r'column 2 "Fx_kN": the header gives the unit kN, --force-unit says N'):
        read_forces(tmp_path / "ms_kN.csv", force_unit="N")


def test_missing_cells_drop_rows_and_gaps_invalidate_windows(tmp_path, testbed, solver):
    stroke = Stroke(height=-0.25, start=0.5173)
    rec = synthesize_forces(testbed, stroke, "soft", 2.6, seed=21)
    text = format_forces_csv(rec, ["a gap of 45 ms in the middle of the cut, and one lone missing Fy"], time_unit="s", decimals=3)
    lines = text.splitlines()
    head = 2  # one comment and the header
    hole = range(head + 900, head + 945)  # samples 900..944: 0.900..0.944 s
    for i in hole:
        t_cell = lines[i].split(",")[0]
        lines[i] = f"{t_cell},,nan"
    lines[head + 1200] = lines[head + 1200].rsplit(",", 1)[0] + ","
    p = tmp_path / "holes.csv"
    p.write_text("\n".join(lines) + "\n")
    back = read_forces(p)
    assert back.dropped_rows == tuple(i + 1 for i in hole) + (head + 1201,)
    gaps = back.gaps()
    assert len(gaps) == 1 and gaps[0] == pytest.approx((0.899, 0.945))
    res = analyse_experiment(testbed, back, Stroke(height=-0.25), solver=solver)
    bad = res.analysed & ~np.isfinite(res.measured)
    touching = (res.edges[:-1] < 0.945) & (res.edges[1:] > 0.899)
    assert np.array_equal(bad, res.analysed & touching)  # every window touching the gap, no other
    assert bad.sum() == math.ceil(0.046 / 0.01) and res.fit.sum() == 100 - bad.sum()
    assert contains(res.least_squares, MATERIALS["soft"])


def test_nonuniform_sampling(testbed, solver):
    """A logger that loses 35 % of the samples at random: non-uniform spacing, same mass."""
    rec = synthesize_forces(testbed, Stroke(height=-0.35, start=0.4613), "hard", 4.6, seed=22)
    keep = np.random.default_rng(6).random(rec.time.size) > 0.35
    keep[[0, -1]] = True
    thin = ForceRecord("thinned", rec.time[keep], rec.force[keep])
    assert not thin.sampling()["uniform"]
    res = analyse_experiment(testbed, thin, Stroke(height=-0.35), max_gap=0.02, solver=solver)
    assert res.stroke.cycles == 2 and not res.gaps
    assert contains(res.least_squares, MATERIALS["hard"])


def test_bias_from_a_quiet_interval(testbed, solver):
    stroke = Stroke(height=-0.25, start=0.7071)
    rec = synthesize_forces(testbed, stroke, "soft", 2.8, seed=23)
    true = np.array(SCRIPT.SENSOR.bias)
    b = estimate_bias(rec, (0.0, 0.65))
    assert np.all(np.abs(b.value - true) < 4 * b.stderr)
    assert np.all(np.abs(rec.with_bias_removed(b).force[rec.time < 0.65].mean(axis=0)) < 4 * b.stderr)
    # the automatic interval ends before the first cut; a return stroke serves as well
    auto = analyse_experiment(testbed, rec, Stroke(height=-0.25), solver=solver)
    assert auto.bias.automatic and auto.bias.interval[1] < auto.stroke.start
    ret = analyse_experiment(testbed, rec, Stroke(height=-0.25), quiet=(1.8, 2.6), solver=solver)
    for r in (auto, ret):
        assert contains(r.least_squares, MATERIALS["soft"])
    # without the correction the offset (0.8 N on a ~3 N cutting force) spoils the mass
    raw = analyse_experiment(testbed, rec, Stroke(height=-0.25), quiet=None, solver=solver)
    assert raw.bias is None and not contains(raw.least_squares, MATERIALS["soft"])


@pytest.mark.parametrize("path", BAD_CASES, ids=lambda p: p.name)
def test_bad_file_gives_its_error(path):
    with pytest.raises(ForceDataError) as info:
        read_forces(path)
    msg = str(info.value)
    assert msg.startswith(str(path)) and "\n" not in msg
    assert isinstance(info.value, ImpulsekitError)
    for pattern in path.with_suffix(".error").read_text().splitlines():
        if pattern.strip():
            assert re.search(pattern, msg), f"{path.name}: {pattern!r} not in {msg!r}"


def test_every_bad_file_has_its_error_file():
    assert len(BAD_CASES) >= 10
    for p in BAD_CASES:
        assert p.with_suffix(".error").is_file(), p


def test_bad_column_options_name_the_file(tmp_path):
    p = _write(tmp_path / "f.csv", "time [s],Fx [N],Fy [N]", [(0.0, 1.0, 2.0), (0.001, 1.0, 2.0)])
    with pytest.raises(ForceDataError, match=r"f\.csv: row 1: force column x: no column named 'Fq'"):
        read_forces(p, force_columns=["Fq", "Fy"])
    with pytest.raises(ForceDataError, match=r"f\.csv: row 1: time column: expected a column number 1\.\.3, got 7"):
        read_forces(p, time_column=7)
    with pytest.raises(ForceDataError, match=r"nope\.csv: no such file"):
        read_forces(tmp_path / "nope.csv")


# ----------------------------------------------------------------------------- model side


def test_stroke_model_is_the_stroke_profile_per_window(testbed, solver):
    stroke = Stroke(height=-0.25)
    dt_c = D_SAW / stroke.speed
    start = 0.1234
    for mass in (0.35, 0.7):
        prof = stroke_profile(testbed, -0.25, stroke.x0, stroke.x1, speed=stroke.speed, period=stroke.period, workpiece_mass=mass, solver=solver)
        chips = prof.impulse[prof.cutting][:-1]  # the stroke's end point starts no chip
        for width, per in ((dt_c, 1), (2 * dt_c, 2)):
            edges = window_edges(0.0, 2.5, width, start)
            sm = StrokeModel(testbed, stroke, edges, start, 1, solver=solver)
            np.testing.assert_allclose(sm.chip_impulses(mass), chips, rtol=1e-12)
            k0 = int(np.argmin(abs(edges - start)))
            got = sm.windows(mass)[k0:k0 + chips.size // per]
            np.testing.assert_allclose(got, chips.reshape(-1, per).sum(axis=1), rtol=1e-12)
        # windows of 15 ms: chips split across windows, every chip counted once
        edges = window_edges(0.0, 2.5, 0.015, start)
        sm = StrokeModel(testbed, stroke, edges, start, 1, solver=solver)
        assert sm.windows(mass).sum() == pytest.approx(chips.sum(), rel=1e-12)
        assert sm.cut_fraction.max() == pytest.approx(1.0) and np.all(sm.cut_fraction <= 1 + 1e-12)


def test_stroke_start_is_found_whatever_the_offset(testbed):
    stroke = Stroke(height=-0.35, start=0.8322)
    rec = synthesize_forces(testbed, stroke, "hard", 4.9, seed=24)
    for offset in (0.0, -25.0):
        t0, n, _ = detect_stroke_start(rec.time, rec.force[:, 0] + offset, Stroke(height=-0.35))
        # the integrating acquisition delays the signal by half a sample (0.5 ms)
        assert abs(t0 - (0.8322 + 0.0005)) <= 0.0005
        assert n == 2


# ----------------------------------------------------------------------------- identification


@pytest.mark.parametrize("case", SCRIPT.CASES, ids=lambda c: c[0])
def test_bundled_data_gives_back_its_effective_mass(case, testbed, solver):
    stem, material, height, start, _ = case
    truth = MATERIALS[material]
    res = analyse_experiment(testbed, read_forces(DATA / f"{stem}.csv"), Stroke(height=height), nominal_mass=material, solver=solver)
    assert res.stroke.cycles == 2 and res.fit.sum() == 200 and res.chips_per_window == pytest.approx(1.0)
    assert abs(res.stroke.start - start) < 0.002
    assert contains(res.least_squares, truth), res.least_squares
    assert contains(res.direct_corrected, truth), res.direct_corrected
    assert len(res.per_stroke) == 2 and all(abs(p["mass"] - truth) < 3 * p["std"] for p in res.per_stroke)
    # eqs. (8)-(9) as written measure the reduced mass of arm and chip: m M / (m + M), m the
    # arm's effective mass along the saw at each chip (an independent route to the same number)
    ik = solver.solve(np.c_[np.linspace(0.30, 0.399, 100), np.full(100, height)])
    m_arm = testbed.effective_mass(ik.q, (1.0, 0.0))
    reduced = float(np.mean(m_arm * truth / (m_arm + truth)))
    assert abs(res.direct.mass - reduced) < 3 * res.direct.std
    assert res.direct.mass < truth
    # the windows follow the model to within the chip-to-chip variation put into the data
    assert res.comparison["identified"]["relative_rms_error"] < 2 * SCRIPT.CHIP_VARIABILITY


def test_bundled_data_shows_the_papers_experimental_findings(testbed, solver):
    """Fig. 9/10: more impulse at the optimal height than at the non-optimal one, and on hard than on soft."""
    mean = {}
    for stem, material, height, _, _ in SCRIPT.CASES:
        res = analyse_experiment(testbed, read_forces(DATA / f"{stem}.csv"), Stroke(height=height), solver=solver)
        mean[(material, height)] = res.comparison["identified"]["mean_measured"]
    o, n = SCRIPT.TESTBED["optimal_y"], SCRIPT.TESTBED["nonoptimal_y"]
    for mat in ("soft", "hard"):
        assert mean[(mat, o)] > mean[(mat, n)]
    for h in (o, n):
        assert mean[("hard", h)] > mean[("soft", h)]


def test_stated_uncertainty_is_calibrated(testbed, solver):
    """Over independent noise realisations the z-scores of the estimates are standard normal-ish."""
    z = {"soft": [], "hard": []}
    for seed in range(12):
        for mat, y in (("soft", -0.25), ("hard", -0.35)):
            rec = synthesize_forces(testbed, Stroke(height=y, start=0.5 + 0.0371 * seed), mat, 2.7, seed=1000 + seed)
            res = analyse_experiment(testbed, rec, Stroke(height=y), solver=solver)
            z[mat].append((res.least_squares.mass - MATERIALS[mat]) / res.least_squares.std)
    for mat, zs in z.items():
        zs = np.array(zs)
        # sum of 12 squared standard normals: 99.9 % of draws lie in 3.1 .. 32.9
        assert 3.1 < float(np.sum(zs**2)) < 32.9, (mat, zs)
        assert abs(float(np.mean(zs))) < 3.3 / math.sqrt(zs.size), (mat, zs)


def test_windows_of_other_widths_identify_the_same_mass(testbed, solver):
    rec = read_forces(DATA / "testbed_hard_optimal.csv")
    ref = analyse_experiment(testbed, rec, Stroke(height=-0.25), solver=solver).least_squares
    for w in (0.020, 0.015):
        res = analyse_experiment(testbed, rec, Stroke(height=-0.25), window=w, solver=solver)
        assert contains(res.least_squares, MATERIALS["hard"])
        assert abs(res.least_squares.mass - ref.mass) < 2 * ref.std
        assert res.chips_per_window == pytest.approx(w / 0.01)
    assert any("not a whole number of chip intervals" in x for x in res.warnings)


def test_bad_analysis_inputs_raise_one_clear_error(testbed, solver):
    rec = read_forces(DATA / "testbed_soft_optimal.csv")
    with pytest.raises(InputError, match="direction"):
        analyse_experiment(testbed, rec, Stroke(height=-0.25), direction=(-1, 0), solver=solver)
    with pytest.raises(InputError, match=r"window: 10 s is longer than the sawing period 2 s"):
        analyse_experiment(testbed, rec, Stroke(height=-0.25), window=10.0, solver=solver)
    with pytest.raises(InputError, match=r"quiet: the record has .* before the first cut"):
        analyse_experiment(testbed, rec, Stroke(height=-0.25, start=0.05), solver=solver)
    with pytest.raises(InputError, match=r"stroke: period: expected at least the cutting time 1 s"):
        Stroke(height=-0.25, period=0.5)
    with pytest.raises(ImpulsekitError, match="not reachable"):
        analyse_experiment(testbed, rec, Stroke(height=-0.9), solver=solver)


def test_example_data_is_current_and_small():
    total = 0
    for case in SCRIPT.CASES:
        path, text = SCRIPT.render(case)
        assert path.is_file() and path.read_text() == text, f"{path} is stale; regenerate: python examples/make_synthetic_forces.py"
        assert text.startswith("# SYNTHETIC DATA, NOT A MEASUREMENT")
        total += path.stat().st_size
    assert total < 400_000


# ----------------------------------------------------------------------------- command line


def test_cli_json_plot_and_windows_csv(tmp_path, testbed, solver):
    png, csv = tmp_path / "fig.png", tmp_path / "windows.csv"
    f = DATA / "testbed_soft_nonoptimal.csv"
    proc = run("experiment", "testbed", str(f), "--stroke", "y=-0.35,x=0.30:0.40,speed=0.1,period=2s", "--window", "10ms",
               "--mass", "soft", "--plot", str(png), "--csv", str(csv), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    lib = analyse_experiment(testbed, read_forces(f), Stroke(height=-0.35), nominal_mass="soft", solver=solver)
    em = out["effective_mass"]
    assert em["least_squares"]["mass"] == pytest.approx(lib.least_squares.mass, rel=1e-9)
    lo, hi = em["least_squares"]["interval95"]
    assert lo <= 0.35 <= hi
    assert em["direct_eq8_9"]["mass"] < em["direct_arm_corrected"]["mass"]
    assert out["stroke"]["start_detected"] is True and out["stroke"]["cycles"] == 2
    assert out["window"]["width"] == 0.01 and out["window"]["fit"] == 200
    assert out["bias"]["automatic"] is True and len(out["bias"]["value"]) == 2
    assert out["forces"]["units"] == {"time": "ms", "x": "N", "y": "N"}
    assert set(out["comparison"]) >= {"identified", "nominal"}
    assert "soft material" in out["title"] and "y = -0.35 m" in out["title"] and "straight_wrist" in out["title"]
    assert out["files"] == [str(csv), str(png)]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [r for r in csv.read_text().splitlines() if not r.startswith("#")]
    assert rows[0].startswith("start_s,end_s,measured_Ns,model_Ns") and len(rows) - 1 == out["window"]["windows"]


def test_cli_text_report():
    proc = run("experiment", "testbed", str(DATA / "testbed_hard_optimal.csv"), "--stroke", "-0.25", "--mass", "hard")
    assert proc.returncode == 0, proc.stderr
    for text in ("hard material (M_c = 0.7 kg)", "least squares", "direct, eqs. (8)-(9)", "corrected for the arm", "rms error", "bias:"):
        assert text in proc.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        ([str(BAD / "non_numeric_cell.csv"), "--stroke", "y=-0.25"], r'non_numeric_cell\.csv: row 5, column 3 "Fy \[N\]": expected a number'),
        ([str(BAD / "missing_column.csv"), "--stroke", "y=-0.25"], r"missing_column\.csv: row 1: no force Fy column"),
        ([str(BAD / "empty.csv"), "--stroke", "y=-0.25"], r"empty\.csv: the file is empty"),
        ([str(DATA / "testbed_soft_optimal.csv"), "--stroke", "x=0.3:0.4"], r"--stroke: expected the stroke height y=HEIGHT"),
        ([str(DATA / "testbed_soft_optimal.csv"), "--stroke", "y=-0.25,speed=fast"], r"--stroke speed: expected a number"),
        ([str(DATA / "testbed_soft_optimal.csv"), "--stroke", "y=-0.25,colour=red"], r"--stroke: unknown key 'colour'"),
        ([str(DATA / "testbed_soft_optimal.csv"), "--stroke", "y=-0.25", "--window", "10"], r"window: 10 s is longer than the sawing period"),
        ([str(DATA / "testbed_soft_optimal.csv"), "--stroke", "y=-0.25", "--window", "10 parsecs"], r"--window: expected a unit among"),
        ([str(DATA / "testbed_soft_optimal.csv"), "--stroke", "y=-0.25", "--direction", "-1,0"], r"direction"),
        ([str(DATA / "testbed_soft_optimal.csv")], r"the following arguments are required: --stroke"),
    ],
    ids=["cell", "column", "empty", "no-height", "bad-speed", "bad-key", "window-no-unit", "window-unit", "reversed", "no-stroke"],
)
def test_cli_errors_exit_2_with_one_line(args, message, tmp_path):
    png = tmp_path / "never.png"
    proc = run("experiment", "testbed", *args, "--plot", str(png))
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(message, lines[0]), proc.stderr
    assert "Traceback" not in proc.stderr
    assert not png.exists()  # nothing half-written
