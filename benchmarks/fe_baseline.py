"""Plain beam finite elements as a benchmark baseline (natural frequencies).

What an engineer without an exact solver does: mesh the frame with linear
Timoshenko beam elements (plus the liquid column) at a fixed number of
elements per metre and solve the dense generalised eigenproblem; for more
digits, Richardson-extrapolate two meshes.  The finite elements are those of
the independent test oracle ``tests/oracles/fe_frame.py`` (Hamilton's
principle; consistent mass, reduced-integration shear),
which takes one number of subdivisions for all elements.  To mesh at a
given density whatever the element lengths, every model element is first
cut at free intermediate nodes every :data:`BASE` metres (straight, so the
joints are exact continuations) and each piece gets
``elements_per_metre * BASE`` finite elements.

Three undamped models, each with element lengths that are multiples of
:data:`BASE`: an L-shaped line, a 3-D tee and a clamped 2 m pipe
(:func:`cases`).  :func:`compare` gives the time and the error of each
finite-element solution against pipefsi's natural frequencies.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import pipefsi as pf

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT / "tests") not in sys.path:
    sys.path.insert(0, str(ROOT / "tests"))

from oracles import fe_frame  # noqa: E402

__all__ = ["BASE", "cases", "fe_model", "compare"]

#: length [m] of the pieces the model elements are cut into for meshing
BASE = 0.05

RHO_F, K_F = 870.0, 1.4e9
E, NU, RHO_T = 2.07e11, 0.3, 7850.0
DI, WALL = 16.5e-3, 1.2e-3


def _both(name: str, nodes: dict, elements: list[tuple[str, str]]):
    """The same undamped model for pipefsi (one element per run) and the FE dict."""
    steel = pf.Material(RHO_T, E, NU)
    sec = pf.Section(DI, steel, wall_thickness=WALL)
    pnodes = [pf.Node(n, v["position"], fixed=v.get("fixed", ()), springs=v.get("springs", {}),
                      mass=v.get("mass", 0.0), fluid=v.get("fluid")) for n, v in nodes.items()]
    pel = [pf.Pipe(f"P{i}", a, b, sec) for i, (a, b) in enumerate(elements)]
    return pf.Model(pf.Fluid(RHO_F, K_F), pnodes, pel, name=name), (nodes, elements)


def cases() -> list[tuple[str, pf.Model, tuple, float]]:
    """(label, pipefsi model, geometry for :func:`fe_model`, f_max [Hz]) of the three models."""
    out = []
    # L-shaped line: 0.9 m up, 0.7 m across, both ends fixed and closed
    out.append(("L-shaped line (0.9 m + 0.7 m)", *_both(
        "L-shape",
        {"A": {"position": (0.0, 0.0, 0.0), "fixed": "all", "fluid": "closed"},
         "B": {"position": (0.0, 0.0, 0.9)},
         "C": {"position": (0.0, 0.7, 0.9), "fixed": "all", "fluid": "closed"}},
        [("A", "B"), ("B", "C")]), 500.0))
    # 3-D tee: springs at the junction, a branch out of plane with a mass at its end
    out.append(("3-D tee (0.6 + 0.8 + 0.5 m)", *_both(
        "tee",
        {"J": {"position": (0.0, 0.0, 0.0), "springs": {"ux": 3e4, "uy": 3e4}},
         "A": {"position": (-0.6, 0.0, 0.0), "fixed": "all", "fluid": "closed"},
         "B": {"position": (0.8, 0.0, 0.0), "fixed": "all", "fluid": "open"},
         "C": {"position": (0.0, 0.4, 0.3), "fixed": ["ux", "uy", "uz"], "fluid": "closed",
               "mass": 0.2}},
        [("A", "J"), ("J", "B"), ("J", "C")]), 500.0))
    # clamped-clamped straight pipe of 2 m, closed at both ends
    out.append(("clamped 2 m pipe", *_both(
        "clamped pipe",
        {"A": {"position": (0.0, 0.0, 0.0), "fixed": "all", "fluid": "closed"},
         "B": {"position": (2.0, 0.0, 0.0), "fixed": "all", "fluid": "closed"}},
        [("A", "B")]), 500.0))
    return out


def fe_model(geometry: tuple) -> dict:
    """The FE oracle's model dict, every element cut into pieces of :data:`BASE` m."""
    nodes, elements = geometry
    fe_nodes = {k: dict(v) for k, v in nodes.items()}
    fe_el = []
    props = dict(Ri=DI / 2, Ro=DI / 2 + WALL, E=E, nu=NU, rho_t=RHO_T, rho_f=RHO_F, K=K_F)
    for i, (a, b) in enumerate(elements):
        xa, xb = np.asarray(nodes[a]["position"]), np.asarray(nodes[b]["position"])
        n = int(round(np.linalg.norm(xb - xa) / BASE))
        if abs(n * BASE - np.linalg.norm(xb - xa)) > 1e-9:
            raise ValueError(f"element {a}-{b}: length not a multiple of {BASE} m")
        names = [a] + [f"_{i}_{j}" for j in range(1, n)] + [b]
        for j in range(1, n):
            fe_nodes[names[j]] = {"position": tuple(xa + (xb - xa) * j / n)}
        fe_el += [{"from": names[j], "to": names[j + 1], **props} for j in range(n)]
    return {"nodes": fe_nodes, "elements": fe_el}


def _best(fn, repeat: int):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _errors(fe: np.ndarray, ref_ext: np.ndarray, n_ref: int) -> tuple[float, int]:
    """Largest relative error of the k-th FE frequency against the k-th exact one
    (k < n_ref, the exact modes in the band), and how many of these have no FE
    counterpart below the top of the band."""
    k = min(n_ref, fe.size, ref_ext.size)
    err = float(np.max(np.abs(fe[:k] - ref_ext[:k]) / ref_ext[:k])) if k else float("nan")
    return err, n_ref - k


def compare(density: float = 20.0, richardson: tuple[float, float] = (120.0, 240.0),
            repeat: int = 3, log=print) -> list[dict]:
    """Time and error of FE at ``density`` el/m and of Richardson over ``richardson`` el/m.

    pipefsi's ``natural_frequencies`` up to ``f_max`` is the reference (and is
    timed alike: best of ``repeat``); its list up to ``1.3 f_max`` pairs modes
    near the top of the band.
    """
    rows = []
    n1 = int(round(density * BASE))
    nr = int(round(richardson[0] * BASE))
    if abs(richardson[1] - 2 * richardson[0]) > 1e-9:
        raise ValueError("Richardson needs meshes h and h/2")
    for label, model, geometry, fmax in cases():
        fe = fe_model(geometry)
        t_pf, ds = _best(lambda: pf.natural_frequencies(model, fmax), repeat)
        ref = np.sort(ds.frequency.values)
        ref_ext = np.sort(pf.natural_frequencies(model, 1.3 * fmax).frequency.values)
        # plain FE: the band's modes, timed; the list to 1.3 f_max pairs modes
        t_fe, f_fe = _best(lambda: fe_frame.natural_frequencies(fe, n1, f_max=fmax), repeat)
        f_fe_ext = fe_frame.natural_frequencies(fe, n1, f_max=1.3 * fmax)
        err_fe, _ = _errors(f_fe_ext, ref_ext, ref.size)
        # Richardson (meshes solved to 1.3 f_max inside, as the oracle does)
        t_r, f_r = _best(lambda: fe_frame.richardson_frequencies(fe, nr, fmax),
                         max(1, repeat - 2))
        err_r, missed_r = _errors(np.sort(f_r), ref_ext, ref.size)
        row = dict(model=label, fmax=fmax, modes=int(ref.size), t_pf=t_pf,
                   fe_density=density, t_fe=t_fe, fe_modes=int(np.sum(f_fe <= fmax)),
                   err_fe=err_fe, r_density=richardson, t_r=t_r,
                   r_modes=int(np.sum(np.asarray(f_r) <= fmax)), err_r=err_r, missed_r=missed_r)
        rows.append(row)
        log(f"  FE {label:32s} {ref.size:3d} modes to {fmax:.0f} Hz: pipefsi {t_pf:.3f} s; "
            f"FE {density:.0f} el/m {t_fe:.3f} s, {row['fe_modes']} modes, err {err_fe:.1e}; "
            f"Richardson {richardson[0]:.0f}/{richardson[1]:.0f} el/m {t_r:.2f} s, "
            f"{row['r_modes']} modes, err {err_r:.1e}")
    return rows


if __name__ == "__main__":
    compare()
