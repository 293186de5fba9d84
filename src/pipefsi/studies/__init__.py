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

from .calibration import CalibrationResult, calibrate, frf_peaks
from .params import latin_hypercube_points, parse_values, path_kind, random_points
from .sensitivity import sensitivities, sensitivity_table
from .runner import add_tracks, evaluate_point, sweep
from .tracking import mac, mac_vectors, track

__all__ = ["sweep", "add_tracks", "evaluate_point", "mac", "mac_vectors", "track",
           "sensitivities", "sensitivity_table", "calibrate", "CalibrationResult", "frf_peaks",
           "parse_values", "path_kind", "random_points", "latin_hypercube_points"]
