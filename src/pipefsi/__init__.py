"""pipefsi: vibration of liquid-filled piping networks with full fluid-structure interaction.

The public API: build a :class:`Model` from :class:`Fluid`, :class:`Material`,
:class:`Section`, :class:`Node` and elements (:class:`Pipe`, :class:`Hose`,
:class:`Orifice`), then call :func:`natural_frequencies`, :func:`mode_shapes`
or :func:`frequency_response`.  Frequencies are in Hz, everything else SI.
"""

# The names below are imported on first use (PEP 562): ``import pipefsi`` (and
# so ``pipefsi --version`` and ``pipefsi check``) must not pay for xarray,
# scipy, matplotlib or dask.  ``pf.natural_frequencies``, ``from pipefsi import
# Model`` and ``from pipefsi import *`` work as before; so does ``pf.analysis``
# and any other submodule, which are imported on first attribute access too.

from . import _lazy
TYPE_CHECKING = False   # as typing.TYPE_CHECKING, without importing typing (start-up)

__version__ = "0.1.0"

#: public name -> submodule (relative to this package) that defines it
_LAZY = {
    "frequency_response": ".analysis", "is_damped": ".analysis",
    "mode_shapes": ".analysis", "natural_frequencies": ".analysis",
    "Accumulator": ".elements.point", "Orifice": ".elements.point",
    "ModelError": ".errors", "PipefsiError": ".errors", "SolverError": ".errors",
    "PipefsiWarning": ".errors", "RangeWarning": ".errors", "MemoryEstimateError": ".errors",
    "SteadyStateWarning": ".errors",
    "Fluid": ".materials", "Material": ".materials", "Section": ".materials",
    "Hose": ".model", "Model": ".model", "Node": ".model", "Pipe": ".model",
    "transient": ".timedomain",
    "calibrate": ".studies", "sensitivities": ".studies", "sweep": ".studies",
    "report": ".htmlreport",
    "KelvinVoigtCreep": ".viscoelastic", "Prony": ".viscoelastic",
    "FractionalZener": ".viscoelastic", "fit_prony": ".materialfit",
}

__all__ = [
    "Fluid", "Material", "Section", "Node", "Pipe", "Hose", "Orifice", "Accumulator", "Model",
    "natural_frequencies", "mode_shapes", "frequency_response", "is_damped", "transient",
    "sweep", "sensitivities", "calibrate", "report",
    "KelvinVoigtCreep", "Prony", "FractionalZener", "fit_prony",
    "PipefsiError", "ModelError", "SolverError", "MemoryEstimateError", "PipefsiWarning",
    "RangeWarning", "SteadyStateWarning", "__version__", "io", "plot",
    "studies",
]

if TYPE_CHECKING:  # static analysers and IDEs see the eager imports
    from . import io, plot, studies
    from .analysis import frequency_response, is_damped, mode_shapes, natural_frequencies
    from .elements.point import Accumulator, Orifice
    from .errors import (MemoryEstimateError, ModelError, PipefsiError, PipefsiWarning,
                         RangeWarning, SolverError, SteadyStateWarning)
    from .htmlreport import report
    from .materials import Fluid, Material, Section
    from .model import Hose, Model, Node, Pipe
    from .studies import calibrate, sensitivities, sweep
    from .timedomain import transient
    from .materialfit import fit_prony
    from .viscoelastic import FractionalZener, KelvinVoigtCreep, Prony


__getattr__, __dir__ = _lazy.attach(__name__, globals(), _LAZY, __all__, submodules=True)
