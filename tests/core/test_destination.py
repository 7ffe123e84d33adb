"""Every path a command writes goes through one check: never an input of the run, never a file
impulsekit did not write (proven by the folder's record, not guessed from a name)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from impulsekit.cli import main
from impulsekit.core.destination import RECORD, check_output, record_outputs, written_by_us
from impulsekit.core.errors import OutputError

ROOT = Path(__file__).resolve().parents[2]
FORCES = ROOT / "examples" / "data" / "testbed_soft_optimal.csv"
TINY = ('name = "tiny"\nmaterials = ["soft"]\nspeeds = [0.6]\nrestitution = 0.0\ndirections = [[1, 0]]\nstarts = 1\nwarm_starts = 0\n'
        'chunk = 1\n\n[[model]]\nname = "human_arm"\n\n[[region]]\nname = "p"\npoint = [0.5, -0.3]\n')


def run(capsys, *args) -> tuple[int, str]:
    code = main([*map(str, args)])
    err = capsys.readouterr().err
    return code, err


def tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file() and not p.is_symlink()}


def test_the_check_refuses_inputs_links_directories_foreign_and_changed_files(tmp_path):
    mine = tmp_path / "out.csv"
    assert check_output(mine, "--csv") == mine  # a new file
    mine.write_text("a,b\n")
    with pytest.raises(OutputError, match=r"^--csv .*out.csv: not replaced: it holds a file impulsekit did not write"):
        check_output(mine, "--csv")
    record_outputs([mine])
    assert written_by_us(mine) and check_output(mine, "--csv") == mine  # its own output: replaced on the next run
    mine.write_text("a,b\n1,2\n")  # changed since: the user's now
    with pytest.raises(OutputError, match="changed since"):
        check_output(mine, "--csv")
    inp = tmp_path / "rec.csv"
    inp.write_text("t,f\n")
    record_outputs([inp])  # even a file of ours is never overwritten while it is an input of the run
    with pytest.raises(OutputError, match=r"it is an input of this run"):
        check_output(inp, "--csv", inputs=[inp])
    with pytest.raises(OutputError, match=r"it is an input of this run"):
        check_output(tmp_path / "sub" / ".." / "rec.csv", "--csv", inputs=[inp])
    link = tmp_path / "link.csv"
    link.symlink_to(inp)
    with pytest.raises(OutputError, match=r"it is an input of this run"):
        check_output(link, "--csv", inputs=[inp])
    with pytest.raises(OutputError, match=r"symbolic link"):
        check_output(link, "--csv")
    with pytest.raises(OutputError, match=r"got the directory"):
        check_output(tmp_path, "--plot")
    with pytest.raises(OutputError, match=r"got the file .*rec.csv on the way"):
        check_output(inp / "sub" / "x.png", "--plot")
    with pytest.raises(OutputError, match=r"longer than 255 bytes"):
        check_output(tmp_path / ("x" * 300 + ".csv"), "--csv")
    # a record that lies about a file (another sha256) proves nothing
    rec = json.loads((tmp_path / RECORD).read_text())
    rec["files"]["out.csv"] = "0" * 64
    (tmp_path / RECORD).write_text(json.dumps(rec))
    assert not written_by_us(mine)


def test_experiment_never_overwrites_its_measurement_or_a_users_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rec = tmp_path / "rec.csv"
    rec.write_bytes(FORCES.read_bytes())
    base = ["experiment", "testbed", rec, "--stroke", "y=-0.25", "--mass", "soft"]
    (tmp_path / "link.csv").symlink_to(rec)
    (tmp_path / "notes.csv").write_text("my notes\n")
    before = tree(tmp_path)
    for target, msg in [(rec, "it is an input of this run"), (tmp_path / "link.csv", "it is an input of this run"),
                        (tmp_path / "notes.csv", "impulsekit did not write")]:
        code, err = run(capsys, *base, "--csv", target)
        assert code == 2 and msg in err and len(err.strip().splitlines()) == 1, err
    code, err = run(capsys, *base, "--plot", rec)
    assert code == 2 and "it is an input of this run" in err
    assert tree(tmp_path) == before
    # its own output is replaced on the next run, and only while unchanged
    assert run(capsys, *base, "--csv", "w.csv")[0] == 0
    first = (tmp_path / "w.csv").read_bytes()
    assert run(capsys, *base, "--csv", "w.csv")[0] == 0 and (tmp_path / "w.csv").read_bytes() == first
    (tmp_path / "w.csv").write_text("edited\n")
    code, err = run(capsys, *base, "--csv", "w.csv")
    assert code == 2 and "changed since" in err and (tmp_path / "w.csv").read_text() == "edited\n"


def test_a_sweep_files_output_goes_through_the_same_check(tmp_path, capsys):
    work = tmp_path / "work"
    work.mkdir()
    (tmp_path / "data.csv").write_text("the user's table\n")
    s = work / "s.toml"
    s.write_text('output = "../data.jsonl"\n' + TINY)  # its table would be ../data.csv, the user's
    before = tree(tmp_path)
    code, err = run(capsys, "sweep", s, "--workers", "1", "--no-progress")
    assert code == 2 and "data.csv: not replaced" in err and "(its table)" in err, err
    assert tree(tmp_path) == before
    s.write_text('output = "s.toml"\n' + TINY)  # the results file is the sweep file itself
    before = tree(tmp_path)
    code, err = run(capsys, "sweep", s, "--workers", "1", "--no-progress")
    assert code == 2 and "it is an input of this run" in err, err
    assert tree(tmp_path) == before
    (work / "notes.jsonl").write_text("not a results file\n")  # a user's file is never appended to
    s.write_text('output = "notes.jsonl"\n' + TINY)
    code, err = run(capsys, "sweep", s, "--workers", "1", "--no-progress")
    assert code == 2 and "notes.jsonl: not replaced" in err and (work / "notes.jsonl").read_text() == "not a results file\n"
    # its own results resume, and its own table is rewritten
    s.write_text('output = "r.jsonl"\n' + TINY)
    assert run(capsys, "sweep", s, "--workers", "1", "--no-progress")[0] == 0
    assert run(capsys, "sweep", s, "--workers", "1", "--no-progress")[0] == 0
    assert written_by_us(work / "r.csv") and os.path.getsize(work / "r.jsonl") > 0
