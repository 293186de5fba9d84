"""Calibrate the System 1 model (assumed geometry) to the seed's measured frequencies.

The seed (Zhao, Zhang & Ji 2016, Table 2) measured 37, 95, 132, 164, 254,
277 and 296 Hz on its System 1 rig but does not give the rig's lengths
(examples/system1.toml states what is assumed).  Here the two least known
quantities -- the hose length and the rubber's Young's modulus -- and the
length of the last steel span (clamp C2 to the accumulator) are fitted to the measured frequencies with
``pipefsi.calibrate`` (least squares, adjoint-perturbation sensitivities, modes followed
by MAC).  Each measured frequency is identified with the nearest distinct
frequency of the starting model.

Run: ``python examples/calibrate_system1.py`` (a few minutes); the output
is quoted in docs/studies.md.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pipefsi as pf

HERE = Path(__file__).parent
MEASURED = [37.0, 95.0, 132.0, 164.0, 254.0, 277.0, 296.0]   # Hz, seed Table 2


def main() -> int:
    model = pf.io.load(HERE / "system1.toml")
    params = {
        "elements.H.length": (0.3, 1.2),                     # m
        "materials.rubber.youngs_modulus": (0.3e9, 6.0e9),   # Pa
        "elements.P4.length": (0.3, 1.2),                    # m
    }
    t0 = time.perf_counter()
    res = pf.calibrate(model, params, MEASURED, max_damping_ratio=0.3, verbose=True)
    print()
    print(res.table())
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
