"""Batch evaluation of a casadi function through its zero-copy buffers: numpy in, numpy out.

The engine behind :meth:`impulsekit.model.Model.evaluate` for more than one case. A function
is mapped over ``CHUNK`` cases once (cached per function and chunk size), with casadi's
``"thread"`` parallelisation over the usable cores (the same per-case evaluation, so the same
numbers as a serial map), and fed case-major numpy arrays directly, without casadi DM
conversion.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from impulsekit.core.buffers import BufferedFunction

CHUNK = 8192
"""Postures per mapped casadi call in batch evaluation."""


MIN_CASES_PER_THREAD = 256
"""A mapped chunk gets one more thread per this many cases (a thread costs tens of microseconds)."""


class MappedBatches:
    """The mapped functions of one model, built on first use, and their evaluation.

    Parameters
    ----------
    threads : int, default 1
        Threads of a mapped call (casadi's ``"thread"`` map); 1 maps serially.
    """

    def __init__(self, threads: int = 1) -> None:
        self._maps: dict[tuple[str, int, int], BufferedFunction] = {}
        self.threads = max(1, int(threads))

    def threads_for(self, chunk: int) -> int:
        """Threads of a mapped call over ``chunk`` cases: one per ``MIN_CASES_PER_THREAD``, at most :attr:`threads`.

        Parameters
        ----------
        chunk : int
            Cases in one mapped call.

        Returns
        -------
        int
            At least 1.
        """
        return max(1, min(self.threads, chunk // MIN_CASES_PER_THREAD))

    def evaluate(self, name: str, f: ca.Function, args: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
        """Evaluate chunks of a mapped function through casadi's zero-copy buffers: numpy in, numpy out, no DM.

        Memory layout: a mapped input is the horizontal concatenation of ``chunk`` columns, i.e.
        case after case in memory, which is an (N, size) C-ordered array's own layout; a
        mapped r x c output likewise holds each case's r x c block (column-major) in turn.

        Parameters
        ----------
        name : str
            The function's name (the cache key).
        f : casadi.Function
            The function to map.
        args : dict of str to ndarray
            Each input as a (1 or rows, size) array, by name.
        rows : int
            Number of cases N.

        Returns
        -------
        dict of str to ndarray
            Each output as an (N, r, c) array.
        """
        chunk = min(CHUNK, rows)
        threads = self.threads_for(chunk)
        key = (name, chunk, threads)
        if key not in self._maps:
            self._maps[key] = BufferedFunction(f.map(chunk, "thread", threads) if threads > 1 else f.map(chunk, "serial"))
        fm = self._maps[key]
        names_in = [f.name_in(i) for i in range(f.n_in())]
        flat: list[np.ndarray] = []
        shared: list[bool] = []  # broadcast inputs: the same case in every slot of every chunk
        for nm in names_in:
            a = args[nm].T  # (cases, size)
            shared.append(a.shape[0] == 1)
            flat.append(np.ascontiguousarray(np.repeat(a, chunk, axis=0) if a.shape[0] == 1 else a).ravel())
        sizes = [f.size_in(i)[0] * f.size_in(i)[1] for i in range(f.n_in())]
        # outputs are written as their structural nonzeros only; scattered to dense below
        dims = [f.size_out(i) for i in range(f.n_out())]
        shapes = [(f.nnz_out(i), 1) for i in range(f.n_out())]
        results = [np.empty(rows * r * c) for r, c in shapes]
        scratch_in = [np.empty(chunk * s) for s in sizes]
        scratch_out = [np.empty(chunk * r * c) for r, c in shapes]
        for start in range(0, rows, chunk):
            stop = min(start + chunk, rows)
            full = stop - start == chunk
            keep = []
            for i, (x, sz) in enumerate(zip(flat, sizes)):
                if shared[i]:
                    part = x
                elif full:
                    part = x[start * sz : stop * sz]
                else:  # the last, partial chunk: pad with its last case
                    part = scratch_in[i]
                    part[: (stop - start) * sz] = x[start * sz : stop * sz]
                    part[(stop - start) * sz :] = np.tile(x[(stop - 1) * sz : stop * sz], chunk - (stop - start))
                keep.append(part)
            outs_now = [results[i][start * r * c : stop * r * c] if full else scratch_out[i] for i, (r, c) in enumerate(shapes)]
            fm.call_into(keep, outs_now)
            if not full:
                for i, (r, c) in enumerate(shapes):
                    results[i][start * r * c : stop * r * c] = scratch_out[i][: (stop - start) * r * c]
        out = {}
        for i, (r, c) in enumerate(dims):
            dense = np.zeros((rows, r * c))
            dense[:, f.sparsity_out(i).find()] = results[i].reshape(rows, -1)
            # case-major blocks, each r x c column-major
            out[f.name_out(i)] = dense.reshape(rows, c, r).transpose(0, 2, 1)
        return out

