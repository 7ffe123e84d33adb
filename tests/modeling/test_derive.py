"""What derive may write and what it must leave alone (issue 11, defects 1, 5, 7, 9).

* derive replaces only a derived model's folder; a user's files, a folder of models, a file,
  ``.``, a path through a file are refused with one line and exit 2, and left untouched;
* a full disk, a live second writer, a contact point no joint can move: one line, exit 2;
* a killed derive (SIGKILL at seeded random moments, and inside the rename window through the
  test-only ``IMPULSEKIT_TEST_SWAP_PAUSE`` hook) leaves the old model or the new one, never half;
  the next load or derive settles what it left (:mod:`impulsekit.core.atomic`);
* ``--max-joints`` refuses a large model before anything is derived; progress goes to stderr on
  a terminal or with --verbose, never with --quiet.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import os
import random
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

import impulsekit as ik
from impulsekit.cli import main
from impulsekit.core import atomic
from impulsekit.core.errors import ArtifactError, OutputError, SpecError

ROOT = Path(__file__).resolve().parents[2]
TESTBED = ROOT / "modeling" / "specs" / "testbed.toml"


def snapshot(folder: Path) -> dict[str, str]:
    """Every entry below ``folder`` (hidden ones too) with the sha256 of each file's bytes."""
    out = {}
    for p in sorted(folder.rglob("*")):
        out[p.relative_to(folder).as_posix()] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def hidden(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


def cli(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(["derive", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture(scope="module")
def specs(tmp_path_factory) -> tuple[Path, Path]:
    """Two specs of one model name that derive to different models (old, new)."""
    d = tmp_path_factory.mktemp("specs")
    old, new = d / "old.toml", d / "new.toml"
    text = TESTBED.read_text()
    old.write_text(text)
    assert "mass = 2.159" in text
    new.write_text(text.replace("mass = 2.159", "mass = 2.5"))
    return old, new


def spec_hash(spec: Path) -> str:
    from impulsekit.modeling.spec import load_spec

    return load_spec(spec).spec_hash()


def loaded_hash(folder: Path) -> str:
    """The spec hash of the model in ``folder``, after a full verified load."""
    m = ik.load(folder)
    assert m.name == "testbed"
    return json.loads((folder / "manifest.json").read_text())["spec_sha256"]


def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


# ----------------------------------------------------------------------------- defect 1: refused folders


def test_a_folder_with_the_users_files_is_refused_and_untouched(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "thesis"
    (out / "sub").mkdir(parents=True)
    (out / "thesis.txt").write_text("two years of work")
    (out / "sub" / "data.csv").write_text("1,2\n")
    before = snapshot(out)
    rc, stdout, err = cli(capsys, str(TESTBED), "--out", str(out), "--quiet")
    assert rc == 2 and stdout == ""
    line = one_line(err)
    assert f"{out}: not replaced" in line and "no manifest.json" in line and "thesis.txt" in line
    assert snapshot(out) == before
    assert hidden(tmp_path) == []


def test_a_folder_of_models_is_refused_and_its_models_kept(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    models = tmp_path / "models"
    assert cli(capsys, str(TESTBED), "--out", str(models / "a"), "--quiet")[0] == 0
    before = snapshot(models)
    rc, _, err = cli(capsys, str(TESTBED), "--out", str(models), "--quiet")
    assert rc == 2 and "it holds a/ and no manifest.json" in one_line(err)
    assert snapshot(models) == before
    ik.load(models / "a")


def test_a_model_folder_with_an_added_file_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "m"
    assert cli(capsys, str(TESTBED), "--out", str(out), "--quiet")[0] == 0
    (out / "c" / "my_controller.c").write_text("int main(void) { return 0; }\n")
    before = snapshot(out)
    rc, _, err = cli(capsys, str(TESTBED), "--out", str(out), "--quiet")
    assert rc == 2 and "it holds c/my_controller.c, which its manifest.json does not list" in one_line(err)
    assert snapshot(out) == before
    (out / "c" / "my_controller.c").unlink()
    (out / "manifest.json.bak").mkdir()  # a directory where a file would be: not listed either
    rc, _, err = cli(capsys, str(TESTBED), "--out", str(out), "--quiet")
    assert rc == 2 and "manifest.json.bak/" in one_line(err)


def test_a_derived_model_folder_is_replaced_whole(tmp_path, capsys, monkeypatch, specs):
    monkeypatch.chdir(tmp_path)
    old, new = specs
    out = tmp_path / "m"
    assert cli(capsys, str(old), "--out", str(out), "--quiet")[0] == 0
    assert loaded_hash(out) == spec_hash(old)
    assert cli(capsys, str(new), "--out", str(out), "--quiet")[0] == 0
    assert loaded_hash(out) == spec_hash(new)
    assert hidden(tmp_path) == []
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli(capsys, str(old), "--out", str(empty), "--quiet")[0] == 0  # an empty folder is fine too
    ik.load(empty)


@pytest.mark.parametrize(
    "out, message",
    [
        ("notes.txt", "notes.txt: expected a folder, got a file (not replaced)"),
        (".", ".: expected a folder of its own to write into, got the current folder"),
        ("..", "..: expected a folder of its own to write into, got a folder above the current one"),
        ("notes.txt/m", "notes.txt/m: expected a folder path, got the file notes.txt on the way"),
        ("broken", "broken: not replaced: its manifest.json cannot be read as a derived model's (IsADirectoryError)"),
        ("link", "link: expected a folder, got a symbolic link (not replaced)"),
    ],
)
def test_unusable_destinations_give_one_line(tmp_path, capsys, monkeypatch, out, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "broken" / "manifest.json").mkdir(parents=True)  # a directory as the output file
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "elsewhere")
    before = snapshot(tmp_path)
    rc, stdout, err = cli(capsys, str(TESTBED), "--out", out, "--quiet")
    assert rc == 2 and stdout == ""
    assert message in one_line(err)
    assert snapshot(tmp_path) == before  # nothing written, nothing hidden beside it


# ----------------------------------------------------------------------------- defect 5: failures while writing


def test_disk_full_during_derive_is_one_line_and_keeps_the_old_model(tmp_path, capsys, monkeypatch, specs):
    monkeypatch.chdir(tmp_path)
    old, new = specs
    out = tmp_path / "m"
    assert cli(capsys, str(old), "--out", str(out), "--quiet")[0] == 0
    before = snapshot(out)
    real = Path.write_text

    def full(self, *a, **k):
        if self.name == "manifest.json":  # the last file written
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full)
    rc, _, err = cli(capsys, str(new), "--out", str(out), "--quiet")
    monkeypatch.undo()
    assert rc == 2
    assert "m: cannot write it: No space left on device (the previous folder is untouched)" in one_line(err)
    assert snapshot(out) == before and hidden(tmp_path) == []
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OutputError, match="No space left on device"):  # typed from the library as well
        derive(load_spec(new), tmp_path / "fresh")
    assert not (tmp_path / "fresh").exists() and hidden(tmp_path) == []


def test_a_second_writer_is_refused_while_the_first_is_live(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "m"
    writer = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        staging = _writer_leftover(tmp_path, "m", "new", writer.pid, "abcd1234abcd1234")  # what a live derive's fill looks like
        rc, _, err = cli(capsys, str(TESTBED), "--out", str(out), "--quiet")
        assert rc == 2
        assert f"m: another process (pid {writer.pid}) is writing it; try again when it has finished" in one_line(err)
        assert staging.is_dir() and not out.exists()
    finally:
        writer.kill()
        writer.wait()
    assert cli(capsys, str(TESTBED), "--out", str(out), "--quiet")[0] == 0  # now dead: its leftover is cleaned
    assert hidden(tmp_path) == []


def test_two_derives_into_one_folder_at_once(tmp_path, specs):
    """Started together: each ends in success or one line and exit 2; the folder holds one of them."""
    import impulsekit.modeling.derive  # noqa: F401  (imported here once, not by each child)

    old, new = specs
    procs = [_Forked(s, tmp_path, pause=0.3, stderr=tmp_path.parent / f"{tmp_path.name}.err{i}") for i, s in enumerate((old, new))]
    results = []
    for i, p in enumerate(procs):
        while p.poll() is None:
            time.sleep(0.01)
        results.append((os.waitstatus_to_exitcode(p.status), (tmp_path.parent / f"{tmp_path.name}.err{i}").read_text()))
    for rc, err in results:
        assert rc == 0 or (rc == 2 and "another process" in one_line(err)), err
    assert any(rc == 0 for rc, _ in results)
    assert loaded_hash(tmp_path / "m") in {spec_hash(old), spec_hash(new)}
    assert hidden(tmp_path) == []


def test_contact_point_no_joint_moves_is_a_spec_error(tmp_path, capsys):
    spec = tmp_path / "axis.toml"
    text = TESTBED.read_text()
    spec.write_text(text.replace('link = "link3"\nxyz = [0.3, 0, 0]', 'link = "link1"\nxyz = [0, 0, 0]'))
    assert spec.read_text() != text
    rc, _, err = cli(capsys, str(spec), "--out", str(tmp_path / "m"), "--quiet")
    assert rc == 2
    line = one_line(err)
    assert f"{spec}: contact.xyz: expected a contact point the joints can move" in line and "arm/link1" in line
    assert not (tmp_path / "m").exists() and hidden(tmp_path) == []


# ----------------------------------------------------------------------------- defect 9: size limit and progress


def test_max_joints_refuses_a_long_chain_up_front(tmp_path, capsys):
    from impulsekit.modeling.derive import DEFAULT_MAX_JOINTS, derive
    from impulsekit.modeling.spec import load_spec
    from tests.support.randomarms import planar_arm

    assert DEFAULT_MAX_JOINTS == 40
    n = DEFAULT_MAX_JOINTS + 20
    spec = planar_arm(3, n=n).toml_path()
    t0 = time.perf_counter()
    rc, _, err = cli(capsys, str(spec), "--out", str(tmp_path / "m"))
    assert rc == 2 and time.perf_counter() - t0 < 10  # refused before any sympy work (that takes minutes)
    line = one_line(err)
    assert f"joints: expected at most {DEFAULT_MAX_JOINTS} joints" in line and "raise the limit with --max-joints N" in line and f"got {n}" in line
    assert not (tmp_path / "m").exists()
    rc, _, err = cli(capsys, str(TESTBED), "--out", str(tmp_path / "m"), "--max-joints", "2")
    assert rc == 2 and "expected at most 2 joints" in one_line(err) and "got 3" in err
    assert cli(capsys, str(TESTBED), "--out", str(tmp_path / "m"), "--max-joints", "-1")[0] == 2
    with pytest.raises(SpecError, match=f"expected at most {DEFAULT_MAX_JOINTS} joints"):
        derive(load_spec(spec), tmp_path / "m")
    assert not (tmp_path / "m").exists()


def _functions_of(model_dir) -> dict:
    import json

    return json.loads((model_dir / "manifest.json").read_text())["functions"]


def test_progress_only_on_a_terminal_or_with_verbose(tmp_path, capsys, monkeypatch):
    rc, _, err = cli(capsys, str(TESTBED), "--out", str(tmp_path / "q"), "--quiet")
    assert rc == 0 and err == ""
    rc, _, err = cli(capsys, str(TESTBED), "--out", str(tmp_path / "p"))  # stderr not a terminal: the size line only
    assert rc == 0 and one_line(err) == ("testbed: 3 joints, 3 bodies with mass, planar, serial; "
                                         "expect seconds (stages: kinematics, dynamics, translation, functions, files)")
    import logging

    monkeypatch.setattr(logging, "basicConfig", lambda **kw: None)  # --verbose also configures logging: not in-process
    rc, _, err = cli(capsys, str(TESTBED), "--out", str(tmp_path / "v"), "--verbose")
    assert rc == 0
    for stage in ("kinematics: body 1/3: arm/link1", "kinematics: body 3/3: arm/link3", "dynamics: body 2/3: arm/link2",
                  "translation", "casadi function impulse", f"files: {len(_functions_of(tmp_path / 'v'))} functions"):
        assert f"testbed: {stage}" in err, err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_rewrites_one_line_on_a_terminal(tmp_path, monkeypatch):
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert main(["derive", str(TESTBED), "--out", str(tmp_path / "m")]) == 0
    text = term.getvalue()
    assert text.startswith("testbed: 3 joints, 3 bodies with mass")
    assert "] testbed: kinematics: body 1/3" in text and "] testbed: dynamics: body 3/3" in text
    assert text.count("\r[") >= 10 and text.count("\n") == 1  # one line rewritten in place, not a scroll of lines
    assert text.endswith("\r")  # and cleared before the summary goes to stdout


# ----------------------------------------------------------------------------- defect 7: recovery of what a killed writer left


def _writer_leftover(parent: Path, name: str, role: str, pid: int, token: str = "0123456789abcdef", marker: dict | None = None) -> Path:
    """A folder as a writer ``pid`` leaves it: ``.NAME.ROLE.PID.TOKEN`` holding its marker."""
    path = parent / f".{name}.{role}.{pid}.{token}"
    path.mkdir()
    doc = {"writer": "impulsekit", "role": role, "pid": pid, "token": token} if marker is None else marker
    (path / atomic.MARKER).write_text(json.dumps(doc))
    return path


def test_recover_rolls_back_or_finishes_a_dead_writers_swap(tmp_path):
    pid = dead_pid()
    out = tmp_path / "m"
    old = _writer_leftover(tmp_path, "m", "old", pid)  # killed between the renames: no m, the old model aside
    (old / "manifest.json").write_text("old")
    _writer_leftover(tmp_path, "m", "new", pid, "fedcba9876543210")  # and its unfinished fill
    assert atomic.recover(out)
    assert (out / "manifest.json").read_text() == "old" and hidden(tmp_path) == []
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json"]  # the marker went with the roll-back
    _writer_leftover(tmp_path, "m", "old", pid)  # killed while removing the old folder: the swap had finished
    assert atomic.recover(out)
    assert (out / "manifest.json").read_text() == "old" and hidden(tmp_path) == []
    live = _writer_leftover(tmp_path, "m", "new", os.getppid())  # a live process's: never touched
    assert not atomic.recover(out) and live.is_dir()
    # killed after marking m, before moving it aside: the stray marker is the writer's, and goes
    (out / atomic.MARKER).write_text(json.dumps({"writer": "impulsekit", "role": "old", "pid": pid, "token": "0" * 16}))
    assert atomic.recover(out) and sorted(p.name for p in out.iterdir()) == ["manifest.json"]


@pytest.mark.parametrize("case", ["by name alone", "no marker", "another token", "another pid", "marker is a link", "a file",
                                  "hand-made old name"])
def test_recover_leaves_what_it_cannot_prove_it_made(tmp_path, case):
    """Shaped like a dead writer's leftover but not proven one by its marker: never removed, never
    renamed, whether DIR exists or not (a user's ``.results.old.2019`` stays where it is)."""
    pid = dead_pid()
    out = tmp_path / "m"
    if case == "by name alone":
        path = tmp_path / f".m.old.{pid}.0123456789abcdef"
        path.mkdir()
        (path / "photo.jpg").write_text("mine")
    elif case == "no marker":
        path = _writer_leftover(tmp_path, "m", "new", pid)
        (path / atomic.MARKER).unlink()
    elif case == "another token":
        path = _writer_leftover(tmp_path, "m", "old", pid, marker={"writer": "impulsekit", "role": "old", "pid": pid, "token": "f" * 16})
    elif case == "another pid":
        path = _writer_leftover(tmp_path, "m", "old", pid, marker={"writer": "impulsekit", "role": "old", "pid": pid + 1, "token": "0123456789abcdef"})
    elif case == "marker is a link":
        path = tmp_path / f".m.old.{pid}.0123456789abcdef"
        path.mkdir()
        real = tmp_path / "elsewhere.json"
        real.write_text(json.dumps({"writer": "impulsekit", "role": "old", "pid": pid, "token": "0123456789abcdef"}))
        (path / atomic.MARKER).symlink_to(real)
    elif case == "a file":
        path = tmp_path / f".m.old.{pid}.0123456789abcdef"
        path.write_text("a user's file")
    else:
        path = tmp_path / ".m.old.2019"
        path.mkdir()
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    assert not atomic.recover(out)
    assert atomic.interrupted(out) is None
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == before and not out.exists()


def test_reading_commands_never_settle_what_a_writer_left(tmp_path, monkeypatch, capsys):
    """Loading (the API and every read-only command) reports a model hidden by a killed swap and
    moves nothing; a user's look-alike folders beside a model are never touched."""
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    out = tmp_path / "testbed"
    derive(load_spec(TESTBED), out)
    token, pid = "0123456789abcdef", dead_pid()
    (out / atomic.MARKER).write_text(json.dumps({"writer": "impulsekit", "role": "old", "pid": pid, "token": token}))
    aside = tmp_path / f".testbed.old.{pid}.{token}"
    out.rename(aside)
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    with pytest.raises(ArtifactError, match=r"killed while replacing it, and the previous model is in .*\.testbed\.old\."):
        ik.load(out)
    monkeypatch.chdir(tmp_path)
    assert main(["impulse", "./testbed", "--q", "0.3,1"]) == 2  # a path: a bare name is a model on the search path
    assert "killed while replacing it" in capsys.readouterr().err
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == before
    # the next derive into it puts the previous model back, then replaces it
    derive(load_spec(TESTBED), out)
    assert ik.load(out).name == "testbed" and hidden(tmp_path) == [] and not (out / atomic.MARKER).exists()
    # a user's folders named like leftovers, beside a model and beside no model: read commands leave them
    mine = [tmp_path / ".results.old.2019", tmp_path / "generated" / ".human_arm.new.2019.mine", tmp_path / ".photos.old.2019"]
    for m in mine:
        m.mkdir(parents=True)
        (m / "keep.txt").write_text("mine")
    (tmp_path / "results").mkdir()
    assert main(["impulse", "results", "--q", "0.3,1"]) == 2
    assert main(["impulse", "human_arm", "--q", "0.3,1.2,-0.2"]) == 0
    assert main(["impulse", "photos", "--q", "0.3,1"]) == 2
    capsys.readouterr()
    assert all((m / "keep.txt").read_text() == "mine" for m in mine) and not (tmp_path / "photos").exists()


class _Forked:
    """``impulsekit derive SPEC --out m --quiet`` in a forked child of this (already imported)
    process: the same code path as the installed command, without its second of start-up."""

    def __init__(self, spec: Path, cwd: Path, pause: float | None = None, stderr: Path | None = None):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # Python >= 3.12 frowns on fork with threads
            self.pid = os.fork()
        if self.pid == 0:  # the child: never returns into pytest
            rc = 1
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, 1)
                os.dup2(os.open(stderr, os.O_WRONLY | os.O_CREAT | os.O_TRUNC) if stderr else devnull, 2)
                sys.stderr = os.fdopen(2, "w")  # pytest's capture replaced the object; the command prints to it
                os.chdir(cwd)
                if pause is not None:
                    os.environ[atomic.SWAP_PAUSE_ENV] = str(pause)
                rc = main(["derive", str(spec), "--out", "m", "--quiet"])
            finally:
                sys.stderr.flush()  # os._exit flushes nothing
                os._exit(rc)
        self.status = None

    def poll(self):
        if self.status is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.status = status
        return self.status

    def kill(self) -> None:
        os.kill(self.pid, signal.SIGKILL)
        if self.status is None:
            os.waitpid(self.pid, 0)


def _wait_for(cwd: Path, prefix: str, proc: _Forked, timeout: float = 30) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and proc.poll() is None:
        if any(n.startswith(prefix) for n in os.listdir(cwd)):
            return True
        time.sleep(0.002)
    return False


def test_sigkill_at_random_moments_leaves_the_old_model_or_the_new_one(tmp_path, specs):
    """SIGKILL a derive replacing a model, at seeded moments: while it derives, while it fills
    its staging folder, and inside the rename window. Afterwards the folder (as a load reads it,
    or once settled by the next derive) verifies as the old model or the new one."""
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    old, new = specs
    h_old, h_new = spec_hash(old), spec_hash(new)
    out = tmp_path / "m"
    derive(load_spec(old), out)
    rng = random.Random(11)
    plan = ["window", "filling", "anywhere", "window", "anywhere", "filling"]
    outcomes, to_swap = [], 1.0
    for i, when in enumerate(plan):
        before = loaded_hash(out)
        t0 = time.monotonic()
        proc = _Forked(new if before == h_old else old, tmp_path, pause=30 if when == "window" else None)
        if when == "window":  # the test hook holds the writer between its two renames
            assert _wait_for(tmp_path, ".m.old.", proc), "the writer never reached its swap"
            to_swap = time.monotonic() - t0
        elif when == "filling":
            _wait_for(tmp_path, ".m.new.", proc)
            time.sleep(rng.uniform(0, 0.05))
        else:  # anywhere from start-up to the swap, as measured on the first run
            time.sleep(rng.uniform(0, 0.9 * to_swap))
        proc.kill()
        raw = os.path.isdir(out)
        leftovers = hidden(tmp_path)
        if when == "window":
            assert not raw and any(n.startswith(f".m.old.{proc.pid}.") for n in leftovers)  # the killed moment is the one wanted
        if i % 2 == 0 and raw:  # a load reads what is there (it settles nothing)
            after = loaded_hash(out)
        else:  # settled by the next derive, which then replaces it
            after = None
            derive(load_spec(old if before == h_old else new), out)
            assert loaded_hash(out) == before
        assert after in {None, h_old, h_new}
        if when == "window":
            assert after in {None, before}  # rolled back: the new one was never in place
        # what the writer just killed left (its fill, or the old model it had swapped out but not
        # yet removed) may remain until the next derive, but nothing of an earlier writer ever does
        assert all(n.startswith((f".m.new.{proc.pid}.", f".m.old.{proc.pid}.")) for n in hidden(tmp_path)), hidden(tmp_path)
        outcomes.append((when, "missing" if not raw else "present", after == before if after else "re-derived"))
    derive(load_spec(old), out)
    assert hidden(tmp_path) == [] and loaded_hash(out) == h_old
    assert sum(o[1] == "missing" for o in outcomes) >= 2  # the rename window was hit (twice)
    print("kill outcomes:", outcomes)


def test_an_interrupt_inside_the_rename_window_puts_the_old_model_back_at_once(tmp_path, monkeypatch, specs):
    from impulsekit.modeling.derive import derive
    from impulsekit.modeling.spec import load_spec

    old, new = specs
    out = tmp_path / "m"
    derive(load_spec(old), out)
    before = snapshot(out)

    def interrupted(seconds):
        assert not out.exists()  # inside the window: the old model is aside
        raise KeyboardInterrupt

    monkeypatch.setenv(atomic.SWAP_PAUSE_ENV, "1")
    monkeypatch.setattr(atomic.time, "sleep", interrupted)
    with pytest.raises(KeyboardInterrupt):
        derive(load_spec(new), out)
    assert snapshot(out) == before and hidden(tmp_path) == []
