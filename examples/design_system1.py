"""Design: keep every natural frequency of System 1 out of an engine-order band.

The second engine order of a four-cylinder engine between 900 and
1350 rpm excites 30-45 Hz.  The System 1 model (examples/system1.toml,
assumed geometry) has a bending pair at 34 Hz, inside that band.  The
design variables are the hose length ``Lh`` and the position ``s`` of the
first clamp C1 along the first steel run (0.2-0.9 m from the cylinder; the
hose start stays at 1.0 m, so P1 = s and P2 = 1 - s).  The objective is the
margin: the distance of the nearest natural frequency to the band (negative
when one lies inside), to be maximised.

1. a 6 x 6 grid of the two variables with ``pipefsi.sweep`` (all cores,
   a custom variant function because moving a clamp changes two lengths);
2. a bounded Nelder-Mead search (``scipy.optimize.minimize``) from the best
   grid point.

Run: ``python examples/design_system1.py [OUTDIR]`` (a few minutes); it
prints the grid and the optimum and draws the margin map into OUTDIR
(default results/design). The output is quoted in docs/studies.md.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

import pipefsi as pf

HERE = Path(__file__).parent
BAND = (30.0, 45.0)     # Hz
F_MAX = 80.0            # Hz: every mode that can come near the band
HOSE = (0.3, 1.0)       # m, bounds of the hose length
CLAMP = (0.2, 0.9)      # m, bounds of the clamp position


def variant(model: pf.Model, values: dict) -> pf.Model:
    """Hose length and clamp position -> model (module level: picklable)."""
    s = values["clamp_position"]
    m = model.replace("elements.P1.length", s).replace("elements.P2.length", 1.0 - s)
    return m.replace("elements.H.length", values["hose_length"])


def margin(freqs: np.ndarray) -> float:
    """Distance [Hz] of the nearest frequency to the band; negative inside it."""
    f = np.asarray(freqs, dtype=float)
    f = f[np.isfinite(f)]
    lo, hi = BAND
    inside = (f >= lo) & (f <= hi)
    if inside.any():
        return -float(np.max(np.minimum(f[inside] - lo, hi - f[inside])))
    return float(np.min(np.minimum(np.abs(f - lo), np.abs(f - hi))))


def main(outdir: Path) -> int:
    model = pf.io.load(HERE / "system1.toml")
    base = pf.natural_frequencies(model, F_MAX, max_damping_ratio=0.3)
    print(f"baseline (hose 0.6 m, clamp 0.5 m): margin {margin(base.frequency.values):+.2f} Hz, "
          f"frequencies {np.round(base.frequency.values, 2).tolist()}")
    t0 = time.perf_counter()
    hose = np.linspace(*HOSE, 6)
    clamp = np.linspace(*CLAMP, 6)
    ds = pf.sweep(model, {"hose_length": hose, "clamp_position": clamp}, f_max=F_MAX,
                  max_damping_ratio=0.3, variant=variant, points_per_element=0)
    M = np.array([[margin(ds.frequency.values[i, j]) for j in range(clamp.size)]
                  for i in range(hose.size)])
    print(f"grid of {M.size} variants in {time.perf_counter() - t0:.0f} s; margin [Hz]:")
    print("hose \\ clamp " + " ".join(f"{c:7.2f}" for c in clamp))
    for i, h in enumerate(hose):
        print(f"{h:12.2f} " + " ".join(f"{v:+7.2f}" for v in M[i]))
    i, j = np.unravel_index(np.argmax(M), M.shape)

    def objective(x):
        m = variant(model, {"hose_length": x[0], "clamp_position": x[1]})
        return -margin(pf.natural_frequencies(m, F_MAX, max_damping_ratio=0.3).frequency.values)

    t1 = time.perf_counter()
    sol = minimize(objective, [hose[i], clamp[j]], method="Nelder-Mead",
                   bounds=[HOSE, CLAMP], options={"xatol": 2e-3, "fatol": 0.01, "maxfev": 40})
    best = variant(model, {"hose_length": sol.x[0], "clamp_position": sol.x[1]})
    fb = pf.natural_frequencies(best, F_MAX, max_damping_ratio=0.3)
    print(f"\nNelder-Mead from the best grid point ({hose[i]:.2f} m, {clamp[j]:.2f} m): "
          f"{sol.nfev} evaluations, {time.perf_counter() - t1:.0f} s")
    print(f"optimum: hose {sol.x[0]:.3f} m, clamp at {sol.x[1]:.3f} m, margin {-sol.fun:+.2f} Hz")
    print(f"natural frequencies [Hz]: {np.round(fb.frequency.values, 2).tolist()}")
    print(f"band {BAND[0]:g}-{BAND[1]:g} Hz: "
          f"{'clear' if -sol.fun > 0 else 'NOT clear'}")
    try:
        from pipefsi.plot import _plt, save
        plt = _plt()
        fig, ax = plt.subplots(figsize=(6, 5))
        cs = ax.contourf(clamp, hose, M, levels=15, cmap="RdYlGn")
        fig.colorbar(cs, label="margin to the 30-45 Hz band [Hz]")
        ax.plot(sol.x[1], sol.x[0], "k*", ms=14, label="optimum")
        ax.plot(0.5, 0.6, "ko", mfc="none", label="baseline")
        ax.set_xlabel("clamp C1 position [m]")
        ax.set_ylabel("hose length [m]")
        ax.legend()
        outdir.mkdir(parents=True, exist_ok=True)
        save(fig, outdir / "design_margin.png")
        print(f"figure: {outdir / 'design_margin.png'}")
    except ImportError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/design")))
