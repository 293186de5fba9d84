"""pipefsi: vibration of liquid-filled piping networks with full fluid-structure interaction.

The public API: build a :class:`Model` from :class:`Fluid`, :class:`Material`,
:class:`Section`, :class:`Node` and elements (:class:`Pipe`, :class:`Hose`,
:class:`Orifice`), then call :func:`natural_frequencies`, :func:`mode_shapes`
or :func:`frequency_response`.  Frequencies are in Hz, everything else SI.
"""

from .analysis import frequency_response, is_damped, mode_shapes, natural_frequencies
from .elements.point import Accumulator, Orifice
from .errors import ModelError, PipefsiError, SolverError
from .materials import Fluid, Material, Section
from .model import Hose, Model, Node, Pipe
from .timedomain import transient
from .studies import calibrate, sensitivities, sweep
from . import io, plot, studies  # noqa: E402  (pf.io.load, pf.plot.frf, pf.studies)

__version__ = "0.1.0"

__all__ = [
    "Fluid", "Material", "Section", "Node", "Pipe", "Hose", "Orifice", "Accumulator", "Model",
    "natural_frequencies", "mode_shapes", "frequency_response", "is_damped", "transient",
    "sweep", "sensitivities", "calibrate",
    "PipefsiError", "ModelError", "SolverError", "__version__", "io", "plot",
    "studies",
]
