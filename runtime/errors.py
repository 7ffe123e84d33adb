"""Exception hierarchy shared by the modeling and runtime sides.

Every error a user can cause derives from :class:`ImpulsekitError`; the command line
turns these into one line per problem on stderr and exit status 2. Nothing here
imports sympy or casadi.
"""

from __future__ import annotations

from dataclasses import dataclass


class ImpulsekitError(Exception):
    """Base class of every error impulsekit raises on purpose."""

    def lines(self) -> list[str]:
        """The message as the lines the command line prints."""
        return [str(self)]


@dataclass(frozen=True)
class Problem:
    """One problem found in an input: where, what was expected, what was found."""

    source: str
    field: str
    expected: str
    got: str

    def __str__(self) -> str:
        return f"{self.source}: {self.field}: expected {self.expected}, got {self.got}"


class SpecError(ImpulsekitError):
    """A spec file (TOML or URDF) is invalid. Carries every problem found at once."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))

    def lines(self) -> list[str]:
        return [str(p) for p in self.problems]


class ArtifactError(ImpulsekitError):
    """A generated model directory is missing, unknown, stale or does not match its manifest."""


class InputError(ImpulsekitError, ValueError):
    """A runtime argument is invalid (wrong shape, non-finite, out of range)."""


class UnsupportedExpressionError(ImpulsekitError, TypeError):
    """The sympy -> casadi translator met a node it has no rule for."""


class UnreachableError(ImpulsekitError):
    """A contact point cannot be reached by the arm under the requested posture policy."""


class SingularPostureError(ImpulsekitError):
    """A quantity is undefined at a (kinematically or dynamically) singular posture."""
