"""Time-domain response (issue 8): ``transient`` by numerical inverse Laplace transform.

See :mod:`pipefsi.timedomain.nilt` for the method and docs/transient.md for
its verification.
"""

from .. import _lazy
TYPE_CHECKING = False   # as typing.TYPE_CHECKING, without importing typing (start-up)

# Imported on first use (PEP 562): ``pipefsi.timedomain.cli`` (and so the
# ``pipefsi`` command) must not pay for the solver and xarray.
_LAZY = {"NiltParameters": ".nilt", "choose_parameters": ".nilt", "transient": ".response",
         "Signal": ".signals", "parse_signal": ".signals"}

__all__ = ["NiltParameters", "Signal", "choose_parameters", "parse_signal", "transient"]

if TYPE_CHECKING:
    from .nilt import NiltParameters, choose_parameters
    from .response import transient
    from .signals import Signal, parse_signal


__getattr__, __dir__ = _lazy.attach(__name__, globals(), _LAZY, __all__)
