"""One posture policy's human-arm analysis in a second process, while the caller runs the others.

The impulse-optimal policy's maps (an IPOPT solve per grid point) take longer than the other
policies together; :func:`submit_human` starts them in a spawned interpreter (a clean process:
nothing forked from the caller's threads) that loads the bundled models itself, so that both
cores work. The analysis is the same function on the same files: the numbers are those of the
sequential run, bit for bit. The child's progress messages come back with its result.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

log = logging.getLogger(__name__)


def usable_cores() -> int:
    """The cores this process may run on (``sched_getaffinity``, else ``os.cpu_count()``).

    Returns
    -------
    int
        At least 1.
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _human_job(policy: str, out: str | None, figures: bool, cfg: dict) -> tuple[dict, list[str]]:
    """Runs in the child: ``analyse_human`` of ``policy`` (with the dual arm), and its progress messages."""
    from impulsekit.model import load
    from impulsekit.studies.paper import DUAL_MODEL, HUMAN, analyse_human

    msgs: list[str] = []
    res = analyse_human(load(HUMAN["model"]), policy, Path(out) if out is not None else None, figures, msgs.append, cfg, dual=load(DUAL_MODEL))
    return res, msgs


class HumanJob:
    """A policy's :func:`~impulsekit.studies.paper.analyse_human` running in a spawned process.

    Parameters
    ----------
    policy : str
        The posture policy.
    out : pathlib.Path or None
        The output folder (the child writes its CSV files and figures there).
    figures : bool
        Draw the figures.
    cfg : dict
        The study's settings.
    """

    def __init__(self, policy: str, out: Path | None, figures: bool, cfg: dict):
        self.policy = policy
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
        self._future: Future = self._pool.submit(_human_job, policy, None if out is None else str(out), figures, dict(cfg))

    def result(self) -> tuple[dict, list[str]]:
        """Wait for the child.

        Returns
        -------
        (dict, list of str)
            The analysis (as ``analyse_human`` returns it) and the progress messages it sent.
        """
        try:
            return self._future.result()
        finally:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def cancel(self) -> None:
        """Stop the child (the caller failed or was interrupted)."""
        self._future.cancel()
        self._pool.shutdown(wait=False, cancel_futures=True)
        for p in list(getattr(self._pool, "_processes", {}).values()):  # a running task is not cancelled by shutdown
            if p.is_alive():
                p.terminate()


def submit_human(policy: str, out: Path | None, figures: bool, cfg: dict, workers: int) -> HumanJob | None:
    """Start ``policy``'s human-arm analysis in a second process, if ``workers`` > 1 and a process can be started.

    Parameters
    ----------
    policy : str
        The posture policy.
    out : pathlib.Path or None
        The output folder.
    figures : bool
        Draw the figures.
    cfg : dict
        The study's settings.
    workers : int
        Processes the study may use; 1 runs everything in the caller.

    Returns
    -------
    HumanJob or None
        The running job, or None (then the caller analyses the policy itself).
    """
    if workers < 2:
        return None
    try:
        return HumanJob(policy, out, figures, cfg)
    except OSError as e:  # no process could be started (a sandbox without semaphores, say)
        log.warning("paper: %s analysed in this process (%s)", policy, e)
        return None
