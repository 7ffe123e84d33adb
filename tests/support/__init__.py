"""Helpers shared by the tests (and the benchmarks): reference arms, robot chains, independent formulations."""
