"""The HTML report of a model: one self-contained, offline file (``pipefsi report``).

:func:`report` computes the natural frequencies (and, given an excitation,
the frequency response) of a model and writes one HTML file holding the
model's tables and 3-D layout, the table of modes, the animated 3-D mode
shapes, the FRF plots and the run's provenance.  Plotly (the ``report``
extra) draws the figures; its JavaScript is written into the file, so the
page opens from a mail attachment with no network.

Not to be confused with :mod:`pipefsi.verify.report`, the verification
catalogue's report.
"""

from __future__ import annotations

import hashlib
import os
import platform
import tempfile
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import ModelError, PipefsiError

__all__ = ["report", "STEPS_PER_PERIOD"]

#: Phases drawn per period of a mode, the duration of a period on screen and
#: the pause between frames [ms]
STEPS_PER_PERIOD = 48
PERIOD_MS = 2000
FRAME_INTERVAL_MS = 15


def _plotly():
    try:
        import plotly
    except ImportError:
        raise PipefsiError("the HTML report needs plotly: pip install 'pipefsi[report]' "
                           "(make venv installs it)") from None
    return plotly


def _load(model):
    """The model and its provenance: (Model, source text, SHA-256 text)."""
    from ..io.modelfile import dumps, load
    from ..model import Model
    if isinstance(model, Model):
        digest = hashlib.sha256(dumps(model).encode("utf-8")).hexdigest()
        return model, "a Model object (Python)", f"{digest} (of the model as written by " \
            "pipefsi.io.dumps)"
    path = Path(model)
    m = load(path)                        # names the file in every error
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return m, str(path), digest


def _stage(progress, lo: float, hi: float):
    """A ``progress(done, total)`` for one stage, mapped onto lo..hi of 100."""
    if progress is None:
        return None

    def inner(done: int, total: int) -> None:
        progress(int(lo + (hi - lo) * min(done, total) / max(total, 1)), 100)
    return inner


def _mode_label(modes, i: int) -> str:
    zeta = float(modes.damping_ratio.values[i])
    z = f", damping ratio {zeta:.3g}" if abs(zeta) >= 5e-6 else ""
    return (f"mode {int(modes.mode.values[i])}: {modes.frequency.values[i]:.4g} Hz, "
            f"{modes.kind.values[i]}{z}")


def report(model, path: str | Path, *, f_max: float, f_min: float = 0.0,
           excite: str | None = None, respond: str | Sequence[str] | None = None,
           frequencies: Sequence[float] | np.ndarray | None = None, points: int = 600,
           max_damping_ratio: float = 0.5, points_per_element: int = 20,
           overwrite: bool = False, command: str | None = None,
           progress: Callable[[int, int], None] | None = None) -> Path:
    """Write the HTML report of ``model`` to ``path``.

    Parameters
    ----------
    model : Model, str or Path
        The model, or its model file (then the file's SHA-256 is recorded).
    path : str or Path
        The HTML file to write (``.html``).
    f_max : float
        Upper end of the band of natural frequencies [Hz].
    f_min : float, optional
        Lower end [Hz].
    excite : str, optional
        ``NODE:DOF`` of a unit harmonic excitation (as in
        :func:`pipefsi.frequency_response`); with it the report has FRF plots.
    respond : str or sequence of str, optional
        Response locations (needed with ``excite``).
    frequencies : (n,) array, optional
        Frequencies of the FRF [Hz]; default ``points`` evenly spaced up to
        ``f_max``, from ``f_min`` (or ``f_max / points`` when ``f_min`` is 0).
    points : int, optional
        Number of FRF frequencies when ``frequencies`` is not given.
    max_damping_ratio : float, optional
        Damped models: largest damping ratio searched for.
    points_per_element : int, optional
        Stations per pipe or hose of the drawn mode shapes.
    overwrite : bool, optional
        Replace an existing file (else refused).
    command : str, optional
        The command line recorded as provenance (the CLI passes its own);
        default: this call.
    progress : callable, optional
        ``progress(done, 100)`` as the report is computed.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ModelError
        A bad model, band, excitation or response, or an existing file.
    PipefsiError
        Plotly is not installed.
    """
    from .. import analysis
    from ..drawing import mode_drawing
    from . import figures, page
    plotly = _plotly()
    out = Path(path)
    if out.suffix.lower() not in (".html", ".htm"):
        raise ModelError(f"{out}: the report is an HTML file; use a name ending in .html")
    if out.exists() and not overwrite:
        raise ModelError(f"{out}: exists; not overwritten (use --force, or overwrite=True)")
    if not out.parent.is_dir():
        raise ModelError(f"{out}: directory {out.parent} does not exist")
    if (excite is None) != (respond is None):
        raise ModelError("report: give both an excitation (excite, --excite) and response "
                         "locations (respond, --respond), or neither")
    if frequencies is not None and excite is None:
        raise ModelError("report: frequencies are for the FRF; give an excitation and responses")
    if not (isinstance(points, int) and points >= 1):
        raise ModelError(f"report: points must be an integer >= 1, got {points!r}")
    if excite is not None:   # the syntax of the locations, before any computing
        analysis.excitation_and_responses(excite, respond, "report")
    m, source, digest = _load(model)
    modes = analysis.natural_frequencies(m, f_max=f_max, f_min=f_min,
                                         max_damping_ratio=max_damping_ratio,
                                         progress=_stage(progress, 0, 50))
    n = modes.sizes["mode"]
    labels = [_mode_label(modes, i) for i in range(n)]
    modes_fig, data = None, {}
    if n:
        shapes = analysis.mode_shapes(m, modes, points_per_element=points_per_element)
        drawings = [mode_drawing(m, shapes, i) for i in range(n)]
        modes_fig = figures.modes_figure(m, drawings[0])
        modes_fig.update_layout(title=labels[0])
        data = {"div": "pipefsi-modes", "steps": STEPS_PER_PERIOD,
                "interval_ms": FRAME_INTERVAL_MS, "period_ms": PERIOD_MS, "plain_color": "#1f77b4",
                "diagram_colors": ["#2ca02c", "#2ca02c", "#9467bd", "#9467bd"],
                "geometry": figures.geometry_data(drawings[0]),
                "modes": [figures.mode_data(d, lab) for d, lab in zip(drawings, labels)]}
    if progress is not None:
        progress(60, 100)
    frf_fig, frf_note = None, "No excitation given (pipefsi report --excite NODE:DOF --respond ...)."
    if excite is not None:
        if frequencies is None:
            lo = f_min if f_min > 0 else f_max / points
            frequencies = np.linspace(lo, f_max, points)
        H = analysis.frequency_response(m, frequencies, excite=excite, respond=respond,
                                        progress=_stage(progress, 60, 98))
        frf_fig = figures.frf_figure(H, modes)
    if command is None:
        command = (f"pipefsi.report({source!r}, {str(out)!r}, f_max={f_max!r}, f_min={f_min!r}"
                   + (f", excite={excite!r}, respond={respond!r}" if excite else "") + ")")
    provenance = [
        ("pipefsi version", __version__),
        ("model", source),
        ("model SHA-256", digest),
        ("command", command),
        ("band", f"{f_min:g} to {f_max:g} Hz, {n} natural frequencies"
         + (f" (damped model; damping ratios up to {max_damping_ratio:g} searched)"
            if modes.attrs.get("damped") else "")),
        ("written", datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")),
        ("software", f"Python {platform.python_version()}, numpy {np.__version__}, "
                     f"plotly {plotly.__version__}"),
    ]
    text = page.page(title=f"pipefsi report: {m.name or source}",
                     model_html=page.model_tables(m), layout_fig=figures.layout_figure(m),
                     modes_html=page.modes_table(modes), modes_fig=modes_fig, mode_data=data,
                     mode_labels=labels, frf_fig=frf_fig, frf_note=frf_note,
                     provenance=provenance)
    _write_atomically(out, text, overwrite)
    if progress is not None:
        progress(100, 100)
    return out


def _write_atomically(out: Path, text: str, overwrite: bool) -> None:
    """Write via a temporary file in the same directory (never a half-written report)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        umask = os.umask(0)      # mkstemp makes the file private; a report is to be shared
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        if out.exists() and not overwrite:   # appeared while computing
            raise ModelError(f"{out}: exists; not overwritten (use --force, or overwrite=True)")
        os.replace(tmp, out)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise

