"""Batch posture optimisations from a sweep file: models x regions x directions x materials x speeds.

A sweep file (TOML, see ``examples/sweep.toml``) lists the axes; every combination is a
*case*, named by a key hashed from everything its answer depends on (the case's parameters
and the model's spec hash). :func:`run_sweep` runs the cases in parallel -- local processes
by default, a Dask cluster when given a scheduler address -- and appends one JSON line per
finished case to the results file, flushed as it arrives. Running the same sweep again skips
every case whose key is already in the file, so an interrupted sweep resumes where it
stopped; a case whose parameters changed gets a new key and runs again. A CSV table of all
results is written at the end.

Neighbouring cases (same model and constraint structure, consecutive directions and
materials) go to a worker together as a *chunk* of fixed size, solved in order: the first
case of a chunk from ``starts`` Halton seeds, each following one from the distinct local
optima of the case before plus ``warm_starts`` fresh seeds. Chunks do not depend on the
number of workers, so the answers do not either.

Modules: ``sweepfile`` (the file format and its validation), ``cases`` (the cases, their keys
and chunks), ``worker`` (solving a chunk), ``run`` (running locally or on Dask, with resume),
``results`` (the results file and table).
"""

from impulsekit.core.errors import SweepError
from impulsekit.sweep.cases import DEFAULT_CHUNK, MAX_CASES, Sweep, case_constraints, case_key, chunks
from impulsekit.sweep.results import read_results, write_table
from impulsekit.sweep.run import SweepSummary, run_sweep
from impulsekit.sweep.sweepfile import load_sweep
from impulsekit.sweep.worker import run_case, run_chunk

__all__ = [
    "DEFAULT_CHUNK", "MAX_CASES", "Sweep", "SweepError", "SweepSummary", "case_constraints", "case_key", "chunks", "load_sweep", "read_results",
    "run_case", "run_chunk", "run_sweep", "write_table",
]
