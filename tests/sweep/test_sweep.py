"""Sweeps: every case answered as a cold multi-start would, incremental results, resume, processes, Dask."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from impulsekit.optimize import PostureOptimizer
from impulsekit.sweep import SweepError, case_constraints, load_sweep, read_results, run_sweep

ROOT = Path(__file__).resolve().parents[2]

SWEEP = """
name = "small"
materials = ["soft", "hard"]
direction_angles_deg = [0, -15, -30]
starts = 8
warm_starts = 3
chunk = 4

[[model]]
name = "human_arm"
internal = [{ joint = "wrist", force = 0.15 }]

[[model]]
name = "testbed"
limits = { joint2 = [-2.0, 2.0] }

[[region]]
name = "lower"
box = [0.35, 0.65, -0.4, 0.0]

[[region]]
name = "pinned"
point = [0.4, -0.25]
"""


@pytest.fixture()
def sweep_file(tmp_path) -> Path:
    p = tmp_path / "small.toml"
    p.write_text(SWEEP)
    return p


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small sweep run once in this process, and every case solved cold with 16 starts."""
    tmp = tmp_path_factory.mktemp("ref")
    (tmp / "small.toml").write_text(SWEEP)
    sw = load_sweep(tmp / "small.toml")
    seen = []
    summary = run_sweep(sw, tmp / "out.jsonl", workers=1, progress=lambda done, total, elapsed: seen.append((done, total)))
    res = read_results(tmp / "out.jsonl")
    import impulsekit as ik
    opts = {}
    cold = {}
    for c in sw.cases():
        opt = opts.setdefault(c["model"], PostureOptimizer(ik.load(c["model"])))
        r = opt.solve(case_constraints(c), direction=c["direction"], speed=c["speed"], workpiece_mass=c["material"], starts=16)
        cold[c["key"]] = r
    return sw, summary, res, cold, seen


def test_every_case_runs_and_agrees_with_a_cold_multistart(reference):
    sw, summary, res, cold, seen = reference
    cases = sw.cases()
    assert len(cases) == 2 * 2 * 3 * 2 == summary.total == summary.ran and summary.skipped == 0
    assert set(res) == {c["key"] for c in cases}
    assert any(r["result"]["warm_started"] for r in res.values())  # neighbours did warm-start each other
    for c in cases:
        r = res[c["key"]]["result"]
        assert r["status"] == "optimal" and r["success"], r["message"]
        assert r["impulse"] == pytest.approx(cold[c["key"]].impulse, rel=1e-7), (c["model"], c["region"]["name"], c["direction"], c["material"])
        q = np.array(list(r["joints"].values()))
        if "point" in c["region"]:
            m = cold[c["key"]]
            np.testing.assert_allclose(r["contact_point"], c["region"]["point"], atol=1e-8)
            assert m.success
        if c["model"] == "testbed":
            assert -2.0 - 1e-9 <= q[1] <= 2.0 + 1e-9
    # progress: from 0 to all, never backwards
    done = [d for d, _ in seen]
    assert done[0] == 0 and done[-1] == len(cases) and done == sorted(done)


def test_table_has_a_row_per_case(reference, tmp_path):
    sw, summary, *_ = reference
    rows = summary.csv.read_text().splitlines()
    assert rows[0].startswith("key,model,region,direction,n_x,n_y,material,speed_m_s") and len(rows) == 1 + summary.total


def test_table_columns_are_flat_with_units_in_the_names(reference):
    """The direction was a JSON string in a cell ('\"\"\"+x\"\"\"'), the joints one JSON object per cell: now one
    number per cell, q_<joint> (as stroke's CSV), and every value is the JSONL record's."""
    import csv

    sw, summary, res, _, _ = reference
    with summary.csv.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    joints = list(dict.fromkeys(j for r in res.values() for j in (r["result"]["joints"] or {})))
    assert list(rows[0]) == ["key", "model", "region", "direction", "n_x", "n_y", "material", "speed_m_s", "status", "success", "impulse_Ns",
                             "x_m", "y_m", *[f"q_{j}" for j in joints], "iterations", "solve_time_s", "warm_started"]
    for row in rows:
        r = res[row["key"]]["result"]
        assert r["success"]  # (every case of this sweep has an answer)
        assert float(row["impulse_Ns"]) == r["impulse"]
        assert [float(row["x_m"]), float(row["y_m"])] == r["contact_point"]
        assert [float(row["n_x"]), float(row["n_y"])] == r["direction"]
        assert {j: float(row[f"q_{j}"]) for j in r["joints"]} == r["joints"]
        assert all(row[f"q_{j}"] == "" for j in joints if j not in r["joints"])  # the other model's joints
        assert not any(ch in row["direction"] for ch in '"[{')


def test_interrupted_sweep_resumes_without_redoing_finished_cases(reference, sweep_file, tmp_path):
    sw, _, res, _, _ = reference
    out = tmp_path / "out.jsonl"
    lines = [json.dumps(res[c["key"]]) for c in sw.cases()]
    # an interruption: ten cases written, the eleventh torn half-way
    out.write_text("\n".join(lines[:10]) + "\n" + lines[10][: len(lines[10]) // 2])
    sw2 = load_sweep(sweep_file)
    summary = run_sweep(sw2, out, workers=1)
    assert summary.skipped == 10 and summary.ran == len(lines) - 10
    text = out.read_text()
    assert text.endswith("\n")
    recs = [json.loads(line) for line in text.splitlines()]  # every line is whole
    assert len(recs) == len(lines) and len({r["key"] for r in recs}) == len(lines)
    for r in recs:
        assert r["result"]["impulse"] == pytest.approx(res[r["key"]]["result"]["impulse"], rel=1e-7)
    again = run_sweep(sw2, out, workers=1)
    assert again.ran == 0 and again.skipped == len(lines)
    # a changed axis runs only the new cases
    sweep_file.write_text(SWEEP.replace('materials = ["soft", "hard"]', 'materials = ["soft", "hard", 1.0]'))
    more = run_sweep(load_sweep(sweep_file), out, workers=1)
    assert more.skipped == len(lines) and more.ran == len(lines) // 2


def test_local_processes_give_the_same_answers(reference, tmp_path):
    sw, _, res, _, _ = reference
    summary = run_sweep(sw, tmp_path / "procs.jsonl", workers=2)
    assert summary.ran == summary.total
    got = read_results(tmp_path / "procs.jsonl")
    assert set(got) == set(res)
    for k, r in got.items():
        assert r["result"]["impulse"] == pytest.approx(res[k]["result"]["impulse"], rel=1e-12)
        assert r["result"]["joints"] == pytest.approx(res[k]["result"]["joints"], abs=1e-9)


def test_dask_local_cluster(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    sw, _, res, _, _ = reference
    t0 = time.perf_counter()
    # every port 0, so the OS picks free ones: a fixed port fails when another process holds it.
    # The HTTP server too: with dashboard_address=None the scheduler still serves its HTTP
    # routes, on the dashboard's default 8787 (distributed 2026.11)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, scheduler_port=0,
                                  dashboard_address="127.0.0.1:0") as cluster:
        summary = run_sweep(sw, tmp_path / "dask.jsonl", scheduler=cluster.scheduler_address)
    assert summary.ran == summary.total
    got = read_results(tmp_path / "dask.jsonl")
    assert set(got) == set(res)
    for k, r in got.items():
        assert r["result"]["impulse"] == pytest.approx(res[k]["result"]["impulse"], rel=1e-12)
    assert time.perf_counter() - t0 < 60


BAD = [
    ("materials = [\"soft\"]\n", "models: expected models = [\"NAME\", ...] or [[model]] tables"),
    ("models = [\"no_such_model\"]\n", "models[0].name: expected a bundled model"),
    ("models = [\"human_arm\"]\nmaterials = [\"soft\", -1]\n", "materials[1]: expected a positive mass"),
    ("models = [\"human_arm\"]\n[[region]]\nname = \"a\"\nbox = [0.6, 0.3, 0, 1]\n", "region[0].box: expected [XMIN, XMAX, YMIN, YMAX]"),
    ("models = [\"human_arm\"]\n[[region]]\nname = \"a\"\nbox = [0, 1, 0, 1]\npoint = [0, 0]\n", "region[0]: expected exactly one of box, polygon, point"),
    ("models = [\"human_arm\"]\ndirections = [[0, 0]]\n", "directions[0]: expected a non-zero vector"),
    ("[[model]]\nname = \"human_arm\"\nlimits = { knee = [0, 1] }\n", "model[0].limits.knee: expected a joint of human_arm"),
    ("[[model]]\nname = \"human_arm\"\ninternal = [{ joint = \"wrist\", force = -1 }]\n", "model[0].internal[0].force: expected a positive limit"),
    ("models = [\"human_arm\"]\nstarts = 0\n", "starts: expected an integer >= 1"),
    ("models = [\"human_arm\"]\nspeed = 2\n", "speed: expected one of the sweep fields"),
    ("models = [\"human_arm\"\n", "file: expected valid TOML"),
    ("models = [\"human_arm\"]\ndirection_angles_deg = [0, nan]\n", "direction_angles_deg[1]: expected a finite angle in degrees, got nan"),
    ("models = [\"human_arm\"]\ndirection_angles_deg = [-inf]\n", "direction_angles_deg[0]: expected a finite angle in degrees, got -inf"),
    ("models = [\"human_arm\"]\ndirections = [[nan, 1]]\n", "directions[0]: expected a non-zero vector of 2 finite components"),
    ("models = [\"human_arm\"]\ndirections = [[1e308, 1e308]]\n", "directions[0]: expected a non-zero vector of 2 finite components"),
    ("models = [\"human_arm\"]\nmax_cases = 0\n", "max_cases: expected an integer >= 1"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_sweep_file_names_the_field(tmp_path, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(SweepError) as exc:
        load_sweep(p)
    assert any(line.startswith(f"{p}: ") and message in line for line in exc.value.lines()), exc.value.lines()


def test_cli_sweep_nan_direction_is_one_line(capsys, tmp_path):
    from impulsekit.cli import main

    bad = tmp_path / "nan.toml"
    bad.write_text("models = [\"human_arm\"]\ndirection_angles_deg = [nan]\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "nan.jsonl")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"impulsekit sweep: {bad}: direction_angles_deg[0]: expected a finite angle in degrees, got nan"]
    assert not (tmp_path / "nan.jsonl").exists()


def test_results_file_that_is_a_directory(capsys, tmp_path):
    from impulsekit.cli import main

    p = tmp_path / "one.toml"
    p.write_text("models = [\"human_arm\"]\nstarts = 2\n")
    (tmp_path / "dir").mkdir()
    with pytest.raises(SweepError, match=r"dir: results file: expected a JSON-lines file to write, got a directory"):
        run_sweep(load_sweep(p), tmp_path / "dir", workers=1)
    assert not any((tmp_path / "dir").iterdir())
    with pytest.raises(SweepError, match=r"one.toml/r.jsonl: results file: expected a file in a folder that exists or can be made, got .*one.toml"):
        run_sweep(load_sweep(p), p / "r.jsonl", workers=1)
    # on the command line, --out DIR (or DIR/) holds the sweep's results file
    assert main(["sweep", str(p), "--out", str(tmp_path / "dir"), "--no-progress"]) == 0
    assert main(["sweep", str(p), "--out", f"{tmp_path / 'new'}/", "--no-progress"]) == 0
    capsys.readouterr()
    for d in ("dir", "new"):
        assert sorted(f.name for f in (tmp_path / d).iterdir()) == [".impulsekit-outputs.json", "one.csv", "one.jsonl"] and len(read_results(tmp_path / d / "one.jsonl")) == 1


def test_cli_sweep(capsys, tmp_path, sweep_file):
    from impulsekit.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text("models = [\"human_arm\"]\nstarts = 0\nmaterials = [\"rubber\"]\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "bad.jsonl")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("impulsekit sweep: ") for e in err)
    assert not (tmp_path / "bad.jsonl").exists()
    sweep_file.write_text(SWEEP.replace("direction_angles_deg = [0, -15, -30]", "direction_angles_deg = [0]"))
    out = tmp_path / "cli.jsonl"
    assert main(["sweep", str(sweep_file), "--out", str(out), "--workers", "1"]) == 0
    cap = capsys.readouterr()
    assert "8 cases, 0 already done, 8 run" in cap.out and "8/8 cases" in cap.err
    assert main(["sweep", str(sweep_file), "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["skipped"] == 8 and d["ran"] == 0


def test_example_sweep_file_is_valid():
    sw = load_sweep(ROOT / "examples" / "sweep.toml")
    assert len(sw.cases()) == 2 * 4 * 7 * 2
    assert len({c["key"] for c in sw.cases()}) == len(sw.cases())
