"""Sweeps that are killed: SIGKILL at random moments then resumed; a killed sweep's workers die with it;
two sweeps on one results file; repeated axis values; sweeps too large to start."""

from __future__ import annotations

import fcntl
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from impulsekit.sweep import MAX_CASES, SweepError, load_sweep, read_results, run_sweep

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to find a sweep's worker processes")

# 24 quick cases (2 starts each, chunks of 2): a few seconds for the whole sweep on one core
FAST = """
models = ["human_arm"]
direction_angles_deg = { start = 0, stop = -30, count = 12 }
materials = ["soft", "hard"]
starts = 2
warm_starts = 1
chunk = 2
"""


def _start(sweep: Path, out: Path, workers: int) -> subprocess.Popen:
    """The CLI sweeping in a new process; its stderr goes to ``stderr.txt`` beside the sweep file."""
    cmd = [sys.executable, "-m", "impulsekit.cli", "sweep", str(sweep), "--out", str(out.parent), "--workers", str(workers), "--no-progress"]
    with open(sweep.parent / "stderr.txt", "ab") as err:
        return subprocess.Popen(cmd, cwd=sweep.parent, stdout=subprocess.DEVNULL, stderr=err)


def _lines(out: Path) -> int:
    try:
        return out.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def _wait(cond, timeout: float, what: str) -> None:
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.01)


def _children(pid: int) -> dict[int, str]:
    """The live child processes of ``pid`` (pid -> start time, so that a reused pid is not mistaken for one of them)."""
    out = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                out[int(d.name)] = fields[19]
    return out


def _alive(pid: int, start: str) -> bool:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[0] != "Z" and fields[19] == start


def test_sweep_killed_at_random_moments_resumes_with_every_case_once(tmp_path):
    sweep = tmp_path / "fast.toml"
    sweep.write_text(FAST)
    out = tmp_path / "fast.jsonl"
    keys = [c["key"] for c in load_sweep(sweep).cases()]
    rng = random.Random(20240611)
    kills = []
    for _ in range(3):
        before = _lines(out)
        if before >= len(keys) - 2:
            break
        proc = _start(sweep, out, workers=1)
        # a random moment after this run made progress: k more cases written, then up to 50 ms more
        k = rng.randint(1, max(1, (len(keys) - before) // 3))
        try:
            _wait(lambda n=before + k, p=proc: _lines(out) >= n or p.poll() is not None, 60, "the sweep to write its cases")
            time.sleep(rng.uniform(0, 0.05))
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
        kills.append(_lines(out))
        assert set(read_results(out)) <= set(keys)  # readable after every kill, torn tail or not
    assert len(kills) == 3 and kills[-1] < len(keys), kills  # three kills, each in the middle of the sweep
    proc = _start(sweep, out, workers=1)
    assert proc.wait(timeout=120) == 0, (tmp_path / "stderr.txt").read_text()
    recs = [json.loads(line) for line in out.read_text().splitlines()]  # every line whole
    assert sorted(r["key"] for r in recs) == sorted(keys)  # every case exactly once
    assert all(r["result"]["status"] == "optimal" for r in recs)
    assert not (tmp_path / "fast.jsonl.lock").exists()


def test_killed_sweep_takes_its_workers_with_it_and_a_second_sweep_is_refused(tmp_path, capsys):
    from impulsekit.cli import main

    sweep = tmp_path / "fast.toml"
    sweep.write_text(FAST.replace("starts = 2", "starts = 8"))
    out = tmp_path / "fast.jsonl"
    proc = _start(sweep, out, workers=2)
    kids: dict[int, str] = {}
    try:
        _wait(lambda: _lines(out) >= 1 or proc.poll() is not None, 60, "the first case")
        assert proc.poll() is None, "the sweep ended before it could be killed"
        kids = _children(proc.pid)
        assert len(kids) >= 3  # two workers and multiprocessing's resource tracker
        # a second sweep into the same results file is refused while the first runs
        n = _lines(out)
        assert main(["sweep", str(sweep), "--out", str(out.parent), "--workers", "1", "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(out) in err[0] and f"pid {proc.pid}" in err[0], err
        assert _lines(out) >= n  # it wrote nothing (the first one goes on appending)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    try:
        _wait(lambda: not any(_alive(p, s) for p, s in kids.items()), 5, "the killed sweep's workers to die")
    finally:
        for p, s in kids.items():  # never leave a survivor behind, whatever the outcome
            if _alive(p, s):
                os.kill(p, signal.SIGKILL)
    # the lock died with its holder: a new sweep may write the file
    from impulsekit.sweep.lock import results_lock

    with results_lock(out):
        assert (tmp_path / "fast.jsonl.lock").read_text() == f"{os.getpid()}\n"


def test_sigterm_stops_the_sweep_and_its_workers_keeping_finished_cases(tmp_path):
    sweep = tmp_path / "fast.toml"
    sweep.write_text(FAST.replace("starts = 2", "starts = 8"))
    out = tmp_path / "fast.jsonl"
    proc = _start(sweep, out, workers=2)
    kids: dict[int, str] = {}
    try:
        _wait(lambda: _lines(out) >= 1 or proc.poll() is not None, 60, "the first case")
        kids = _children(proc.pid)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 128 + signal.SIGTERM
        _wait(lambda: not any(_alive(p, s) for p, s in kids.items()), 5, "the stopped sweep's workers to end")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for p, s in kids.items():
            if _alive(p, s):
                os.kill(p, signal.SIGKILL)
    assert len(kids) >= 3
    assert "terminated; run the same command again to resume" in (tmp_path / "stderr.txt").read_text()
    text = out.read_text()
    assert text.endswith("\n") and len(read_results(out)) == text.count("\n") >= 1  # only whole lines
    assert not (tmp_path / "fast.jsonl.lock").exists()


def test_a_held_results_file_is_refused_naming_the_holder(tmp_path, capsys):
    from impulsekit.cli import main

    sweep = tmp_path / "fast.toml"
    sweep.write_text(FAST.replace("count = 12", "count = 1"))
    out = tmp_path / "fast.jsonl"
    with open(tmp_path / "fast.jsonl.lock", "w") as held:  # what a running sweep holds
        fcntl.flock(held, fcntl.LOCK_EX)
        held.write("4242\n")
        held.flush()
        with pytest.raises(SweepError, match=r"fast\.jsonl: results file: .*pid 4242"):
            run_sweep(load_sweep(sweep), out, workers=1)
        assert main(["sweep", str(sweep), "--out", str(out.parent), "--restart"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"impulsekit sweep: {out}: ") and "pid 4242" in err[0], err
        assert not out.exists()
    summary = run_sweep(load_sweep(sweep), out, workers=1)
    assert summary.ran == 2 and not (tmp_path / "fast.jsonl.lock").exists()


def test_repeated_axis_values_run_once_and_are_named(tmp_path, caplog):
    p = tmp_path / "dup.toml"
    p.write_text("""
models = ["human_arm", "human_arm"]
directions = [[1, 0], [0, -1], [2, 0], "+x", "x"]
materials = ["soft", "hard", "soft", 0.35]
speeds = [0.6, 0.6, 1.0]
starts = 2
[[region]]
name = "a"
box = [0.35, 0.65, -0.4, 0.0]
[[region]]
name = "b"
box = [0.35, 0.65, -0.4, 0.0]
""")
    with caplog.at_level("WARNING", logger="impulsekit.sweep"):
        sw = load_sweep(p)
    cases = sw.cases()
    assert len(cases) == 1 * 1 * 3 * 2 * 2 and len({c["key"] for c in cases}) == len(cases)
    assert [d for d in sw.directions] == [[1.0, 0.0], [0.0, -1.0], "+x"] and sw.materials == ["soft", "hard"] and sw.speeds == [0.6, 1.0]
    msgs = [r.getMessage() for r in caplog.records]
    assert msgs == sw.repeats and len(msgs) == 5
    expect = {"models": ["models[1] = human_arm (same as models[0])"], "region": ["region[1] = b (same as region[0])"],
              "directions": ["directions[2] = [2.0, 0.0] (same as directions[0])", 'directions[4] = "x" (same as directions[3])'],
              "materials": ['materials[2] = "soft" (same as materials[0])', "materials[3] = 0.35 (same as materials[0])"],
              "speeds": ["speeds[1] = 0.6 (same as speeds[0])"]}
    for axis, parts in expect.items():
        line = next(m for m in msgs if m.startswith(f"{p}: {axis}: dropped repeated value"))
        assert all(part in line for part in parts), line


def test_a_sweep_too_large_is_refused_before_its_cases_are_made(tmp_path, capsys):
    from impulsekit.cli import main

    p = tmp_path / "huge.toml"
    p.write_text('models = ["human_arm"]\nmaterials = ["soft", "hard"]\ndirection_angles_deg = { start = 0, stop = -30, count = 1000000000000 }\n')
    with pytest.raises(SweepError) as exc:
        load_sweep(p)
    (line,) = exc.value.lines()
    assert line.startswith(f"{p}: cases: expected at most {MAX_CASES} cases") and "max_cases = N" in line and "--max-cases N" in line
    assert "got 2000000000000 (1 model x 1 region x 1000000000000 directions x 2 materials x 1 speed)" in line
    # the limit is the file's or the caller's
    p.write_text('models = ["human_arm"]\nmaterials = ["soft", "hard"]\ndirection_angles_deg = { start = 0, stop = -30, count = 30 }\n'
                 "max_cases = 50\n")
    with pytest.raises(SweepError, match="at most 50 cases .* got 60"):
        load_sweep(p)
    assert len(load_sweep(p, max_cases=60).cases()) == 60
    assert main(["sweep", str(p), "--max-cases", "59", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at most 59 cases" in err[0] and not (tmp_path / "r.jsonl").exists()
