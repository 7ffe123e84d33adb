"""What every benchmark script shares: the machine line of a report and the PASS/MISSED mark of a target.

Benchmarks run as scripts from this folder (``python bench/<script>.py``), so they import this
module as ``harness``. A report states the machine it was measured on (CPU model, cores,
kernel, the load average when the run began) because every figure here is a ratio measured
side by side on a shared, noisy machine.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path


def machine() -> str:
    """One line naming the CPU, its cores, the OS and the load average at the start of the run.

    Returns
    -------
    str
        For example ``"AMD EPYC, 2 cores, Linux 6.1.0, load average at start 0.31, 0.40, 0.52"``.
    """
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, load average at start {load}"


def mark(ok: bool) -> str:
    """``PASS`` or ``**MISSED**`` for a target in a report's table.

    Parameters
    ----------
    ok : bool
        Whether the target is met.

    Returns
    -------
    str
        The mark.
    """
    return "PASS" if ok else "**MISSED**"
