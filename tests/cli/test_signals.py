"""SIGTERM and Ctrl-C end every process a command started, leave what it was writing as it was,
and print one line; ``paper --out`` replaces only a folder of its own making."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from impulsekit.cli import main


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}").exists() and "Z" not in Path(f"/proc/{pid}/stat").read_text().split()[2]


def _as_from_a_terminal() -> None:
    """A command started at a terminal gets SIGINT's default disposition, unblocked; a test runner
    started as a background job (``cmd &`` in a script) passes SIGINT ignored to what it starts,
    which would then rightly ignore the Ctrl-C this test sends."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@pytest.mark.parametrize("sig, status, line, early", [
    (signal.SIGTERM, 143, "terminated (SIGTERM)", False), (signal.SIGINT, 130, "interrupted", False),
    # Ctrl-C while the spawned worker still imports: it died of a KeyboardInterrupt and paper reported a broken pool
    # (5 of 6 runs), now the worker holds SIGINT blocked until it ignores it
    (signal.SIGINT, 130, "interrupted", True),
], ids=["SIGTERM", "SIGINT", "SIGINT-while-the-worker-starts"])
def test_a_signal_stops_paper_and_its_second_process_and_writes_nothing(tmp_path, sig, status, line, early):
    proc = subprocess.Popen([sys.executable, "-m", "impulsekit", "paper", "--step", "0.1", "--out", "p"], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_as_from_a_terminal)
    try:
        t0 = time.monotonic()
        kids: list[int] = []
        while time.monotonic() - t0 < 60 and proc.poll() is None:
            kids = _children(proc.pid)
            if len(kids) >= (1 if early else 2):  # the spawned worker and multiprocessing's resource tracker: the worker runs
                break
            time.sleep(0.01 if early else 0.05)
        assert len(kids) >= (1 if early else 2), "the second process never started"
        time.sleep(0.0 if early else 0.5)
        os.killpg(proc.pid, sig) if sig == signal.SIGINT else proc.send_signal(sig)  # Ctrl-C reaches the whole group
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == status, err
    assert line in err.strip().splitlines()[-1], err
    assert "Traceback" not in err, err
    deadline = time.monotonic() + 10
    while any(_alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(k) for k in kids), "a process the command started outlived it"
    assert sorted(os.listdir(tmp_path)) == [], os.listdir(tmp_path)  # no p/, no staging folder


def test_paper_replaces_only_a_folder_of_its_own(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "p").mkdir()
    (tmp_path / "p" / "thesis.tex").write_text("mine\n")
    assert main(["paper", "--step", "0.1", "--out", "p"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["impulsekit paper: --out p: not replaced: it holds thesis.tex, which impulsekit did not write (or which changed since); "
                   "choose a new folder"], err
    assert sorted(os.listdir(tmp_path / "p")) == ["thesis.tex"]
