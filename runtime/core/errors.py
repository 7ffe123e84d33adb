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
        """The message as the lines the command line prints.

        Returns
        -------
        list of str
            One line per problem, without trailing newlines.
        """
        return [str(self)]


@dataclass(frozen=True)
class Problem:
    """One problem found in an input: where, what was expected, what was found.

    Printed as ``"{source}: {field}: expected {expected}, got {got}"``.

    Parameters
    ----------
    source : str
        The input's name, usually its file path.
    field : str
        The field that is wrong (e.g. ``chain[0].link[2].joint.axis``).
    expected : str
        What the field should hold.
    got : str
        What it holds.
    """

    source: str
    field: str
    expected: str
    got: str

    def __str__(self) -> str:
        return f"{self.source}: {self.field}: expected {self.expected}, got {self.got}"


class ProblemsError(ImpulsekitError):
    """An input file is invalid; carries every problem found at once, one line each.

    Parameters
    ----------
    problems : list of Problem
        Every problem found, in the order found; kept as ``problems``.
    """

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))

    def lines(self) -> list[str]:
        """One line per problem, as the command line prints them.

        Returns
        -------
        list of str
            ``str(p)`` for each problem ``p``.
        """
        return [str(p) for p in self.problems]


class SpecError(ProblemsError):
    """A spec file (TOML or URDF) is invalid. Carries every problem found at once."""


class ArtifactError(ImpulsekitError):
    """A generated model directory is missing, unknown, stale or does not match its manifest."""


class FunctionNotDerivedError(ArtifactError):
    """The model was derived without the function asked for (its manifest's ``omitted_functions`` says why and how to derive it)."""


class InputError(ImpulsekitError, ValueError):
    """A runtime argument is invalid (wrong shape, non-finite, out of range)."""


class ModelNotParametricError(InputError):
    """A design or sensitivity asked of a model without parameters (its spec has no ``[parameters]`` table)."""


class JointLimitError(InputError):
    """A posture puts a joint outside its limits (opt out: ``check_limits=False``, ``--ignore-limits``)."""


class UnsupportedExpressionError(ImpulsekitError, TypeError):
    """The sympy -> casadi translator met a node it has no rule for."""


class UnreachableError(ImpulsekitError):
    """A contact point cannot be reached by the arm under the requested posture policy."""


class SingularPostureError(ImpulsekitError):
    """A quantity is undefined at a (kinematically or dynamically) singular posture."""


class AssemblyError(ImpulsekitError):
    """The closure cannot be assembled for the given independent joints (or is singular there)."""


class OptimizationError(ImpulsekitError):
    """An optimisation ended without an answer; ``result`` holds what was found.

    Parameters
    ----------
    message : str
        What went wrong.
    result : object, optional
        The best result the optimiser reached (e.g. a posture result), or None.
    """

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class InfeasibleError(OptimizationError):
    """No posture satisfies the constraints (from every start)."""


class UnboundedImpulseError(OptimizationError):
    """Against a rigid wall the arm reaches a posture singular along n: F_imp has no finite maximum."""


class ForceDataError(ImpulsekitError, ValueError):
    """A force data file cannot be read.

    The message names the file and, where it applies, the row (numbered as the file's
    lines, 1-based, as a spreadsheet shows them) and the column.

    Parameters
    ----------
    source : str or path-like
        The file (kept as ``source``, a str).
    problem : str
        What is wrong.
    row : int, optional
        The file line (1-based) where it is wrong.
    column : str, optional
        The column name where it is wrong.
    """

    def __init__(self, source: str, problem: str, row: int | None = None, column: str | None = None):
        self.source, self.problem, self.row, self.column = str(source), problem, row, column
        where = []
        if row is not None:
            where.append(f"row {row}")
        if column is not None:
            where.append(f"column {column}")
        super().__init__(f"{self.source}: {', '.join(where) + ': ' if where else ''}{problem}")


class SweepError(ProblemsError):
    """A sweep file is invalid; carries every problem found, each naming its field."""


class UsageError(ImpulsekitError):
    """A command-line argument is malformed."""


class ExportError(ImpulsekitError):
    """The C export cannot be made as asked (bad prefix, unknown function, unusable output directory)."""


class OutputError(ImpulsekitError):
    """An output folder cannot be written: it holds what the command did not make, another process
    is writing it, or the write itself failed (disk full, permissions). Nothing was changed."""


class CompileError(ImpulsekitError):
    """The C compiler failed on a model's generated code; ``stderr`` holds what it said.

    Parameters
    ----------
    message : str
        A one-line summary (the first line of :meth:`lines`).
    command : list of str
        The compiler command line that failed.
    returncode : int or None
        The compiler's exit status (None when it could not be started).
    stderr : str
        What the compiler wrote on stderr; appended to the message.
    """

    def __init__(self, message: str, command: list[str], returncode: int | None, stderr: str):
        self.command = list(command)
        self.returncode = returncode
        self.stderr = stderr
        super().__init__(message + ("\n" + stderr.rstrip() if stderr.strip() else ""))
        self._summary = message

    def lines(self) -> list[str]:
        """The summary, then the first 20 non-blank lines of the compiler's stderr, indented.

        Returns
        -------
        list of str
            The lines the command line prints.
        """
        tail = [ln for ln in self.stderr.splitlines() if ln.strip()][:20]
        return [self._summary] + ["  " + ln for ln in tail]


class CompiledEvaluationError(ImpulsekitError):
    """The compiled library reported a failure (it never should: the generated functions do not fail)."""
