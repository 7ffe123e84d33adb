"""A write that fails is one line naming the path and the problem, exit 2, nothing partial left:
a path through a file, a figure name matplotlib cannot write, a name too long, a file size
limit (as a full disk), standard output on a full device."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from impulsekit.cli import main

ROOT = Path(__file__).resolve().parents[2]
FORCES = ROOT / "examples" / "data" / "testbed_soft_optimal.csv"
EXPERIMENT = ["experiment", "testbed", str(FORCES), "--stroke", "y=-0.25", "--mass", "soft"]


def tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.mark.parametrize("args, message", [
    (["map", "testbed", "--step", "0.1", "--out", "notes.txt/sub"], "--out notes.txt/sub: expected a folder path, got the file notes.txt on the way"),
    (["optimize", "human_arm", "--point", "0.5,-0.3", "--starts", "1", "--out", "notes.txt/sub"], "got the file notes.txt on the way"),
    (["trajectory", "human_arm", "--line", "0.45,0.55", "--knots", "6", "--out", "notes.txt/sub"], "got the file notes.txt on the way"),
    ([*EXPERIMENT, "--plot", "out.txt"], "--plot out.txt: expected a figure file ending in one of"),
    ([*EXPERIMENT, "--csv", "notes.txt/w.csv"], "got the file notes.txt on the way"),
    ([*EXPERIMENT, "--csv", "x" * 300 + ".csv"], "a name in it is longer than 255 bytes"),
    (["map", "testbed", "--step", "0.1", "--out", "y" * 300], "File name too long"),
])
def test_an_unwritable_path_is_one_line_and_nothing_is_made(args, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("mine\n")
    before = tree(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert tree(tmp_path) == before and (tmp_path / "notes.txt").read_text() == "mine\n"


@pytest.mark.skipif(shutil.which("prlimit") is None, reason="prlimit (util-linux) is not installed")
def test_a_file_size_limit_leaves_no_truncated_file(tmp_path):
    """As a full disk: the CSV is written whole or not at all, and the refusal names it."""
    proc = subprocess.run(["prlimit", "--fsize=1000", sys.executable, "-m", "impulsekit", *EXPERIMENT, "--csv", "w.csv"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == ["impulsekit experiment: --csv w.csv: cannot write it: File too large (nothing written)"], lines
    assert os.listdir(tmp_path) == []


def test_standard_output_on_a_full_device_is_one_line(tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "impulsekit", "impulse", "human_arm", "--q", "0.3,1.2,0", "--json"], cwd=tmp_path,
                              stdout=full, stderr=subprocess.PIPE, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == ["impulsekit impulse: standard output: No space left on device"], proc.stderr
