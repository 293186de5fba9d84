"""Time-domain response (issue 8): ``transient`` by numerical inverse Laplace transform.

See :mod:`pipefsi.timedomain.nilt` for the method and docs/transient.md for
its verification.
"""

from .nilt import NiltParameters, choose_parameters
from .response import transient
from .signals import Signal, parse_signal

__all__ = ["NiltParameters", "Signal", "choose_parameters", "parse_signal", "transient"]
