"""Water hammer with FSI: Delft Problem A after instantaneous valve closure.

Reservoir - 20 m steel pipe - valve (Delft Hydraulics Problem A, docs/theory.md#references; Tijsseling 1996),
initial velocity V0 = 1 m/s stopped at t = 0, valve anchored or free
(``delft_a_anchored.toml``, ``delft_a_free.toml``).  The closure is a step
of flow Q0 = pi R^2 V0 into the line at the valve.  Prints the Joukowsky
levels, the wave speeds and arrival times and the plateau differences to
the exact wave-front solution of the test suite (tests/oracles/moc.py),
and draws pressure and wall velocity against the classical (no-FSI) answer.

Run: ``python examples/water_hammer.py [OUTDIR]`` (figure
``transient_water_hammer.png`` in OUTDIR, default docs/img).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

import pipefsi as pf

HERE = Path(__file__).resolve().parent
V0 = 1.0                  # m/s, initial flow velocity
T_MAX, DT = 0.2, 1e-4     # s
WALL_VELOCITY = {"anchored": "P@10:vz", "free": "B:vz"}   # mid-pipe / valve


def wave_speeds(model) -> dict:
    """Classical and coupled (Skalak/Tijsseling) wave speeds, thin wall (docs/theory.md#closed-form-limits)."""
    sec = model.element("P").section
    mat, fl = sec.material, model.fluid
    R, e = sec.inner_radius, sec.thickness
    E, nu, rt, K, rf = mat.youngs_modulus, mat.poisson_ratio, mat.density, fl.bulk_modulus, fl.density
    c0 = math.sqrt(1 / (rf * (1 / K + 2 * R / (E * e))))           # Korteweg, no Poisson
    cf2 = 1 / (rf * (1 / K + 2 * R * (1 - nu ** 2) / (E * e)))
    ct2 = E / rt
    g2 = 0.5 * (cf2 + ct2 + 2 * nu ** 2 * (rf / rt) * (R / e) * cf2)
    root = math.sqrt(g2 ** 2 - cf2 * ct2)
    return {"c0": c0, "cF": math.sqrt(g2 - root), "cS": math.sqrt(g2 + root),
            "L": model.length("P"), "R": R, "rho_f": rf}


def classical(t: np.ndarray, c0: float, L: float, rho_f: float) -> np.ndarray:
    """No-FSI valve pressure: the Joukowsky square wave, +-rho c0 V0, period 4L/c0."""
    phase = np.floor(t / (2 * L / c0)).astype(int)
    return np.where(t < 0, 0.0, rho_f * c0 * V0 * np.where(phase % 2 == 0, 1.0, -1.0))


def run(outdir: Path | str = HERE.parent / "docs" / "img") -> dict:
    """Compute both cases, print the numbers, save the figure; returns the numbers."""
    outdir = Path(outdir)
    out = {}
    for valve in ("anchored", "free"):
        model = pf.io.load(HERE / f"delft_a_{valve}.toml")
        ws = wave_speeds(model)
        Q0 = math.pi * ws["R"] ** 2 * V0
        t0 = time.perf_counter()
        ds = pf.transient(model, "B:q", "step", ["B:p", WALL_VELOCITY[valve]], t_max=T_MAX, dt=DT,
                          amplitude=Q0)
        out[valve] = {"ds": ds, "speeds": ws, "seconds": time.perf_counter() - t0, "Q0": Q0}
    ws = out["anchored"]["speeds"]
    L, rf = ws["L"], ws["rho_f"]
    print(f"Delft Problem A, V0 = {V0} m/s, Q0 = {out['anchored']['Q0']:.5f} m^3/s")
    print(f"wave speeds: classical c0 = {ws['c0']:.2f} m/s; coupled cF = {ws['cF']:.2f} m/s, "
          f"cS = {ws['cS']:.2f} m/s")
    print(f"Joukowsky: rho c0 V0 = {rf * ws['c0'] * V0 / 1e6:.5f} MPa, "
          f"rho cF V0 = {rf * ws['cF'] * V0 / 1e6:.5f} MPa")
    print(f"arrival times: 2L/cF = {2e3 * L / ws['cF']:.3f} ms, 2L/cS = {2e3 * L / ws['cS']:.3f} ms, "
          f"L/cS = {1e3 * L / ws['cS']:.3f} ms, 4L/cF = {4e3 * L / ws['cF']:.3f} ms")
    for valve, r in out.items():
        ds = r["ds"]
        t, p = ds.time.values, ds["B:p"].values
        first = (t > 5 * DT) & (t < 2 * L / ws["cS"] - 5 * DT)
        print(f"{valve} valve: pressure on the first plateau {p[first].mean() / 1e6:.5f} MPa, "
              f"max {p.max() / 1e6:.5f} MPa at {1e3 * t[np.argmax(p)]:.2f} ms, "
              f"min {p.min() / 1e6:.5f} MPa; {ds.attrs['n_freq']} frequencies, "
              f"sigma = {ds.attrs['sigma_per_s']:.4g} 1/s, {r['seconds']:.1f} s")
    exact = _exact(out)
    _figure(out, exact, outdir / "transient_water_hammer.png")
    if exact:
        for valve in out:
            out[valve]["plateau_errors"] = {k: v for k, v in exact[valve].items()
                                            if k not in ("sol", "z_wall")}
    return out


def _exact(out: dict) -> dict | None:
    """The test suite's exact wave-front solution and plateau differences, if available."""
    tests = HERE.parent / "tests"
    if not (tests / "oracles" / "moc.py").is_file():
        return None
    sys.path.insert(0, str(tests))
    from oracles.moc import DELFT_A, WaveFrontSolution
    res = {}
    for valve, r in out.items():
        ds = r["ds"]
        sol = WaveFrontSolution(DELFT_A, valve, V0, T_MAX)
        zv = 20.0 if valve == "free" else 10.0
        t = ds.time.values
        res[valve] = {"sol": sol, "z_wall": zv}
        for name, z, col, scale in (("B:p", 20.0, 1, DELFT_A.rho_f * r["speeds"]["cF"] * V0),
                                    (WALL_VELOCITY[valve], zv, 2, None)):
            jumps = np.concatenate([sol.jump_times(z), [T_MAX]])
            y = ds[name].values
            ref_all = sol.state(z, t)[:, col]
            scale = scale or float(np.abs(ref_all).max())
            errs = []
            for a, b in zip(jumps[:-1], jumps[1:]):
                m = (t >= a + 5 * DT) & (t <= b - 5 * DT)
                if m.any():
                    errs.append(abs(y[m].mean() - sol.state(z, [0.5 * (a + b)])[0, col]) / scale)
            res[valve][name] = max(errs)
            print(f"{valve} valve, {name}: {len(errs)} plateaus (>= 5 dt from a front), largest "
                  f"difference of the mean to the exact wave-front solution {max(errs):.2e} "
                  f"(of {'rho cF V0' if col == 1 else 'the largest |v|'})")
    return res


def _figure(out: dict, exact: dict | None, path: Path):
    from pipefsi.plot import _plt, save
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    for j, (valve, r) in enumerate(out.items()):
        ds, ws = r["ds"], r["speeds"]
        t = ds.time.values
        L, rf = ws["L"], ws["rho_f"]
        ax = axes[0, j]
        ax.plot(1e3 * t, classical(t, ws["c0"], L, rf) / 1e6, color="0.6", lw=1.0,
                label=f"classical, no FSI (c0 = {ws['c0']:.1f} m/s)")
        ax.plot(1e3 * t, ds["B:p"].values / 1e6, color="tab:red", lw=1.0, label="pipefsi, FSI")
        if exact:
            ax.plot(1e3 * t, exact[valve]["sol"].state(20.0, t)[:, 1] / 1e6, color="k", lw=0.6,
                    ls="--", label="exact wave fronts (test oracle)")
        J = rf * ws["cF"] * V0 / 1e6
        for lv in (J, -J):
            ax.axhline(lv, color="tab:blue", lw=0.5, ls=":")
        ax.text(0.99, 0.98, f"dotted: Joukowsky +-rho cF V0 = +-{J:.4f} MPa", fontsize=7,
                color="tab:blue", va="top", ha="right", transform=ax.transAxes)
        for n in range(1, int(T_MAX * ws["cF"] / (2 * L)) + 1):
            ax.axvline(2e3 * n * L / ws["cF"], color="0.8", lw=0.5, zorder=0)
        ax.set_title(f"{valve} valve: pressure at the valve", fontsize="medium")
        ax.set_ylabel("pressure [MPa]")
        ax.set_ylim(-2.4, 1.9)             # room for the legend below the curves
        ax.legend(fontsize=7, loc="lower center", ncol=2)
        name = WALL_VELOCITY[valve]
        ax = axes[1, j]
        ax.plot(1e3 * t, 1e3 * ds[name].values, color="tab:green", lw=1.0, label="pipefsi, FSI")
        if exact:
            ax.plot(1e3 * t, 1e3 * exact[valve]["sol"].state(exact[valve]["z_wall"], t)[:, 2],
                    color="k", lw=0.6, ls="--", label="exact wave fronts")
        ax.axhline(0.0, color="0.6", lw=1.0, label="classical: wall at rest")
        for n in range(1, int(T_MAX * ws["cS"] / (2 * L)) + 1):
            ax.axvline(2e3 * n * L / ws["cS"], color="0.85", lw=0.4, zorder=0)
        where = "mid-pipe (z = 10 m)" if valve == "anchored" else "the valve"
        ax.set_title(f"{valve} valve: axial wall velocity at {where}; grid: 2L/cS", fontsize="medium")
        ax.set_ylabel("wall velocity [mm/s]")
        ax.set_xlabel("time [ms]")
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo - 0.45 * (hi - lo), hi)
        ax.legend(fontsize=7, loc="lower center", ncol=3)
    fig.suptitle(f"Delft Problem A, instantaneous closure, V0 = {V0} m/s "
                 f"(vertical lines in the top row: multiples of 2L/cF = "
                 f"{2e3 * ws['L'] / ws['cF']:.2f} ms)", fontsize="medium")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    save(fig, path)
    print(f"figure: {path}")
    return path


if __name__ == "__main__":
    run(*sys.argv[1:2])
