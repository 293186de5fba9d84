"""Parameter studies: sweeps, mode tracking, sensitivities, calibration.

* :func:`sweep` -- an analysis over a grid or a random / Latin-hypercube
  sample of dotted-path parameters, in parallel (processes or Dask),
  resumable from its output file;
* :func:`mac`, :func:`mac_vectors`, :func:`add_tracks` -- mode identity by
  the modal assurance criterion;
* :func:`sensitivities` -- ``d f / d p`` from the adjoint perturbation of
  the global system, :func:`sensitivity_table`;
* :func:`calibrate` -- fit parameters to measured frequencies
  (:func:`frf_peaks` turns a measured FRF into them).
"""

from .. import _lazy
TYPE_CHECKING = False   # as typing.TYPE_CHECKING, without importing typing (start-up)

# Imported on first use (PEP 562): ``pipefsi.studies.cli`` (and so the
# ``pipefsi`` command) must not pay for xarray and scipy.optimize.
_LAZY = {
    "CalibrationResult": ".calibration", "calibrate": ".calibration", "frf_peaks": ".calibration",
    "latin_hypercube_points": ".params", "parse_values": ".params", "path_kind": ".params",
    "path_unit_kind": ".params",
    "random_points": ".params",
    "sensitivities": ".sensitivity", "sensitivity_table": ".sensitivity",
    "add_tracks": ".runner", "evaluate_point": ".runner", "sweep": ".runner",
    "mac": ".tracking", "mac_vectors": ".tracking", "track": ".tracking",
}

__all__ = ["sweep", "add_tracks", "evaluate_point", "mac", "mac_vectors", "track",
           "sensitivities", "sensitivity_table", "calibrate", "CalibrationResult", "frf_peaks",
           "parse_values", "path_unit_kind", "path_kind", "random_points",
           "latin_hypercube_points"]

if TYPE_CHECKING:
    from .calibration import CalibrationResult, calibrate, frf_peaks
    from .params import (latin_hypercube_points, parse_values, path_kind, path_unit_kind,
                         random_points)
    from .runner import add_tracks, evaluate_point, sweep
    from .sensitivity import sensitivities, sensitivity_table
    from .tracking import mac, mac_vectors, track


__getattr__, __dir__ = _lazy.attach(__name__, globals(), _LAZY, __all__)
