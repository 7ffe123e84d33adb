"""The lowest layer: errors, artifact reading, JSON, Halton points, numeric helpers.

Imported by both the modeling and the evaluation side; imports neither (only the standard
library, numpy and casadi).
"""
