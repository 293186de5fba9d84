"""Mode-shape figures for ``make demo`` (the command line does the rest).

``run(model, outdir)`` writes ``mode_shapes.png`` (pressure and lateral
force along the line for the three most pressure-dominated modes, as in the
seed's Figures 6-7) and ``layout.png`` (the model in 3-D with the first
pressure mode drawn on it) into ``outdir``; other files are not touched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import pipefsi as pf
from pipefsi import plot

F_MAX = 300.0


def run(model: pf.Model, outdir: Path) -> list[Path]:
    """Compute the modes of ``model`` to 300 Hz and draw the pressure modes."""
    outdir.mkdir(parents=True, exist_ok=True)
    modes = pf.natural_frequencies(model, f_max=F_MAX)
    share = modes.energy_share.sel(energy_kind="axial_liquid").values
    liq = np.sort(np.argsort(-share)[:3])
    shapes = pf.mode_shapes(model, modes.isel(mode=liq), points_per_element=15)
    written = []
    for j in range(liq.size):
        p = outdir / f"mode_shape_{int(shapes.mode.values[j])}.png"
        written.append(plot.save(plot.mode_shape(shapes, j, model=model), p))
    written.append(plot.save(plot.layout(model, shapes, 0), outdir / "layout.png"))
    print("mode-shape plots: " + ", ".join(str(p.name) for p in written))
    return written
