"""Exception hierarchy of pipefsi.

``PipefsiError`` is the base of every error pipefsi raises on purpose.
``ModelError`` means the user's model (or a request about it) is invalid;
``SolverError`` means a numerical method could not deliver a verified answer.
``RangeWarning`` flags a value that is allowed but outside the usual
physical range (:mod:`pipefsi.schema` gives the ranges and their reasons).
``SteadyStateWarning`` flags a node where the steady forces of a mean flow
do not balance the way the model assumes (docs/flow.md#bends).
``OutputError`` means a result could not be written (a full disk, ...)
after computing had started; the command line exits with status 1.
``MemoryEstimateError`` means a solve was refused before it started because
its estimated memory exceeds what the machine has (exit status 2).
"""

from __future__ import annotations

__all__ = ["PipefsiError", "ModelError", "SolverError", "OutputError", "MemoryEstimateError",
           "PipefsiWarning", "RangeWarning", "SteadyStateWarning"]


class PipefsiError(Exception):
    """Base class of all pipefsi errors."""


class ModelError(PipefsiError, ValueError):
    """An invalid model or an invalid request about a model.

    The message names the offending item (node, element, key) and what is
    allowed, so the command line can print it as one line.
    """


class SolverError(PipefsiError, RuntimeError):
    """A numerical method failed to produce a verified result."""


class OutputError(PipefsiError, OSError):
    """A result or checkpoint could not be written; what was written before is kept."""


class MemoryEstimateError(PipefsiError, MemoryError):
    """A solve would not fit in memory: refused before it starts.

    The message gives the estimate, the memory available and how to reduce
    the size (:func:`pipefsi.analysis.memory_estimate`).
    """


class PipefsiWarning(UserWarning):
    """Base class of all warnings pipefsi issues."""


class RangeWarning(PipefsiWarning):
    """A model value outside its usual physical range, but not impossible.

    For example a Poisson ratio above 0.5, impossible for an isotropic solid
    but possible for a fibre- or wire-reinforced hose wall.  The message
    names the item and key, the range and its reason.
    """


class SteadyStateWarning(PipefsiWarning):
    """The steady forces of a mean flow do not balance at a node as the model assumes.

    A bend with mean flow is linearised about its membrane steady state, in
    which its wall carries the turning flow's thrust as tension; that needs
    the thrust carried on at its end nodes, by a support or by the steady
    tension of the lines there (docs/flow.md#bends).  The message names the
    node, the unbalanced force and the remedies.
    """
