"""The verification and validation catalogue of ``pipefsi verify``.

A *case* is one model (a file in ``pipefsi/verify/models``) with one or
more *rows*: a computed quantity compared with a reference and a
tolerance.  The catalogue is filled in below.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["Row"]


@dataclass(frozen=True)
class Row:
    """One compared quantity of a verification or validation case.

    Parameters
    ----------
    case : str
        Name of the case the row belongs to.
    quantity : str
        What is compared, with its unit, e.g. ``"f1 / Hz"``.
    reference : float
        Reference value (closed form, published or measured value).
    computed : float
        Value computed by pipefsi.
    tolerance : float
        Allowed error: relative (``kind='rel'``, e.g. ``1e-6``) or absolute
        in the unit of the quantity (``kind='abs'``).
    kind : str
        ``'rel'`` or ``'abs'``.
    note : str
        Justification of the tolerance and, for validation rows, what the
        comparison means (e.g. ``"validation with assumed geometry"``).
    status : str
        ``'check'`` (default: the row passes or fails by its tolerance) or
        ``'known limitation'`` (an expected, documented discrepancy that is
        reported but neither passes nor fails the run).
    """

    case: str
    quantity: str
    reference: float
    computed: float
    tolerance: float
    kind: str = "rel"
    note: str = ""
    status: str = "check"

    def __post_init__(self) -> None:
        if self.kind not in ("rel", "abs"):
            raise ValueError(f"Row.kind must be 'rel' or 'abs', not {self.kind!r}")
        if self.status not in ("check", "known limitation"):
            raise ValueError(f"Row.status must be 'check' or 'known limitation', "
                             f"not {self.status!r}")

    @property
    def error(self) -> float:
        """Signed error: ``(computed - reference) / |reference|`` for ``'rel'``,
        ``computed - reference`` for ``'abs'`` (NaN if not computable)."""
        d = self.computed - self.reference
        if self.kind == "abs":
            return d
        return d / abs(self.reference) if self.reference != 0 else math.copysign(math.inf, d) \
            if d != 0 else 0.0

    @property
    def passed(self) -> bool:
        """Whether ``|error| <= tolerance`` (False for NaN).  A row with status
        ``'known limitation'`` still reports this but does not fail the run."""
        e = self.error
        return bool(math.isfinite(self.computed) and abs(e) <= self.tolerance)

    @property
    def verdict(self) -> str:
        """``'pass'``, ``'FAIL'`` or ``'known limitation'``."""
        if self.status == "known limitation":
            return "known limitation"
        return "pass" if self.passed else "FAIL"

    @property
    def fails_run(self) -> bool:
        """Whether this row makes ``pipefsi verify`` exit non-zero."""
        return self.status == "check" and not self.passed

    def to_dict(self) -> dict:
        """The row as a JSON-ready dict with ``error``, ``passed`` and ``verdict``."""
        d = asdict(self)
        d.update(error=self.error, passed=self.passed, verdict=self.verdict)
        return d
