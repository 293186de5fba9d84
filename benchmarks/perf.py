"""pipefsi performance benchmark (on demand, not part of ``make test``).

Run from the repository root::

    .venv/bin/python benchmarks/perf.py            # full run, writes docs/performance.md
    .venv/bin/python benchmarks/perf.py --quick    # smaller sizes, prints only

It measures, in one process on one machine (BLAS pinned to one thread so that
pipefsi and the baselines are compared alike):

1. forced-response throughput (frequency points x elements per second) of
   ``pf.frequency_response`` for chains of 10 to 10^4 elements, branched
   networks and the System 1 example, at 10^3 and 10^4 frequencies, and the
   previous solver (one sparse LU per frequency) on the same models;
2. two naive baselines written from PHYSICS.md (``benchmarks/naive.py``): the
   seed's transfer-matrix method and a dense global system, both a Python loop
   over frequencies with ``scipy.linalg.expm`` field matrices; the speed
   ratio and the largest relative difference of the results;
3. a roofline: the rate of stacked 14x14 complex matrix products on this
   machine against pipefsi's effective rate;
4. natural frequencies (System 1 to 1 kHz, a 100-element network), with a
   profile of what dominates;
5. peak memory of 10^5 frequencies on a 100-element model (fresh process).

and writes the tables with the ratios and the targets of the performance
issue to ``docs/performance.md``.
"""

from __future__ import annotations

import argparse
import os
import sys

_ARGS = argparse.ArgumentParser(description=__doc__.split("\n")[0])
_ARGS.add_argument("--quick", action="store_true", help="small sizes; print, do not write the doc")
_ARGS.add_argument("-o", "--output", default="docs/performance.md", help="markdown file to write")
_ARGS.add_argument("--threads", default="1", help="BLAS threads (default 1)")
_ARGS.add_argument("--memory-child", nargs=2, metavar=("N_ELEMENTS", "N_FREQ"),
                   help=argparse.SUPPRESS)
_ARGS.add_argument("--modes-child", nargs=2, metavar=("WHICH", "F_MAX"), help=argparse.SUPPRESS)

if __name__ == "__main__":
    _opts = _ARGS.parse_args()
    for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[_v] = _opts.threads

import math  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from datetime import datetime, timezone  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import models  # noqa: E402
import naive  # noqa: E402

import pipefsi as pf  # noqa: E402
from pipefsi.elements.straight import line_properties, max_wavenumber  # noqa: E402
from pipefsi.solve import frf  # noqa: E402
from pipefsi.solve.system import GlobalSystem  # noqa: E402

F_MIN, F_MAX = 1.0, 1000.0


# --------------------------------------------------------------------- helpers
def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--", "src"],
                               capture_output=True, text=True).stdout.split()
        dirty = [d for d in dirty if d.startswith("src/")]
    except OSError:
        head, dirty = "unknown", []
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "git": head + (f" with uncommitted changes in {', '.join(dirty)}" if dirty else ""),
            "numpy": np.__version__, "scipy": scipy.__version__,
            "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
            "load": os.getloadavg()}


def clock(fn, min_time: float = 0.0, max_repeat: int = 5):
    """Best wall time of ``fn()`` over repeats (repeats only while cheap)."""
    best = math.inf
    out = None
    total = 0.0
    for _ in range(max_repeat):
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        best = min(best, dt)
        total += dt
        if total >= min_time:
            break
    return best, out


def chain_case(n: int):
    m = models.chain(n)
    return m, f"N{n // 2}:fy", [f"N{n}:p", f"N{max(1, n // 3)}:ux"]


def system1_case():
    m = pf.io.load(ROOT / "examples" / "system1.toml")
    return m, "C2:fx", ["ACC:p", "C1:ux"]


def network_case(n: int, loops: bool):
    m = models.network(n, loops=loops)
    main = [nd.name for nd in m.nodes if nd.name.startswith("M")]
    return m, f"{main[len(main) // 3]}:fy", [f"{main[len(main) // 2]}:p", f"{main[-2]}:uz"]


def frf_run(model, excite, respond, n_freq, method="auto"):
    f = np.linspace(F_MIN, F_MAX, n_freq)
    if method == "auto":
        t, H = clock(lambda: pf.frequency_response(model, f, excite=excite, respond=respond),
                     min_time=2.0)
        return t, H
    sysm = GlobalSystem(model, 2 * np.pi * F_MAX)
    w = 2 * np.pi * f

    def go():
        return frf.solve_states(sysm, w, lambda ww: sysm.rhs(ww, excite)[:, :, None],
                                method=method)
    t, _ = clock(go, min_time=2.0)
    return t, None


def rel_diff(a: dict, b: dict, keys) -> float:
    """max over responses of max_f |a - b| / max_f |b| (norm-wise, per response)."""
    out = 0.0
    for k in keys:
        bb = np.asarray(b[k])
        d = np.abs(np.asarray(a[k]) - bb)
        if not np.all(np.isfinite(d)):
            return math.inf                  # the baseline failed (overflow) somewhere
        out = max(out, float(np.max(d) / np.max(np.abs(bb))))
    return out


def tmm_band(model, threshold: float = 8.0) -> float:
    """Largest frequency [Hz] with sum_e max|lambda_e| L_e <= threshold (TMM still accurate)."""
    props = {id(el.section): line_properties(el.section, model.fluid) for el in model.elements}

    def growth(fh):
        w = np.array([2 * np.pi * fh])
        return sum(float(max_wavenumber(props[id(el.section)], w)[0]) * model.length(el.name)
                   for el in model.elements)
    lo, hi = 0.1, F_MAX
    if growth(hi) <= threshold:
        return hi
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if growth(mid) <= threshold else (lo, mid)
    return lo


# --------------------------------------------------------------------- sections
def bench_frf(quick: bool, log):
    rows = []
    cases = [("System 1 example", *system1_case())]
    sizes = (10, 100) if quick else (10, 100, 1000)
    for n in sizes:
        cases.append((f"3-D chain, {n} elements", *chain_case(n)))
    cases.append(("tree network (tees), ~100 elements", *network_case(100, False)))
    cases.append(("network with loops, ~100 elements", *network_case(100, True)))
    freq_counts = (1000,) if quick else (1000, 10000)
    results = {}
    for label, model, excite, respond in cases:
        sysm = GlobalSystem(model, 2 * np.pi * F_MAX)
        method = "march" if frf.march_supported(sysm) else "sparse LU"
        ne = len(model.elements)
        for nfreq in freq_counts:
            if method == "sparse LU" and nfreq > 1000:
                continue
            if ne >= 1000 and nfreq > 1000 and quick:
                continue
            t, H = frf_run(model, excite, respond, nfreq)
            rows.append(dict(model=label, elements=ne, stations=sysm.n_stations, freqs=nfreq,
                             time=t, method=method))
            results[(label, nfreq)] = (t, H)
            log(f"  FRF {label:38s} {nfreq:6d} f: {t:8.2f} s  "
                f"{ne * nfreq / t:10.3g} el*f/s  ({method})")
        # previous solver: one sparse LU per frequency, on fewer frequencies
        n_old = 100 if ne <= 100 else 10
        t_old, _ = frf_run(model, excite, respond, n_old, method="splu")
        rows.append(dict(model=label, elements=ne, stations=sysm.n_stations, freqs=n_old,
                         time=t_old, method="sparse LU (previous)"))
        log(f"  old {label:38s} {n_old:6d} f: {t_old:8.2f} s  {ne * n_old / t_old:10.3g} el*f/s")
    return rows, cases, results


def bench_linearity(quick: bool, log):
    """Cost against model size (marginal cost from two sweep lengths) and sweep length."""
    rows = []
    ns = (10, 100, 1000) if quick else (10, 100, 1000, 10000)
    for n in ns:
        nf1, nf2 = (50, 100) if n >= 10000 else (500, 1000)
        t0 = time.perf_counter()
        model, excite, respond = chain_case(n)
        t_build = time.perf_counter() - t0
        t1, _ = frf_run(model, excite, respond, nf1)
        t2, _ = frf_run(model, excite, respond, nf2)
        marginal = (t2 - t1) / (n * (nf2 - nf1))
        rows.append(dict(kind="elements", elements=n, freqs=nf2, time=t2, build=t_build,
                         marginal=marginal, setup=max(0.0, t1 - marginal * n * nf1)))
        log(f"  linear in elements: {n:6d} el: {nf1} f {t1:.2f} s, {nf2} f {t2:.2f} s -> "
            f"{marginal * 1e6:.2f} us per element-frequency, set-up {rows[-1]['setup']:.2f} s "
            f"(model built in {t_build:.1f} s)")
    model, excite, respond = chain_case(100)
    for nfreq in ((100, 1000) if quick else (100, 1000, 10000)):
        t, _ = frf_run(model, excite, respond, nfreq)
        rows.append(dict(kind="frequencies", elements=100, freqs=nfreq, time=t, build=0.0))
        log(f"  linear in frequencies: 100 el, {nfreq:6d} f: {t:.2f} s "
            f"({t / (100 * nfreq) * 1e6:.2f} us per element-frequency)")
    return rows


def bench_naive(quick: bool, log, frf_results):
    rows = []
    cases = [("System 1 example", *system1_case(), 200, 100)]
    sizes = (10, 100) if quick else (10, 100, 1000)
    for n in sizes:
        cases.append((f"3-D chain, {n} elements", *chain_case(n),
                      {10: 100, 100: 20, 1000: 5}[n], {10: 20, 100: 2, 1000: 0}[n]))
    for label, model, excite, respond, n_tmm, n_dense in cases:
        # pipefsi and the TMM timed back to back (the machine's load drifts), same band;
        # the TMM's cost per frequency grows with expm's norm, so over the full band too
        t_pf = min(frf_results[(label, 1000)][0],
                   frf_run(model, excite, respond, 1000)[0]) / 1000.0
        f_t = np.linspace(F_MIN, F_MAX, n_tmm)
        t_tmm, _ = clock(lambda: naive.tmm_frf(model, f_t, excite, respond), min_time=1.0, max_repeat=2)
        t_tmm /= n_tmm
        # accuracy of the TMM where it is accurate (small growth), and where it is not
        fa = tmm_band(model)
        f_a = np.linspace(F_MIN, max(fa, 10.0 * F_MIN), 60)
        ref = pf.frequency_response(model, f_a, excite=excite, respond=respond)
        tm = naive.tmm_frf(model, f_a, excite, respond)
        d_tmm = rel_diff(tm, {k: ref[k].values for k in respond}, respond)
        f_hi = np.linspace(F_MIN, F_MAX, 60)
        ref_hi = pf.frequency_response(model, f_hi, excite=excite, respond=respond)
        tm_hi = naive.tmm_frf(model, f_hi, excite, respond)
        d_tmm_hi = rel_diff(tm_hi, {k: ref_hi[k].values for k in respond}, respond)
        row = dict(model=label, elements=len(model.elements), tmm=t_tmm, pipefsi=t_pf,
                   tmm_band=fa, d_tmm=d_tmm, d_tmm_full=d_tmm_hi, dense=None, d_dense=None)
        if n_dense:
            f_d = np.linspace(F_MIN, F_MAX, n_dense)
            t_d, dn = clock(lambda: naive.dense_frf(model, f_d, excite, respond), max_repeat=1)
            ref_d = pf.frequency_response(model, f_d, excite=excite, respond=respond)
            row["dense"] = t_d / n_dense
            row["d_dense"] = rel_diff(dn, {k: ref_d[k].values for k in respond}, respond)
        rows.append(row)
        log(f"  naive {label:30s} TMM {t_tmm * 1e3:8.2f} ms/f  pipefsi {t_pf * 1e3:8.3f} ms/f  "
            f"ratio {t_tmm / t_pf:7.1f}  diff(<= {fa:.0f} Hz) {d_tmm:.1e}  diff(1 kHz) {d_tmm_hi:.1e}"
            + (f"  dense {row['dense'] * 1e3:.1f} ms/f ratio {row['dense'] / t_pf:.0f} "
               f"diff {row['d_dense']:.1e}" if n_dense else ""))
    return rows


def bench_roofline(log, lin_rows):
    rng = np.random.default_rng(0)
    N = 20000
    A = rng.standard_normal((N, 14, 14)) + 1j * rng.standard_normal((N, 14, 14))
    B = rng.standard_normal((N, 14, 14)) + 1j * rng.standard_normal((N, 14, 14))
    t, _ = clock(lambda: A @ B, min_time=1.0, max_repeat=10)
    rate = N / t
    # pipefsi's effective rate on the largest chain at 1000 frequencies
    big = max((r for r in lin_rows if r["kind"] == "elements" and r["freqs"] == 1000),
              key=lambda r: r["elements"])
    eff = big["elements"] * big["freqs"] / big["time"]
    log(f"  stacked 14x14 complex products: {rate:.3g}/s ({rate * 8 * 14 ** 3 / 1e9:.2f} GFlop/s); "
        f"pipefsi {eff:.3g} element-frequencies/s = {rate / eff:.1f} products per element-frequency")
    return dict(rate=rate, gflops=rate * 8 * 14 ** 3 / 1e9, eff=eff, eff_model=big["elements"])


def bench_frf_profile(log):
    """Where the march spends its time (cProfile, chain of 100, 1000 frequencies)."""
    import cProfile
    import pstats
    model, excite, respond = chain_case(100)
    f = np.linspace(F_MIN, F_MAX, 1000)
    pr = cProfile.Profile()
    pr.enable()
    pf.frequency_response(model, f, excite=excite, respond=respond)
    pr.disable()
    st = pstats.Stats(pr)
    total = sum(v[3] for k, v in st.stats.items() if k[2] == "frequency_response")
    parts = {}
    for (fn, _, name), v in st.stats.items():
        if fn.endswith("frf.py") and name in ("_orthonormalise", "_step", "_node", "_project",
                                              "solve"):
            parts[name] = v[3] if name != "solve" else v[2]
        if name == "field_matrices":
            parts["field_matrices"] = parts.get("field_matrices", 0.0) + v[3]
        if name == "evaluate" and fn.endswith("quantities.py"):
            parts["evaluate"] = parts.get("evaluate", 0.0) + v[3]
        if name == "_coefficients" and fn.endswith("frf.py"):
            parts["_coefficients"] = v[3]
    log("  FRF profile (chain 100): " + ", ".join(f"{k} {v:.2f} s" for k, v in parts.items())
        + f" of {total:.2f} s")
    return dict(total=total, parts=parts)


def bench_modes(quick: bool, log):
    rows = []
    runs = [("system1", 300.0), ("system1", 1000.0)] + ([] if quick else [("network100", 50.0)])
    for which, fmax in runs:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--modes-child", which, str(fmax)]
        t0 = time.perf_counter()
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=1800,
                                 env=dict(os.environ))
            out = res.stdout.strip().splitlines()[-1] if res.stdout.strip() else res.stderr[-300:]
        except subprocess.TimeoutExpired:
            out = "timeout"
        dt = time.perf_counter() - t0
        rows.append(dict(which=which, fmax=fmax, wall=dt, out=out))
        log(f"  modes {which} to {fmax:.0f} Hz: {out}")
    return rows


def bench_contour_points(log):
    """Per-point cost of what the eigensolver needs: sparse LU vs the vectorised march."""
    import scipy.sparse.linalg as spl

    from pipefsi.solve.eigen import logdet
    model = system1_case()[0]
    sysm = GlobalSystem(model, 2 * np.pi * 2000.0)
    n = 512
    z = 2 * np.pi * (np.linspace(5.0, 1000.0, n) + 60.0j)
    rng = np.random.default_rng(0)
    V = rng.standard_normal((sysm.size, 16)) + 1j * rng.standard_normal((sysm.size, 16))
    k = 64
    t0 = time.perf_counter()
    data = sysm.values(z[:k])
    ref_ld, ref_x = [], []
    for i in range(k):
        lu = spl.splu(sysm.matrix(None, data[i]))
        ref_ld.append(logdet(lu))
        ref_x.append(lu.solve(V))
    t_splu = (time.perf_counter() - t0) / k
    frf.log_determinant(sysm, z[:4])
    t_ld, ld = clock(lambda: frf.log_determinant(sysm, z), max_repeat=1)
    t_x, X = clock(lambda: frf.solve_states(sysm, z, lambda w: np.broadcast_to(
        V, (w.shape[0],) + V.shape).copy()), max_repeat=1)
    d = ld[:k] - np.array(ref_ld)
    err_ld = float(np.abs(np.exp(d - d[0]) - 1).max())
    err_x = float(max(np.abs(X[i] - ref_x[i]).max() / np.abs(ref_x[i]).max() for i in range(k)))
    out = dict(n=n, splu=t_splu, ld=t_ld / n, solve=t_x / n, err_ld=err_ld, err_x=err_x)
    log(f"  contour points (System 1): splu+logdet+solve {t_splu * 1e3:.2f} ms/pt, march logdet "
        f"{out['ld'] * 1e3:.2f} ms/pt, march G^-1 V {out['solve'] * 1e3:.2f} ms/pt "
        f"(agree to {err_ld:.0e}, {err_x:.0e})")
    return out


def modes_child(which: str, fmax: float) -> None:
    import cProfile
    import pstats
    model = system1_case()[0] if which == "system1" else models.network(100)
    pr = cProfile.Profile()
    t0 = time.perf_counter()
    pr.enable()
    ds = pf.natural_frequencies(model, f_max=fmax)
    pr.disable()
    t = time.perf_counter() - t0
    st = pstats.Stats(pr)
    lu = sum(v[2] for k, v in st.stats.items() if "gstrf" in k[2])
    solve = sum(v[2] for k, v in st.stats.items() if "solve' of 'SuperLU" in k[2])
    values = sum(v[3] for k, v in st.stats.items() if k[2] == "values" and k[0].endswith("system.py")
                 and k[1] > 300)
    logdet = sum(v[3] for k, v in st.stats.items() if k[2] == "logdet")
    csc = sum(v[3] for k, v in st.stats.items() if k[2] == "__init__" and k[0].endswith("_compressed.py"))
    print(f"time {t:.2f} s; modes {ds.sizes['mode']}; LU {ds.attrs['n_factorisations']}; "
          f"splu {lu:.2f} s; LU solves {solve:.2f} s; values() {values:.2f} s; "
          f"logdet {logdet:.2f} s; csc_matrix {csc:.2f} s; "
          f"rest {t - lu - solve - values - logdet - csc:.2f} s")


def bench_memory(quick: bool, log):
    n_el, n_freq = (100, 10000) if quick else (100, 100000)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--memory-child", str(n_el), str(n_freq)]
    res = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ))
    line = res.stdout.strip().splitlines()[-1] if res.stdout.strip() else res.stderr[-500:]
    log(f"  memory: {line}")
    try:
        rss = float(line.split("peak RSS")[1].split("MiB")[0])
        base = float(line.split("baseline")[1].split("MiB")[0])
        t = float(line.split("time")[1].split("s")[0])
    except (IndexError, ValueError):
        rss = base = t = float("nan")
    return dict(elements=n_el, freqs=n_freq, rss=rss, base=base, time=t, line=line)


def _peak_rss_mib() -> float:
    """This process's peak resident memory (VmHWM; ru_maxrss survives exec on Linux)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory_child(n_el: int, n_freq: int) -> None:
    model, excite, respond = chain_case(n_el)
    pf.frequency_response(model, np.linspace(F_MIN, F_MAX, 10), excite=excite, respond=respond)
    base = _peak_rss_mib()
    f = np.linspace(F_MIN, F_MAX, n_freq)
    t0 = time.perf_counter()
    H = pf.frequency_response(model, f, excite=excite, respond=respond)
    t = time.perf_counter() - t0
    rss = _peak_rss_mib()
    full = n_freq * GlobalSystem(model, 2 * np.pi * F_MAX).size * 16 / 2 ** 20
    print(f"{n_el} elements, {n_freq} frequencies: peak RSS {rss:.0f} MiB (baseline {base:.0f} MiB "
          f"after a 10-frequency warm-up), time {t:.1f} s, result {H.nbytes / 2 ** 20:.1f} MiB; "
          f"all states at once would be {full:.0f} MiB")


# --------------------------------------------------------------------- report
PREFACE = """\
# Performance

Generated by `benchmarks/perf.py` (`make bench`, or
`.venv/bin/python benchmarks/perf.py`); every number below is measured in
that one run, on the machine described at the end. Do not edit by hand:
re-run the benchmark.

## How the forced response is computed

`pf.frequency_response` assembles nothing per frequency any more. For a model
whose elements form a tree (chains, tees, branches — no closed loops) it runs
a **stabilised march** vectorised over frequency (`solve/frf.py`): from the
leaves towards a root node, the states admissible at a station are kept as
`S = Y c + p` with `Y` an orthonormal 14×7 basis; each sub-segment maps it by
its closed-form field matrix (`T(h)`, or `T(-h)` when marching against the
element's direction), nodes combine the bases of their ends with their own
rows of `G`, and at the root a square system gives the coefficients, which
run back through the stored triangular factors. Because the basis is
re-orthonormalised (Gram–Schmidt, twice) whenever the bound on its condition
number would pass `exp(9)`, no digit is lost where the plain transfer-matrix
product loses all of them (Godunov's orthonormalisation; Ascher, Mattheij &
Russell, *Numerical Solution of Boundary Value Problems for ODEs*, §4.4).
Frequencies are the leading axis of every array; the Python loops run over
the structure (sub-segments, nodes), never over frequency. Field matrices are
evaluated once per distinct sub-segment length and frequency (`A`, its powers
and the roots are shared), each element's sub-segments are marched in its own
frame (rotations folded into constant node transfers), and memory is bounded
by chunks of frequencies (`frf.iter_states`; `frequency_response` evaluates
its responses chunk by chunk). Very big models keep only the bases at the
ends of blocks of 64 steps and march each block again on the way back (twice
the forward work, memory of one block). The same march gives `log det G`
(up to a constant) for many complex frequencies at once
(`frf.log_determinant`). Models with loops use the previous solver, one
sparse LU of the assembled `G` per frequency. Both solve the same `G`; the
tests (`tests/test_performance_paths.py`) check that they agree to 1e-9
(measured: 1e-14 … 3e-12) on chains, trees, orifices, accumulators, open
ends, every excitation kind, sources on every row and complex frequencies,
with and without block checkpoints, and that the log-determinant equals the
sparse LU's up to a constant (2e-13).
"""


def fmt_t(t: float) -> str:
    return f"{t:.3g}"


def _parse_modes(out: str) -> dict:
    vals = {}
    for part in out.split(";"):
        part = part.strip()
        for k in ("LU solves", "time", "modes", "LU", "splu", "values()", "logdet", "csc_matrix",
                  "rest"):
            if part.startswith(k + " "):
                vals[k] = part[len(k):].strip().removesuffix(" s")
                break
    return vals


def write_report(path: Path, info, frf_rows, lin_rows, naive_rows, roof, prof, modes_rows, mem,
                 started, elapsed, eig=None) -> str:
    L = [PREFACE]
    L.append("## 1. Forced response: throughput\n")
    L.append("`pf.frequency_response` wall time (system set-up and response evaluation "
             "included), frequencies evenly spaced over 1–1000 Hz, one excitation, two "
             "responses. *Previous* = the solver before this work, one `splu` per frequency "
             "after assembling `G` (`frf.solve_states(..., method=\"splu\")`, solve only, on "
             "fewer frequencies); it runs here with this work's faster assembly, so the gain "
             "over the code before this work is larger than the speed-up column shows. Models "
             "with loops use that same sparse-LU path.\n")
    L.append("| model | elements | stations | frequencies | solver | time [s] | frequencies/s | "
             "element-frequencies/s | µs per element-frequency |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for r in frf_rows:
        ef = r["elements"] * r["freqs"] / r["time"]
        L.append(f"| {r['model']} | {r['elements']} | {r['stations']} | {r['freqs']} | "
                 f"{r['method']} | {fmt_t(r['time'])} | {r['freqs'] / r['time']:.3g} | "
                 f"{ef:.3g} | {1e6 / ef:.3g} |")
    # speed-up over the previous solver
    L.append("\nSpeed-up over the previous solver (per frequency, same model):\n")
    L.append("| model | previous [ms/frequency] | now [ms/frequency] | speed-up |")
    L.append("|---|---|---|---|")
    for r in frf_rows:
        if r["method"] != "sparse LU (previous)":
            continue
        now = [q for q in frf_rows if q["model"] == r["model"] and q["freqs"] == 1000
               and q["method"] != "sparse LU (previous)"]
        if now:
            a = r["time"] / r["freqs"]
            b = now[0]["time"] / now[0]["freqs"]
            L.append(f"| {r['model']} | {a * 1e3:.3g} | {b * 1e3:.3g} | {a / b:.1f}× |")
    L.append("\n### Cost linear in elements and frequencies\n")
    L.append("3-D chains; *marginal* = (t(n2) − t(n1)) / (elements × (n2 − n1)) from two sweep "
             "lengths n1 < n2 (the set-up — building the system and the march plan — drops "
             "out); *set-up* = what remains of t(n1).\n")
    L.append("| elements | frequencies | time [s] | µs per element-frequency, total | "
             "µs per element-frequency, marginal | set-up [s] |")
    L.append("|---|---|---|---|---|---|")
    for r in lin_rows:
        tot = r["time"] / (r["elements"] * r["freqs"]) * 1e6
        marg = f"{r['marginal'] * 1e6:.3g}" if "marginal" in r else "—"
        setup = f"{r['setup']:.2f}" if "setup" in r else "—"
        L.append(f"| {r['elements']} | {r['freqs']} | {fmt_t(r['time'])} | {tot:.3g} | {marg} | "
                 f"{setup} |")
    L.append(f"\nChunks of {frf.CHUNK} frequencies at most, fewer for big models so that the "
             f"stored bases, factors and states stay below {frf.MEMORY // 2 ** 20} MiB; the "
             f"10^4-element chain keeps only block-end bases (twice the forward work).\n")
    L.append("## 2. Naive baselines\n")
    L.append("`benchmarks/naive.py`, written from PHYSICS.md: `A(ω)` typed in from the field "
             "equations (section coefficients from `pipefsi.elements.straight.line_properties`), "
             "`scipy.linalg.expm(A L)` field matrices, a Python loop over frequencies. **TMM**: the "
             "seed's transfer-matrix method (product of field and point matrices, the far end's "
             "7 conditions, a 7×7 dense solve). **Dense**: the same relations over sub-segments "
             "with `|λ| h ≤ 3` assembled into one dense global system per frequency, "
             "`numpy.linalg.solve`. Times per frequency over 1–1000 Hz. *Difference* = "
             "max over responses of max_f |H − H_pipefsi| / max_f |H_pipefsi|; the TMM is "
             "compared below the frequency where Σ max|λ| L over its elements reaches 8 (the "
             "product keeps its digits there) and, to show why it is not enough, up to 1 kHz.\n")
    L.append("| model | TMM [ms/f] | pipefsi [ms/f] | **speed-up vs TMM** | TMM accurate to [Hz] | "
             "difference there | TMM difference to 1 kHz | dense [ms/f] | speed-up vs dense | "
             "dense difference (1–1000 Hz) |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in naive_rows:
        dense = (f"{r['dense'] * 1e3:.3g} | {r['dense'] / r['pipefsi']:.0f}× | {r['d_dense']:.1e}"
                 if r["dense"] is not None else "— | — | —")
        band = (f"{r['tmm_band']:.0f}" if r["tmm_band"] >= 10 * F_MIN
                else "nowhere (difference over 1–10 Hz:)")
        L.append(f"| {r['model']} | {r['tmm'] * 1e3:.3g} | {r['pipefsi'] * 1e3:.3g} | "
                 f"**{r['tmm'] / r['pipefsi']:.1f}×** | {band} | {r['d_tmm']:.1e} | "
                 f"{r['d_tmm_full']:.1e} | {dense} |")
    L.append("\n## 3. Roofline\n")
    L.append(f"Stacked 14×14 complex matrix products (`numpy.matmul` on 20 000 stacked pairs): "
             f"**{roof['rate']:.3g} products/s** ({roof['gflops']:.2f} GFlop/s) on this machine. "
             f"pipefsi's forced response on the {roof['eff_model']}-element chain runs at "
             f"**{roof['eff']:.3g} element-frequencies/s**, i.e. one element at one frequency "
             f"costs as much as {roof['rate'] / roof['eff']:.1f} stacked 14×14 products. The "
             "seed's TMM needs at least one 14×14 product per element and frequency plus the "
             "`expm`; the stable march needs per element and frequency one 14×14 × 14×8 product "
             "per sub-segment and node (about 0.6 of a 14×14 product each), a Gram–Schmidt "
             "re-orthonormalisation of a 14×7 basis whenever the growth bound asks for it, and "
             "a triangular back-substitution.\n")
    if prof:
        parts = ", ".join(f"`{k}` {v:.2f} s" for k, v in prof["parts"].items())
        L.append(f"Profile of the march (chain of 100, 1000 frequencies, {prof['total']:.2f} s "
                 f"under cProfile): {parts}.\n")
    L.append("## 4. Natural frequencies\n")
    L.append("`pf.natural_frequencies` in a fresh process, profiled (cProfile adds a little). "
             "`solve/eigen.py` was not changed by this work; it gains from the faster assembly "
             "(`values()`) only.\n")
    keys = ["time", "modes", "LU", "splu", "LU solves", "values()", "logdet", "csc_matrix", "rest"]
    L.append("| model | band | " + " | ".join(k if k in ("modes", "LU") else f"{k} [s]"
                                              for k in keys) + " |")
    L.append("|---|---|" + "---|" * len(keys))
    for r in modes_rows:
        name = "System 1 example" if r["which"] == "system1" else "tree network, ~100 elements"
        vals = _parse_modes(r["out"])
        if vals:
            L.append(f"| {name} | 0–{r['fmax']:.0f} Hz | "
                     + " | ".join(vals.get(k, "") for k in keys) + " |")
        else:
            L.append(f"| {name} | 0–{r['fmax']:.0f} Hz | {r['out']} |" + " |" * (len(keys) - 1))
    L.append("\n*splu*: the sparse LU factorisations; *LU solves*: solves with their factors "
             "(Beyn's probes, inverse iteration); *values()*: the assembly of `G`'s data at the "
             "contour points; *logdet*: `eigen.logdet` (diagonal of `U`, permutation parities); "
             "*csc_matrix*: building the sparse matrices.\n")
    if eig:
        L.append(f"Per contour point on System 1 (complex frequencies, {eig['n']} points, system "
                 f"for 2 kHz): the sparse LU + `logdet` + a 16-column solve (what `eigen.py` does "
                 f"per point) {eig['splu'] * 1e3:.2f} ms; the march's vectorised "
                 f"`frf.log_determinant` {eig['ld'] * 1e3:.2f} ms, and `G^-1 V` for the 16 probes "
                 f"by the march {eig['solve'] * 1e3:.2f} ms; they agree with the sparse-LU "
                 f"values to {eig['err_ld']:.0e} (log det, up to a constant) and "
                 f"{eig['err_x']:.0e} (solutions).\n")
    L.append("## 5. Memory\n")
    L.append(f"`pf.frequency_response` of the {mem['elements']}-element chain at {mem['freqs']} "
             f"frequencies in a fresh process: {mem['line']}.\n")
    L.append("## 6. Targets\n")
    L.append(targets_text(naive_rows, lin_rows, modes_rows, mem, eig))
    L.append("## Machine and run\n")
    L.append(f"Code: commit {info['git']}. "
             f"CPU {info['cpu']}, {info['cores']} cores (shared with other jobs), Python "
             f"{info['python']}, NumPy {info['numpy']}, SciPy {info['scipy']}, BLAS threads "
             f"{info['blas_threads']}. Load average at the start "
             f"{' / '.join(f'{x:.1f}' for x in info['load'])}, at the end "
             f"{' / '.join(f'{x:.1f}' for x in os.getloadavg())} (other processes share the "
             f"cores: absolute times vary between runs, ratios within one run are the "
             f"comparison). Started {started}, took {elapsed / 60:.1f} min.\n")
    text = "\n".join(L)
    path.write_text(text)
    return text


def targets_text(naive_rows, lin_rows, modes_rows, mem, eig=None) -> str:
    out = []
    ratios = [(r["model"], r["tmm"] / r["pipefsi"]) for r in naive_rows]
    dense = [(r["model"], r["dense"] / r["pipefsi"]) for r in naive_rows if r["dense"]]
    met = all(x >= 100 for _, x in ratios)
    out.append(f"* **FRF ≥ 100× faster than the naive baseline: "
               f"{'met' if met else 'not met'} against the seed\'s TMM** "
               f"({', '.join(f'{m}: {x:.0f}×' for m, x in ratios)}); against the dense global "
               f"baseline {', '.join(f'{m}: {x:.0f}×' for m, x in dense)}. "
               + ("" if met else
                  "What stands in the way (roofline, sec. 3): the TMM does one `expm` and one 14×14 "
                  "product per element and frequency and is accurate only at low frequency; the "
                  "stable march costs several 14×14-product equivalents per element and frequency "
                  "in NumPy, where every small-matrix operation (Gram–Schmidt columns, stacked "
                  "14×14 × 14×8 products) is bound by memory traffic and call overhead rather "
                  "than by flops. Beating the TMM by 100× would need the march to cost less than "
                  "one 14×14 product per element-frequency, i.e. compiled kernels (Numba or C) "
                  "for the per-piece step and the orthonormalisation, or fewer stations "
                  "(longer sub-segments for the forced response)."))
    per_el = [r["marginal"] for r in lin_rows if r["kind"] == "elements"]
    per_f = [r["time"] / (r["elements"] * r["freqs"]) for r in lin_rows if r["kind"] == "frequencies"]
    big_f = [r["time"] / (r["elements"] * r["freqs"]) for r in lin_rows
             if r["kind"] == "frequencies" and r["freqs"] >= 1000]
    spread_el = max(per_el) / min(per_el)
    spread_f = max(big_f) / min(big_f) if big_f else 1.0
    ok = spread_el <= 2.5 and spread_f <= 2.5
    out.append(f"* **Cost linear in elements and frequencies: {'met' if ok else 'not met'}** "
               f"(marginal cost per element-frequency {min(per_el) * 1e6:.3g}–"
               f"{max(per_el) * 1e6:.3g} µs, a factor {spread_el:.2f}, from "
               f"{min(r['elements'] for r in lin_rows)} to "
               f"{max(r['elements'] for r in lin_rows)} elements — the largest model keeps only "
               f"block-end bases and marches each block twice; total cost "
               f"{min(per_f) * 1e6:.3g}–{max(per_f) * 1e6:.3g} µs per element-frequency from "
               f"{min(r['freqs'] for r in lin_rows if r['kind'] == 'frequencies')} to "
               f"{max(r['freqs'] for r in lin_rows if r['kind'] == 'frequencies')} frequencies, "
               f"a factor {spread_f:.2f} from 10^3 on; a 100-frequency sweep carries the fixed "
               f"set-up). Criterion used here: both factors at most 2.5.")
    s1 = [r for r in modes_rows if r["which"] == "system1" and r["fmax"] == 1000.0]
    if s1:
        try:
            t = float(s1[0]["out"].split("time")[1].split("s")[0])
        except (IndexError, ValueError):
            t = float("nan")
        v = _parse_modes(s1[0]["out"])
        per_pt = (t / float(v["LU"]) * 1e3) if v.get("LU") else float("nan")
        txt = (f"* **Modes of System 1 up to 1 kHz under 1 s: {'met' if t < 1 else 'not met'}** "
               f"({t:.1f} s, {v.get('LU', '?')} sparse LU factorisations, {per_pt:.2f} ms per "
               f"factorised point all included). What dominates (sec. 4): the factorisations "
               f"({v.get('splu', '?')} s) and their solves ({v.get('LU solves', '?')} s), the "
               f"per-point assembly `values()` ({v.get('values()', '?')} s), `logdet` "
               f"({v.get('logdet', '?')} s) and building the sparse matrices "
               f"({v.get('csc_matrix', '?')} s). Under 1 s needs both fewer points (the count "
               f"of ~{v.get('LU', '?')} points costs {per_pt:.2f} ms each) and a cheaper point: ")
        if eig:
            txt += (f"the march now gives `log det G` ({eig['ld'] * 1e3:.2f} ms per point) and "
                    f"`G^-1 V` for 16 probes ({eig['solve'] * 1e3:.2f} ms per point) vectorised "
                    f"over all points of an edge, against {eig['splu'] * 1e3:.2f} ms per point for "
                    f"the sparse LU route; using them in `solve/eigen.py` (phase from "
                    f"`frf.log_determinant`, moments from `frf.solve_states`) is a change to "
                    f"that module, not made here.")
        else:
            txt += "vectorised phase and moments (`frf.log_determinant`, `frf.solve_states`)."
        out.append(txt)
    if mem:
        ok = mem["rss"] < 1024
        out.append(f"* **10^5 frequencies on a 100-element model within 1 GiB: "
                   f"{'met' if ok else 'not met'}** (peak RSS {mem['rss']:.0f} MiB).")
    return "\n".join(out) + "\n"


def main(opts) -> int:
    started = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    t_start = time.perf_counter()
    info = machine()
    lines = []

    def log(s):
        print(s, flush=True)
        lines.append(s)
    log(f"pipefsi benchmark, {info['cpu']}, {info['cores']} cores, BLAS threads "
        f"{info['blas_threads']}, load {info['load']}")
    log("1. FRF throughput")
    frf_rows, _, frf_results = bench_frf(opts.quick, log)
    log("   linearity")
    lin_rows = bench_linearity(opts.quick, log)
    log("2. naive baselines")
    naive_rows = bench_naive(opts.quick, log, frf_results)
    log("3. roofline")
    roof = bench_roofline(log, lin_rows)
    prof = bench_frf_profile(log)
    log("4. modes")
    modes_rows = bench_modes(opts.quick, log)
    eig = bench_contour_points(log)
    log("5. memory")
    mem = bench_memory(opts.quick, log)
    elapsed = time.perf_counter() - t_start
    if not opts.quick:
        path = ROOT / opts.output
        write_report(path, info, frf_rows, lin_rows, naive_rows, roof, prof, modes_rows, mem,
                     started, elapsed, eig)
        log(f"wrote {path.relative_to(ROOT)} ({elapsed / 60:.1f} min)")
    else:
        print(targets_text(naive_rows, lin_rows, modes_rows, mem, eig))
    return 0


if __name__ == "__main__":
    if _opts.memory_child:
        memory_child(int(_opts.memory_child[0]), int(_opts.memory_child[1]))
        sys.exit(0)
    if _opts.modes_child:
        modes_child(_opts.modes_child[0], float(_opts.modes_child[1]))
        sys.exit(0)
    sys.exit(main(_opts))
