"""pipefsi performance benchmark (on demand, not part of ``make test``).

Run from the repository root::

    .venv/bin/python benchmarks/perf.py            # full run (10-20 min), writes docs/performance.md
    .venv/bin/python benchmarks/perf.py --quick    # smoke run (< 2 min), prints only
    .venv/bin/python benchmarks/perf.py --quick -o /tmp/perf.md   # ... and writes there

One run measures, side by side and on one machine (BLAS pinned to one
thread so that every column is computed alike):

* **pipefsi** (the code in ``src/``), through its public API
  (``pf.natural_frequencies``, ``pf.frequency_response``), in this process;
* **the previous solver**: the code of :data:`PREV_COMMIT`, the last commit
  with the station-level solver (march / sparse LU for the forced response,
  contour-integral eigensolver with a sparse LU per contour point).  This
  script checks it out into a temporary ``git worktree`` (outside the
  repository, removed at the end) and runs the same jobs through the same
  public API in a child process with ``PYTHONPATH=<worktree>/src``;
* the **naive baselines** of ``benchmarks/naive.py`` (the seed's
  transfer-matrix method and a dense global system, ``scipy.linalg.expm``
  field matrices, a Python loop over frequencies);
* a **plain beam finite-element model** (``benchmarks/fe_baseline.py``, the
  elements of the test oracle ``tests/oracles/fe_frame.py``) at 20 elements
  per metre and Richardson-extrapolated over 120/240 elements per metre;
* start-up of the command line and the design study
  ``examples/design_system1.py`` (subprocesses, wall time).

Every timing is reported beside a fixed NumPy **reference workload**
(``numpy.linalg.slogdet`` of 2000 stacked 42x42 complex matrices) measured in
the same process right before the section, so that a loaded machine neither
hides a gain nor fakes one; ratios ``time / reference`` are in the tables.
Times are in-process (interpreter start and imports excluded: each process
first runs a small warm-up model) unless stated otherwise.  The results and
the issue's targets are written to ``docs/performance.md``.
"""

from __future__ import annotations

import argparse
import os
import sys

_ARGS = argparse.ArgumentParser(description=__doc__.split("\n")[0])
_ARGS.add_argument("--quick", action="store_true",
                   help="small sizes, fewer repetitions; print, do not write the doc")
_ARGS.add_argument("-o", "--output", default=None,
                   help="markdown file to write (default docs/performance.md; with --quick, "
                        "nothing unless given)")
_ARGS.add_argument("--threads", default="1", help="BLAS threads (default 1)")
_ARGS.add_argument("--prev-src", default=None,
                   help="src/ directory of the previous solver to use instead of a temporary "
                        "worktree of PREV_COMMIT")
_ARGS.add_argument("--no-prev", action="store_true", help="skip the previous solver's column")
_ARGS.add_argument("--child", nargs=2, metavar=("JOBS", "OUT"), help=argparse.SUPPRESS)
_ARGS.add_argument("--report-from", default=None, help=argparse.SUPPRESS)

if __name__ == "__main__":
    _opts = _ARGS.parse_args()
    for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[_v] = _opts.threads

import json  # noqa: E402
import math  # noqa: E402
import pickle  # noqa: E402
import platform  # noqa: E402
import re  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from datetime import datetime, timezone  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import models  # noqa: E402

import pipefsi as pf  # noqa: E402

#: The last commit with the station-level solver (block-sparse system of all
#: sub-segment states, march / sparse LU for the forced response, contour-integral
#: eigensolver with one sparse LU per contour point): the "previous solver" column.
PREV_COMMIT = "7c4028e99714b613b3f8ebb1f0231b4428b9b671"

F_MIN, F_MAX = 1.0, 1000.0
#: the reference workload: slogdet of REF_BATCH stacked REF_N x REF_N complex matrices
REF_BATCH, REF_N = 2000, 42
#: its time per matrix when the issue's targets were written [s]
ISSUE_REF = 29e-6
#: the design study's grid time recorded in docs/studies.md [s]
DESIGN_RECORDED = 444.0


# ===================================================================== shared helpers
_REF_DATA = None


def reference_workload(repeat: int = 5) -> float:
    """Best time [s] of one ``slogdet`` of the stacked reference matrices (the whole batch)."""
    global _REF_DATA
    if _REF_DATA is None:
        rng = np.random.default_rng(12)
        _REF_DATA = (rng.standard_normal((REF_BATCH, REF_N, REF_N))
                     + 1j * rng.standard_normal((REF_BATCH, REF_N, REF_N)))
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        np.linalg.slogdet(_REF_DATA)
        best = min(best, time.perf_counter() - t0)
    return best


def clock(fn, min_time: float = 0.0, max_repeat: int = 3):
    """Best wall time of ``fn()`` and all times (repeats only while the total is below min_time)."""
    times, out = [], None
    for _ in range(max_repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        if sum(times) >= min_time:
            break
    return min(times), times, out


def make_case(spec: str, root: Path):
    """(model, excite, respond) of a benchmark model; ``root`` holds examples/ of that code."""
    kind, _, arg = spec.partition(":")
    if kind == "system1":
        # the System 1 example as it was when the issue set its targets (hose
        # with a constant loss factor; the example now has a causal hose), one
        # file for both solvers so that they solve the same model
        return pf.io.load(HERE / "system1_seed.toml"), "C2:fx", ["ACC:p", "C1:ux"]
    if kind == "chain":
        n = int(arg)
        return models.chain(n), f"N{n // 2}:fy", [f"N{n}:p", f"N{max(1, n // 3)}:ux"]
    if kind in ("tree", "loops"):
        m = models.network(int(arg), loops=kind == "loops")
        main = [nd.name for nd in m.nodes if nd.name.startswith("M")]
        return m, f"{main[len(main) // 3]}:fy", [f"{main[len(main) // 2]}:p", f"{main[-2]}:uz"]
    if kind == "fe":
        import fe_baseline
        return fe_baseline.cases()[int(arg)][1], None, None
    raise ValueError(spec)


CASE_LABELS = {"system1": "System 1 (damped, hose loss factor 0.1)", "tree:100": "tree network (tees), ~100 el.",
               "loops:100": "network with loops, ~100 el.", "fe:0": "L-shaped line (undamped)",
               "fe:1": "3-D tee (undamped)", "fe:2": "clamped 2 m pipe (undamped)"}


def label(spec: str) -> str:
    if spec.startswith("chain:"):
        return f"3-D chain, {int(spec[6:])} elements"
    return CASE_LABELS.get(spec, spec)


_MODELS: dict = {}


def cached_case(spec: str, root: Path):
    if spec not in _MODELS:
        t0 = time.perf_counter()
        _MODELS[spec] = make_case(spec, root) + (time.perf_counter() - t0,)
    return _MODELS[spec]


def warm_up() -> None:
    """Import and exercise everything once (lazy imports, first-call costs) on tiny models."""
    m = models.chain(2)
    pf.frequency_response(m, np.linspace(F_MIN, 100.0, 3), "N1:fy", ["N2:p", "N1:ux"])
    pf.natural_frequencies(m, 100.0)
    import fe_baseline
    pf.natural_frequencies(fe_baseline.cases()[2][1], 100.0)


#: alternating rounds of the measurements whose ratio is a target
PAIRED_ROUNDS = 5
#: networks of about these many elements, a tree and one with loops each,
#: whose forced responses are compared in alternating rounds (``--quick``:
#: the middle one), and the rounds at each size
LOOP_SIZES = (30, 100, 300)
LOOP_ROUNDS = {30: 15, 100: 15, 300: 9}
#: frequencies of each SuperLU reference solve (loops against trees, sec. 3)
SUPERLU_FREQS = 20
#: a ratio target is not judged where its section's reference workload took
#: more than this times the run's quietest one: a loaded machine slowed the
#: two sides of the ratio differently (the naive TMM, thousands of small
#: NumPy calls, lost 60 % where pipefsi lost 4 %, in one run)
LOADED_RATIO = 1.15


def cold_frf_time(model, nfreq: int, excite: str, respond) -> float:
    """Best time [s] of a forced response with the cache of symbolic plans
    emptied before each call (a model whose pattern the process has not
    solved before; numba's compiled kernels stay loaded)."""
    from pipefsi.solve import kernel
    f = np.linspace(F_MIN, F_MAX, nfreq)

    def once():
        kernel.clear_plan_cache()
        return pf.frequency_response(model, f, excite=excite, respond=respond)
    return clock(once, min_time=1.0, max_repeat=5)[0]


def run_job(job: dict, root: Path) -> dict:
    """One timed job through the public API (the same code for both solvers)."""
    kind = job["kind"]
    if kind == "ref":
        return {"ref": reference_workload()}
    model, excite, respond, t_build = cached_case(job["case"], root)
    out = {"elements": len(model.elements), "build": t_build}
    if kind == "frf":
        f = np.linspace(F_MIN, F_MAX, job["nfreq"])
        # one solve of the model first, untimed: the symbolic plan of its
        # pattern is then cached (as in any study, and as in every timed
        # repeat after the first), so that runs at n1 and n2 frequencies
        # pay the same set-up and their difference is the marginal cost
        pf.frequency_response(model, f[:2], excite=excite, respond=respond)
        t, times, H = clock(lambda: pf.frequency_response(model, f, excite=excite, respond=respond),
                            min_time=job.get("min_time", 2.0), max_repeat=job.get("repeat", 3))
        out.update(time=t, times=times, nfreq=int(f.size))
        if job.get("keep"):
            out["H"] = {k: np.asarray(H[k].values) for k in respond}
        if job.get("label"):
            out["method"] = _old_method(model)
        return out
    if kind == "modes":
        t, times, ds = clock(lambda: pf.natural_frequencies(model, job["fmax"]),
                             min_time=job.get("min_time", math.inf),
                             max_repeat=job.get("repeat", 1))
        om = np.asarray(ds.omega.values) if "omega" in ds else \
            2 * np.pi * np.asarray(ds.frequency.values, dtype=complex)
        out.update(time=t, times=times, omega=om, modes=int(om.size),
                   n_factorisations=int(ds.attrs.get("n_factorisations", -1)))
        return out
    raise ValueError(kind)


def _old_method(model) -> str:
    """Which forced-response path the previous solver takes (march on trees, sparse LU on loops)."""
    try:
        from pipefsi.solve import frf as old_frf
        from pipefsi.solve.system import GlobalSystem
        return "march" if old_frf.march_supported(GlobalSystem(model, 2 * np.pi * F_MAX)) \
            else "sparse LU"
    except Exception as exc:  # noqa: BLE001 -- a label only
        return f"? ({type(exc).__name__})"


def child_main(jobs_file: str, out_file: str) -> None:
    """Run a list of jobs (JSON) and pickle the results after each (the previous solver's side)."""
    jobs = json.loads(Path(jobs_file).read_text())
    root = Path(jobs["root"])
    results = {"pipefsi_file": pf.__file__, "version": getattr(pf, "__version__", "?"),
               "jobs": []}
    t0 = time.perf_counter()
    warm_up()
    results["warm_up"] = time.perf_counter() - t0
    for job in jobs["jobs"]:
        t1 = time.perf_counter()
        try:
            res = run_job(job, root)
        except Exception as exc:  # noqa: BLE001 -- reported, the run goes on
            res = {"error": f"{type(exc).__name__}: {exc}"}
        results["jobs"].append((job, res))
        with open(out_file, "wb") as fh:
            pickle.dump(results, fh)
        brief = {k: v for k, v in res.items() if k in ("time", "ref", "modes", "error", "method")}
        print(f"{job.get('case', job['kind'])} {job.get('nfreq', job.get('fmax', ''))}: "
              f"{brief} ({time.perf_counter() - t1:.1f} s)", flush=True)


# ===================================================================== the parent
def git(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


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
        mem = next(int(x.split()[1]) for x in Path("/proc/meminfo").read_text().splitlines()
                   if x.startswith("MemTotal")) / 2 ** 20
    except (OSError, StopIteration):
        mem = float("nan")
    head = git("rev-parse", "--short", "HEAD").stdout.strip() or "unknown"
    dirty = [ln[3:] for ln in git("status", "--porcelain", "--", "src").stdout.splitlines()]
    import scipy
    return {"cpu": cpu, "cores": os.cpu_count(), "mem": mem, "python": platform.python_version(),
            "platform": platform.platform(), "git": head, "dirty": dirty,
            "numpy": np.__version__, "scipy": scipy.__version__,
            "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
            "load": os.getloadavg()}


class Prev:
    """The previous solver: a temporary worktree of PREV_COMMIT and a child process on it."""

    def __init__(self, opts, log):
        self.log = log
        self.tmp = None
        self.src = None
        self.error = None
        if opts.no_prev:
            self.error = "skipped (--no-prev)"
            return
        if opts.prev_src:
            self.src = Path(opts.prev_src).resolve()
            self.root = self.src.parent
            return
        self.tmp = Path(tempfile.mkdtemp(prefix="pipefsi-prev-"))
        wt = self.tmp / "tree"
        r = git("worktree", "add", "--detach", str(wt), PREV_COMMIT)
        if r.returncode != 0:
            self.error = f"git worktree add failed: {r.stderr.strip()[-300:]}"
            log(f"  previous solver unavailable: {self.error}")
            return
        self.root = wt
        self.src = wt / "src"
        log(f"  previous solver: worktree of {PREV_COMMIT[:7]} at {wt}")

    def run(self, jobs: list[dict], timeout: float = 1800.0) -> dict:
        if self.src is None:
            return {"error": self.error, "jobs": []}
        tmp = Path(tempfile.mkdtemp(prefix="pipefsi-prev-jobs-"))
        jf, of = tmp / "jobs.json", tmp / "out.pkl"
        jf.write_text(json.dumps({"root": str(self.root), "jobs": jobs}))
        env = dict(os.environ, PYTHONPATH=str(self.src))
        cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(jf), str(of)]
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                             env=env, cwd=str(ROOT))
        timer = threading.Timer(timeout, p.kill)
        timer.start()
        tail = []
        for line in p.stdout:
            tail = (tail + [line.rstrip()])[-20:]
            self.log("  [previous] " + line.rstrip())
        p.wait()
        timer.cancel()
        res = {"jobs": []}
        if of.exists():
            with open(of, "rb") as fh:
                res = pickle.load(fh)
        if p.returncode != 0:
            res["error"] = f"child exited with {p.returncode}: " + " | ".join(tail[-3:])
        shutil.rmtree(tmp, ignore_errors=True)
        if not str(res.get("pipefsi_file", "")).startswith(str(self.src)):
            res["error"] = f"child imported pipefsi from {res.get('pipefsi_file')}, not {self.src}"
        return res

    def close(self):
        if self.tmp is not None:
            r = git("worktree", "remove", "--force", str(self.tmp / "tree"))
            if r.returncode != 0:
                self.log(f"  git worktree remove: {r.stderr.strip()}")
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None


def rel_diff(a: dict, b: dict, keys) -> tuple[float, float]:
    """(norm-wise, pointwise) relative difference of two FRF results.

    norm-wise: max over responses of max_f |a - b| / max_f |b|;
    pointwise: max over responses and frequencies of |a - b| / |b|.
    """
    nw = pw = 0.0
    for k in keys:
        bb = np.asarray(b[k])
        d = np.abs(np.asarray(a[k]) - bb)
        if not np.all(np.isfinite(d)):
            return math.inf, math.inf
        nw = max(nw, float(np.max(d) / np.max(np.abs(bb))))
        pw = max(pw, float(np.max(d / np.maximum(np.abs(bb), 1e-300))))
    return nw, pw


def modes_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |omega_a - omega_b| / |omega_b| of two eigenvalue lists in ascending order."""
    if a.size != b.size:
        return math.inf
    if a.size == 0:
        return 0.0
    a = a[np.lexsort((a.imag, a.real))]
    b = b[np.lexsort((b.imag, b.real))]
    return float(np.max(np.abs(a - b) / np.abs(b)))


def tmm_band(model, threshold: float = 8.0) -> float:
    """Largest frequency [Hz] with sum_e max|lambda_e| L_e <= threshold (TMM still accurate)."""
    from pipefsi.elements.straight import line_properties, max_wavenumber
    props = {id(el.section): line_properties(el.section, model.fluid) for el in model.elements}

    def growth(fh):
        w = np.array([2 * np.pi * fh])
        return sum(float(np.max(max_wavenumber(props[id(el.section)], w))) * model.length(el.name)
                   for el in model.elements)
    lo, hi = 0.1, F_MAX
    if growth(hi) <= threshold:
        return hi
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if growth(mid) <= threshold else (lo, mid)
    return lo


# ----------------------------------------------------------------- job lists
def modes_jobs(quick: bool) -> list[dict]:
    if quick:
        return [dict(kind="modes", case="system1", fmax=300.0, repeat=2),
                dict(kind="modes", case="fe:0", fmax=500.0, repeat=2)]
    return [dict(kind="modes", case="system1", fmax=300.0, repeat=3),
            dict(kind="modes", case="system1", fmax=1000.0, repeat=3),
            dict(kind="modes", case="fe:0", fmax=500.0, repeat=3),
            dict(kind="modes", case="tree:100", fmax=50.0, repeat=2),
            dict(kind="modes", case="fe:1", fmax=500.0, repeat=3),
            dict(kind="modes", case="fe:2", fmax=500.0, repeat=3)]


def frf_sizes(quick: bool):
    """(case, n1, n2): forced response at n1 and n2 frequencies (n2 is the throughput run)."""
    if quick:
        return [("system1", 100, 200), ("chain:10", 100, 200), ("chain:100", 50, 100),
                ("tree:100", 0, 100), ("loops:100", 0, 100)]
    return [("system1", 0, 1000), ("chain:10", 100, 1000), ("chain:100", 100, 1000),
            ("chain:1000", 100, 1000), ("tree:100", 0, 1000), ("loops:100", 0, 1000),
            ("chain:10000", 20, 200)]


def prev_frf_jobs(quick: bool) -> list[dict]:
    """The previous solver on fewer frequencies where it is slow; results kept for accuracy."""
    if quick:
        return [dict(kind="frf", case="system1", nfreq=200, keep=True, label=True),
                dict(kind="frf", case="chain:10", nfreq=200, keep=True, label=True),
                dict(kind="frf", case="loops:100", nfreq=20, keep=True, label=True)]
    return [dict(kind="frf", case="system1", nfreq=1000, keep=True, label=True, min_time=3),
            dict(kind="frf", case="chain:10", nfreq=1000, keep=True, label=True, min_time=3),
            dict(kind="frf", case="chain:100", nfreq=1000, keep=True, label=True, min_time=3),
            dict(kind="frf", case="chain:1000", nfreq=100, label=True, min_time=3),
            dict(kind="frf", case="chain:1000", nfreq=1000, keep=True, label=True, min_time=0),
            dict(kind="frf", case="tree:100", nfreq=1000, keep=True, label=True, min_time=3),
            dict(kind="frf", case="loops:100", nfreq=100, keep=True, label=True, min_time=3)]


# ----------------------------------------------------------------- sections
class Bench:
    def __init__(self, opts):
        self.opts = opts
        self.quick = opts.quick
        self.lines = []
        self.refs = []           # (section, seconds per batch)
        self.failures = []

    def log(self, s: str) -> None:
        print(s, flush=True)
        self.lines.append(s)

    def ref(self, section: str) -> float:
        r = reference_workload()
        self.refs.append((section, r))
        self.log(f"  reference workload ({section}): {r * 1e3:.1f} ms per batch = "
                 f"{r / REF_BATCH * 1e6:.1f} µs per {REF_N}x{REF_N} slogdet")
        return r

    # ---- natural frequencies, forced response (pipefsi)
    def new_modes(self):
        R = self.ref("natural frequencies, pipefsi")
        rows = []
        for job in modes_jobs(self.quick):
            try:
                res = run_job(job, ROOT)
            except Exception as exc:  # noqa: BLE001
                res = {"error": f"{type(exc).__name__}: {exc}"}
                self.failures.append(f"pipefsi modes {job['case']}: {res['error']}")
            res["ref"] = R
            rows.append((job, res))
            self.log(f"  modes {label(job['case']):32s} to {job['fmax']:6.0f} Hz: "
                     + (f"{res['time']:.3f} s (runs {', '.join(f'{t:.3f}' for t in res['times'])}), "
                        f"{res['modes']} modes, {res['n_factorisations']} factorisations"
                        if "error" not in res else res["error"]))
        return rows

    def new_frf(self):
        R = self.ref("forced response, pipefsi")
        rows = {}
        for case, n1, n2 in frf_sizes(self.quick):
            out = {"ref": R}
            try:
                for nf in (n1, n2):
                    if not nf:
                        continue
                    job = dict(kind="frf", case=case, nfreq=nf, keep=nf == n2,
                               min_time=5.0 if nf == n2 else 3.0)
                    out[nf] = run_job(job, ROOT)
                    out["elements"] = out[nf]["elements"]
                    out["build"] = out[nf]["build"]
                    r = out[nf]
                    self.log(f"  FRF {label(case):32s} {nf:6d} f: {r['time']:8.2f} s  "
                             f"{r['time'] / (r['elements'] * nf) * 1e6:8.2f} µs per "
                             f"element-frequency")
            except Exception as exc:  # noqa: BLE001
                out["error"] = f"{type(exc).__name__}: {exc}"
                self.failures.append(f"pipefsi FRF {case}: {out['error']}")
                self.log(f"  FRF {case}: {out['error']}")
            out["n1"], out["n2"] = n1, n2
            rows[case] = out
        # cost against the number of frequencies
        series = [("chain:10", (100, 1000, 10000))] if self.quick else \
            [("chain:10", (100, 1000, 10000)), ("chain:100", (100, 300, 1000, 3000))]
        freq_rows = []
        for case, counts in series:
            for nf in counts:
                have = rows.get(case, {}).get(nf)
                if self.quick and nf > 1000 and case != "chain:10":
                    continue
                r = have if have else run_job(dict(kind="frf", case=case, nfreq=nf,
                                                   min_time=5.0), ROOT)
                freq_rows.append(dict(case=case, elements=r["elements"], nfreq=nf, time=r["time"]))
                self.log(f"  FRF {label(case):32s} {nf:6d} f: {r['time']:8.2f} s  "
                         f"{r['time'] / (r['elements'] * nf) * 1e6:8.2f} µs per element-frequency")
        return rows, freq_rows

    def previous(self, prev: Prev):
        jobs = [dict(kind="ref")] + modes_jobs(self.quick)
        if not self.quick:
            for j in jobs:                           # the old eigensolver is slow: one run each
                j["repeat"] = 3 if j.get("case", "").startswith("fe:") else 1
        else:
            jobs = [dict(kind="ref"), dict(kind="modes", case="fe:0", fmax=500.0)]
        jobs += [dict(kind="ref")] + prev_frf_jobs(self.quick) + [dict(kind="ref")]
        t0 = time.perf_counter()
        res = prev.run(jobs)
        self.log(f"  previous solver: {time.perf_counter() - t0:.0f} s in its child process"
                 + (f"; ERROR {res['error']}" if res.get("error") else ""))
        if res.get("error"):
            self.failures.append(f"previous solver: {res['error']}")
        # attach each section's reference to its jobs
        out_modes, out_frf, refs = [], [], []
        R = math.nan
        for job, r in res.get("jobs", []):
            if job["kind"] == "ref":
                R = r.get("ref", math.nan)
                refs.append(R)
                continue
            r["ref"] = R
            if "error" in r:
                self.failures.append(f"previous {job['kind']} {job['case']}: {r['error']}")
            (out_modes if job["kind"] == "modes" else out_frf).append((job, r))
        return dict(modes=out_modes, frf=out_frf, refs=refs, error=res.get("error"),
                    warm_up=res.get("warm_up"), file=res.get("pipefsi_file"))

    def accuracy(self, new_modes, new_frf, prev):
        """New against previous: FRFs at the previous run's frequencies, natural frequencies."""
        frf_rows, mode_rows = [], []
        for job, r in prev["frf"]:
            if "H" not in r:
                continue
            case, nf = job["case"], job["nfreq"]
            model, excite, respond, _ = cached_case(case, ROOT)
            have = new_frf.get(case, {}).get(nf)
            if have and "H" in have:
                H = have["H"]
            else:
                f = np.linspace(F_MIN, F_MAX, nf)
                ds = pf.frequency_response(model, f, excite=excite, respond=respond)
                H = {k: ds[k].values for k in respond}
            nw, pw = rel_diff(H, r["H"], respond)
            # where the norm-wise difference is largest, and an independent third opinion there
            f = np.linspace(F_MIN, F_MAX, nf)
            worst = max(((float(np.max(np.abs(H[k] - r["H"][k])) / np.max(np.abs(r["H"][k]))),
                         k, int(np.argmax(np.abs(H[k] - r["H"][k])))) for k in respond))
            _, kw, iw = worst
            row = dict(case=case, nfreq=nf, normwise=nw, pointwise=pw, excite=excite,
                       responses=", ".join(respond), worst_f=float(f[iw]), worst_resp=kw,
                       dense_new=None, dense_old=None)
            if case in ("system1", "chain:10"):
                import naive
                try:
                    dn = naive.dense_frf(model, f[iw:iw + 1], excite, [kw])[kw][0]
                    scale = float(np.max(np.abs(r["H"][kw])))
                    row["dense_new"] = abs(dn - H[kw][iw]) / scale
                    row["dense_old"] = abs(dn - r["H"][kw][iw]) / scale
                except Exception as exc:  # noqa: BLE001 -- a check only
                    self.log(f"  dense check failed: {exc}")
            frf_rows.append(row)
            self.log(f"  accuracy FRF {label(case):32s} ({nf} f): {nw:.1e} norm-wise, "
                     f"{pw:.1e} pointwise; largest at {f[iw]:.4g} Hz ({kw})"
                     + (f"; dense baseline there: {row['dense_new']:.1e} from pipefsi, "
                        f"{row['dense_old']:.1e} from the previous solver"
                        if row["dense_new"] is not None else ""))
        new_by = {(j["case"], j["fmax"]): r for j, r in new_modes}
        for job, r in prev["modes"]:
            n = new_by.get((job["case"], job["fmax"]))
            if not n or "omega" not in n or "omega" not in r:
                continue
            d = modes_diff(n["omega"], r["omega"])
            mode_rows.append(dict(case=job["case"], fmax=job["fmax"], n_new=n["modes"],
                                  n_old=r["modes"], diff=d))
            self.log(f"  accuracy modes {label(job['case']):32s} to {job['fmax']:.0f} Hz: "
                     f"{n['modes']} / {r['modes']} modes, max |Δω|/|ω| {d:.1e}")
        return frf_rows, mode_rows

    def paired(self) -> dict:
        """Loops against trees at each of :data:`LOOP_SIZES` (``--quick``: the
        middle one): in each of the alternating rounds, the tree's forced
        response, the loops' (1000 frequencies each) and the tree's assembly
        and factor alone (:class:`FactorClock`), so that the ratios below are
        taken within a round (the machine's drift over minutes cancels in
        it).  Per round: the loops / tree time per element-frequency, and the
        cost of the loops' extra factor multiply-adds against the tree's
        (:func:`extra_work_cost`).  With the factors' multiply-adds and
        SuperLU's ratio on the same matrices."""
        R = self.ref("loops against trees")
        n = 1000
        rows = []
        for size in ((100,) if self.quick else LOOP_SIZES):
            try:
                rows.append(self._paired_size(size, n))
            except Exception as exc:  # noqa: BLE001 -- reported; the other sizes still run
                self.failures.append(f"loops against trees, ~{size} el.: "
                                     f"{type(exc).__name__}: {exc}")
        return dict(rows=rows, nfreq=n, ref=R)

    def _paired_size(self, size: int, n: int) -> dict:
        cases = (f"tree:{size}", f"loops:{size}")
        work = {c: factor_work(c) for c in cases}
        times = {c: [] for c in cases + ("factor",)}
        factor = FactorClock(cases[0], n)
        try:
            for _ in range(LOOP_ROUNDS[size]):
                for case in cases:
                    r = run_job(dict(kind="frf", case=case, nfreq=n, repeat=1), ROOT)
                    times[case].append(r["time"] / (r["elements"] * n))
                times["factor"].append(factor())
        finally:
            factor.close()
        t_tree, t_loops, t_fac = (np.array(times[c]) for c in cases + ("factor",))
        ratio = t_loops / t_tree
        cost = extra_work_cost(t_tree, t_loops, t_fac, work[cases[0]], work[cases[1]])
        models_ = [cached_case(c, ROOT)[0] for c in cases]
        q = lambda a: [float(x) for x in np.percentile(a, [25, 50, 75])]      # noqa: E731
        row = dict(size=size, elements=[len(m.elements) for m in models_],
                   loop_elements=sum(e.name.startswith("L") for e in models_[1].elements),
                   tree=float(t_tree.min()), loops=float(t_loops.min()),
                   factor=float(np.median(t_fac)), ratio=q(ratio), cost=q(cost),
                   best=float(t_loops.min() / t_tree.min()), rounds=len(ratio),
                   work_tree=work[cases[0]], work_loops=work[cases[1]],
                   superlu=superlu_ratio(cases))
        self.log(f"  loops / tree, ~{size} el. ({row['rounds']} alternating rounds, {n} f): "
                 f"{row['loops'] * 1e6:.3g} / {row['tree'] * 1e6:.3g} µs per "
                 f"element-frequency (best); ratio median {row['ratio'][1]:.3f} "
                 f"(IQR {row['ratio'][0]:.3f}–{row['ratio'][2]:.3f}); factor work "
                 f"{work[cases[1]]:.0f} / {work[cases[0]]:.0f}; tree's assembly and factor "
                 f"{row['factor'] * 1e6:.3g} µs; cost of the extra work against the tree's "
                 f"{row['cost'][1]:.2f} (IQR {row['cost'][0]:.2f}–{row['cost'][2]:.2f}); "
                 f"SuperLU {row['superlu']:.2f}")
        return row

    def naive(self, new_frf):
        import naive
        R = self.ref("naive baselines")
        rows = []
        cases = [("chain:10", 100, 20), ("system1", 200, 100)]
        if not self.quick:
            cases += [("chain:100", 20, 2), ("chain:1000", 5, 0)]
        for case, n_tmm, n_dense in cases:
            model, excite, respond, _ = cached_case(case, ROOT)
            nr = new_frf.get(case, {})
            n2 = nr.get("n2")
            if not n2 or n2 not in nr:
                continue
            t_pf = nr[n2]["time"] / n2
            t_cold = None
            f_t = np.linspace(F_MIN, F_MAX, n_tmm)
            tmm_once = lambda: naive.tmm_frf(model, f_t, excite, respond)  # noqa: E731
            if n2 * len(model.elements) <= 10 ** 5:
                # the TMM and pipefsi in alternating rounds, the best of each: a
                # drift of the machine's speed affects both alike
                t_tmm = math.inf
                for _ in range(PAIRED_ROUNDS):
                    t_tmm = min(t_tmm, clock(tmm_once)[0] / n_tmm)
                    r = run_job(dict(kind="frf", case=case, nfreq=n2, repeat=1), ROOT)
                    t_pf = min(t_pf, r["time"] / n2)
                t_cold = cold_frf_time(model, n2, excite, respond) / n2
            else:
                t_tmm = clock(tmm_once, min_time=2.0, max_repeat=5)[0] / n_tmm
            fa = tmm_band(model)
            f_a = np.linspace(F_MIN, max(fa, 10.0 * F_MIN), 60)
            ref = pf.frequency_response(model, f_a, excite=excite, respond=respond)
            d_tmm = rel_diff(naive.tmm_frf(model, f_a, excite, respond),
                             {k: ref[k].values for k in respond}, respond)[0]
            f_hi = np.linspace(F_MIN, F_MAX, 60)
            ref_hi = pf.frequency_response(model, f_hi, excite=excite, respond=respond)
            d_hi = rel_diff(naive.tmm_frf(model, f_hi, excite, respond),
                            {k: ref_hi[k].values for k in respond}, respond)[0]
            row = dict(case=case, elements=len(model.elements), tmm=t_tmm, pipefsi=t_pf, cold=t_cold,
                       tmm_band=fa, d_tmm=d_tmm, d_tmm_full=d_hi, dense=None, d_dense=None, ref=R)
            if n_dense:
                f_d = np.linspace(F_MIN, F_MAX, n_dense)
                t_d, _, dn = clock(lambda: naive.dense_frf(model, f_d, excite, respond),
                                   max_repeat=1)
                ref_d = pf.frequency_response(model, f_d, excite=excite, respond=respond)
                row["dense"] = t_d / n_dense
                row["d_dense"] = rel_diff(dn, {k: ref_d[k].values for k in respond}, respond)[0]
            rows.append(row)
            self.log(f"  naive {label(case):28s} TMM {t_tmm * 1e3:8.3f} ms/f, pipefsi "
                     f"{t_pf * 1e3:8.3f} ms/f: {t_tmm / t_pf:6.1f}x; TMM diff (<= {fa:.0f} Hz) "
                     f"{d_tmm:.1e}, (1 kHz) {d_hi:.1e}"
                     + (f"; dense {row['dense'] * 1e3:.1f} ms/f: {row['dense'] / t_pf:.0f}x, "
                        f"diff {row['d_dense']:.1e}" if n_dense else ""))
        return rows

    def fe(self):
        import fe_baseline
        R = self.ref("finite elements")
        dens, rich, rep = (20.0, (60.0, 120.0), 1) if self.quick else (20.0, (120.0, 240.0), 3)
        try:
            rows = fe_baseline.compare(dens, rich, repeat=rep, log=self.log)
        except Exception as exc:  # noqa: BLE001
            self.failures.append(f"FE baseline: {type(exc).__name__}: {exc}")
            self.log(f"  FE baseline failed: {exc}")
            rows = []
        for r in rows:
            r["ref"] = R
        return rows

    def startup(self, prev: Prev):
        R = self.ref("start-up")
        exe = Path(sys.executable).with_name("pipefsi")
        cmds = [("python -c pass (interpreter alone)", [sys.executable, "-c", "pass"], False),
                ("pipefsi --version", [str(exe), "--version"], True),
                ("pipefsi check examples/system1.toml",
                 [str(exe), "check", str(ROOT / "examples" / "system1.toml")], True)]
        rows = []
        for name, cmd, both in cmds:
            row = dict(name=name, ref=R)
            for which in ("new", "old"):
                if which == "old" and (not both or prev.src is None):
                    continue
                env = dict(os.environ)
                run = cmd
                if which == "old":
                    env["PYTHONPATH"] = str(prev.src)
                    # the example's causal hose is not in the old file format: the old
                    # code checks the same System 1 with the hose's loss factor
                    run = [str(HERE / "system1_seed.toml") if c.endswith("system1.toml") else c
                           for c in cmd]
                times, ok = [], True
                for _ in range(5):
                    t0 = time.perf_counter()
                    p = subprocess.run(run, capture_output=True, text=True, env=env, cwd=str(ROOT))
                    times.append(time.perf_counter() - t0)
                    ok &= p.returncode == 0
                row[which] = min(times) if ok else math.nan
                if not ok:
                    self.failures.append(f"start-up {name} ({which}): exit {p.returncode} "
                                         f"{p.stderr[-200:]}")
            rows.append(row)
            self.log(f"  start-up {name:40s} {row['new']:.3f} s"
                     + (f" (previous solver's code {row['old']:.3f} s)" if "old" in row else ""))
        return rows

    def design(self):
        R = self.ref("design study")
        out = dict(ref=R)
        with tempfile.TemporaryDirectory(prefix="pipefsi-design-") as tmp:
            t0 = time.perf_counter()
            p = subprocess.run([sys.executable, str(ROOT / "examples" / "design_system1.py"), tmp],
                               capture_output=True, text=True, cwd=str(ROOT), timeout=1800)
            out["wall"] = time.perf_counter() - t0
        txt = p.stdout
        out["ok"] = p.returncode == 0
        if not out["ok"]:
            self.failures.append(f"design study: exit {p.returncode}: {p.stderr[-300:]}")
        m = re.search(r"grid of (\d+) variants in (\d+) s", txt)
        out["variants"], out["grid"] = (int(m.group(1)), float(m.group(2))) if m else (0, math.nan)
        m = re.search(r"(\d+) evaluations, (\d+) s", txt)
        out["nm_evals"], out["nm_time"] = (int(m.group(1)), float(m.group(2))) if m else (0, math.nan)
        m = re.search(r"optimum: (.*)", txt)
        out["optimum"] = m.group(1).strip() if m else "?"
        out["grid_new"] = _parse_grid(txt)
        try:
            out["grid_recorded"] = _parse_grid((ROOT / "docs" / "studies.md").read_text())
        except OSError:
            out["grid_recorded"] = None
        g, h = out["grid_new"], out["grid_recorded"]
        out["grid_diff"] = float(np.max(np.abs(g - h))) if g is not None and h is not None \
            and g.shape == h.shape else math.nan
        self.log(f"  design study: grid of {out['variants']} variants in {out['grid']:.0f} s "
                 f"(printed by the script, whole seconds), Nelder-Mead {out['nm_evals']} "
                 f"evaluations in {out['nm_time']:.0f} s, whole script {out['wall']:.1f} s wall; "
                 f"grid vs docs/studies.md max |Δ margin| {out['grid_diff']:.2f} Hz")
        return out

    def profiles(self):
        """Top functions (internal time) of the forced response and of the eigensolver."""
        import cProfile
        import pstats
        out = []
        for name, fn in (
                ("forced response, 3-D chain of 1000, 20 frequencies",
                 lambda: _frf_call("chain:1000", 20)),
                ("natural frequencies, System 1 to 1 kHz",
                 lambda: pf.natural_frequencies(cached_case("system1", ROOT)[0], 1000.0))):
            pr = cProfile.Profile()
            t0 = time.perf_counter()
            pr.enable()
            fn()
            pr.disable()
            total = time.perf_counter() - t0
            st = pstats.Stats(pr)
            src = str(ROOT / "src" / "pipefsi")
            items = sorted(((k, v) for k, v in st.stats.items() if k[0].startswith(src)
                            and k[2] not in ("frequency_response", "natural_frequencies")),
                           key=lambda kv: -kv[1][3])[:10]
            top = [(f"{Path(k[0]).relative_to(src)}:{k[1]}({k[2]})", v[1], v[2], v[3])
                   for k, v in items]
            out.append(dict(name=name, total=total, top=top))
            self.log(f"  profile {name}: {total:.2f} s under cProfile; "
                     + "; ".join(f"{a} {c:.2f} s" for a, _, _, c in top[:4]))
        return out


def case_system(case: str):
    """The node system of a benchmark model as the forced response builds it
    (end stations, pieces sized for 1 kHz), made once per case."""
    if case not in _SYSTEMS:
        from pipefsi.solve.nodal import NodalSystem
        _SYSTEMS[case] = NodalSystem(cached_case(case, ROOT)[0], 2 * np.pi * F_MAX,
                                     stations="ends")
    return _SYSTEMS[case]


_SYSTEMS: dict = {}


def factor_work(case: str) -> float:
    """Complex multiply-adds of the forced response's ``L D L^T`` per element
    and frequency (``sum c (c + 1) / 2`` over the columns of ``L``, ``c``
    the column's entries below the diagonal): the work of the factor,
    independent of the machine (a loop's fill-in shows here)."""
    c = np.diff(case_system(case).elimination_plan.ldl.Lp)
    return float((c * (c + 1) // 2).sum()) / len(cached_case(case, ROOT)[0].elements)


class FactorClock:
    """Times the forced response's assembly and ``L D L^T`` of ``K`` alone
    (``solve_chunk`` with no right-hand side: no substitution, no residual)
    at ``n`` frequencies over 1–1000 Hz, with as many lanes as the forced
    response takes.  The source values and the work arrays are made once,
    here; each call times one pass [s per element-frequency].  Call
    :meth:`close` to give the work arrays back."""

    def __init__(self, case: str, n: int):
        from pipefsi.solve.kernel import LDLWorkspace, ldl_lanes, solve_chunk
        s = case_system(case)
        self._solve, self._plan = solve_chunk, s.elimination_plan
        self._vals = s.source_values(2 * np.pi * np.linspace(F_MIN, F_MAX, n).astype(complex))
        self._none = np.zeros((n, s.size, 0), dtype=complex)
        self._per = len(cached_case(case, ROOT)[0].elements) * n
        self._work = LDLWorkspace(self._plan, self._vals.shape[1], 0)
        if self._work.lanes != ldl_lanes(self._plan, self._vals.shape[1], 1):
            self.close()
            raise RuntimeError(f"{case}: the factor alone takes other lanes than the "
                               "forced response")
        self._solve(self._plan, self._vals[:32], self._none[:32], workspace=self._work)

    def __call__(self) -> float:
        t0 = time.perf_counter()
        self._solve(self._plan, self._vals, self._none, workspace=self._work)
        return (time.perf_counter() - t0) / self._per

    def close(self) -> None:
        self._work.release()


#: largest cost of the loops' extra factor work against the tree's rate
#: (:func:`extra_work_cost`) for the target "loops as fast as trees": the
#: fill also lengthens ``L`` (by 19 % at ~100 elements), whose forward and
#: back substitutions the factor's count leaves out, and the difference of
#: two times is noisier than either
EXTRA_COST_LIMIT = 1.15


def extra_work_cost(t_tree, t_loops, t_factor, w_tree: float, w_loops: float):
    """Cost of the loops' extra arithmetic against the tree's, per round:
    ``((t_loops - t_tree) / (w_loops - w_tree)) / (t_factor / w_tree)``, the
    loops' extra time per element-frequency per extra multiply-add of their
    factor, over the tree's assembly-and-factor time per multiply-add (1:
    the loops pay for their fill-in exactly what the tree pays for its
    factor, and nothing else).  Times [s per element-frequency], arrays of
    the rounds; works [multiply-adds per element-frequency]."""
    rate = np.asarray(t_factor) / w_tree
    return (np.asarray(t_loops) - np.asarray(t_tree)) / (w_loops - w_tree) / rate


def superlu_ratio(cases, rounds: int = 5) -> float:
    """Time per element-frequency of a general sparse direct solver,
    ``cases[1]`` over ``cases[0]``: ``scipy.sparse.linalg.splu`` (COLAMD
    order) and one solve of ``K(omega)`` at :data:`SUPERLU_FREQS`
    frequencies, the median of ``rounds`` alternating ratios: what a
    well-kept general solver pays for the loops, with its own order and
    fill-in."""
    import scipy.sparse.linalg as spl
    mats = [([case_system(case).matrix(2 * np.pi * f).tocsc()
              for f in np.linspace(F_MIN, F_MAX, SUPERLU_FREQS)],
             len(cached_case(case, ROOT)[0].elements)) for case in cases]

    def once(ms, ne):
        b = np.ones(ms[0].shape[0], dtype=complex)
        t0 = time.perf_counter()
        for M in ms:
            spl.splu(M, permc_spec="COLAMD", options=dict(SymmetricMode=True)).solve(b)
        return (time.perf_counter() - t0) / (len(ms) * ne)
    ratios = [once(*mats[1]) / once(*mats[0]) for _ in range(rounds)]
    return float(np.median(ratios))


def _frf_call(case: str, nf: int):
    model, excite, respond, _ = cached_case(case, ROOT)
    return pf.frequency_response(model, np.linspace(F_MIN, F_MAX, nf), excite=excite,
                                 respond=respond)


def _parse_grid(text: str):
    """The 6x6 margin grid printed by examples/design_system1.py (first one in ``text``)."""
    lines = text.splitlines()
    for i, ln in enumerate(lines):
        if ln.strip().startswith("hose \\ clamp"):
            rows = []
            for row in lines[i + 1:i + 7]:
                parts = row.split()
                try:
                    rows.append([float(x) for x in parts[1:]])
                except ValueError:
                    return None
            try:
                return np.array(rows)
            except ValueError:
                return None
    return None


# ===================================================================== report
def f3(x: float) -> str:
    if x is None or not np.isfinite(x):
        return "—"
    return f"{x:.3g}"


def met(ok: bool) -> str:
    return "**met**" if ok else "**not met**"


def norm(t: float, R: float) -> float:
    """``t`` scaled to the machine speed of the issue (reference at ISSUE_REF per matrix)."""
    return t * ISSUE_REF * REF_BATCH / R


class Report:
    """Collects the measurements and derives the targets (used by both the doc and --quick)."""

    def __init__(self, b: Bench, info, modes_new, frf_new, freq_rows, prev, acc, naive_rows,
                 fe_rows, start_rows, design, profiles, paired=None):
        self.b, self.info = b, info
        self.paired = paired
        self.modes_new, self.frf_new, self.freq_rows = modes_new, frf_new, freq_rows
        self.prev, self.acc = prev, acc
        self.naive_rows, self.fe_rows = naive_rows, fe_rows
        self.start_rows, self.design_res, self.profiles = start_rows, design, profiles

    # ---------------------------------------------------------- targets
    def _mode(self, case, fmax, new=True):
        rows = self.modes_new if new else self.prev["modes"]
        for j, r in rows:
            if j["case"] == case and j["fmax"] == fmax and "time" in r:
                return r
        return None

    def _prev_frf(self, case, nfreq=None):
        """The previous solver's run of ``case`` (at ``nfreq``, else its longest sweep)."""
        best = (None, None)
        for j, r in self.prev["frf"]:
            if j["case"] == case and "time" in r and (nfreq is None or j["nfreq"] == nfreq):
                if best[0] is None or j["nfreq"] > best[0]["nfreq"]:
                    best = (j, r)
        return best

    def prev_marginal(self, case):
        """The previous solver's marginal cost per element-frequency from its two sweeps."""
        runs = sorted(((j["nfreq"], r) for j, r in self.prev["frf"]
                       if j["case"] == case and "time" in r), key=lambda x: x[0])
        if len(runs) < 2 or runs[0][0] == runs[-1][0]:
            return None
        (n1, r1), (n2, r2) = runs[0], runs[-1]
        return (r2["time"] - r1["time"]) / (r1["elements"] * (n2 - n1))

    def new_marginal(self, case):
        r = self.frf_new.get(case, {})
        n1, n2 = r.get("n1"), r.get("n2")
        if not n1 or n1 not in r or n2 not in r:
            return None
        return (r[n2]["time"] - r[n1]["time"]) / (r["elements"] * (n2 - n1))

    def per_elf(self, case, new=True):
        """(µs per element-frequency, reference) of the throughput run."""
        if new:
            r = self.frf_new.get(case, {})
            n2 = r.get("n2")
            if n2 in r:
                return r[n2]["time"] / (r["elements"] * n2), r["ref"]
            return None, None
        j, r = self._prev_frf(case)
        if r is None:
            return None, None
        return r["time"] / (r["elements"] * j["nfreq"]), r["ref"]

    def loops_section(self) -> str:
        """Sec. 3's table of loops against trees (from :meth:`Bench.paired`)."""
        rows = [r for r in ((self.paired or {}).get("rows") or []) if "cost" in r]
        if not rows:
            return "\n### Loops against trees\n\nNot measured (failed).\n"
        L = ["\n### Loops against trees\n",
             "The benchmark's networks (`benchmarks/models.py`, `network`): a 3-D main line "
             "with a side branch of two pipes at every fifth node; *with loops*, every third "
             "branch is joined to the one before by a pipe, which closes a loop of eight nodes. "
             "Both take the same path (one node system, one sparse `L D Lᵀ` per frequency). "
             f"Each round solves the tree and then the network with loops ({self.paired['nfreq']}"
             " frequencies each), and times the tree's assembly and factor alone "
             "(`solve_chunk` with no right-hand side); the ratios are taken within a round (the "
             "machine's drift over minutes cancels in it), their median and interquartile "
             "range over the rounds are given. *Ratio* = loops / tree in µs per "
             "element-frequency; *best* = the ratio of the two sides' best rounds. *Factor "
             "work* = complex multiply-adds of the factor per element-frequency (Σ c(c+1)/2 "
             "over the columns of `L`). *Cost of the extra work* = the loops' extra µs per "
             "element-frequency per extra multiply-add, over the tree's assembly-and-factor µs "
             "per multiply-add: 1 when the loops pay for their extra arithmetic at the tree's "
             "rate and for nothing else.\n",
             "Why the loops need extra arithmetic at all: a graph has an elimination order "
             "without fill-in only if it is chordal. A tree is (eliminated from its leaves, "
             "each node has one neighbour left); a loop of four or more nodes without a chord "
             "is not: in any order, the first of its nodes to go has its two neighbours on the "
             "loop still there, and they end up joined (fill-in). At the level of single unknowns (blocks of 2 to 10 "
             "per node, coupled sparsely) the trees' patterns fill in too; the loops' pattern "
             "contains the tree's, so in any one order the loops' factor contains the tree's. "
             "The order used is the cheaper of the block order and reverse Cuthill–McKee. "
             f"*SuperLU* = the time ratio of `scipy.sparse.linalg.splu` (COLAMD) and one solve "
             f"of the same `K(ω)` at {SUPERLU_FREQS} frequencies: what a general sparse direct "
             "solver pays for the loops, with its own order and fill.\n",
             "| size | elements (tree, loops) | pipes closing loops | µs per element-frequency, "
             "tree / loops (best) | ratio: median (IQR) | best | factor work, tree / loops "
             "(ratio) | tree's assembly and factor [µs] | cost of the extra work: median (IQR) "
             "| rounds | SuperLU ratio |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            a, c = r["ratio"], r["cost"]
            L.append(f"| ~{r['size']} | {r['elements'][0]}, {r['elements'][1]} | "
                     f"{r['loop_elements']} | {r['tree'] * 1e6:.3g} / {r['loops'] * 1e6:.3g} | "
                     f"{a[1]:.3f} ({a[0]:.3f}–{a[2]:.3f}) | {r['best']:.3f} | "
                     f"{r['work_tree']:.0f} / {r['work_loops']:.0f} "
                     f"({r['work_loops'] / r['work_tree']:.2f}) | {r['factor'] * 1e6:.3g} | "
                     f"{c[1]:.2f} ({c[0]:.2f}–{c[2]:.2f}) | {r['rounds']} | "
                     f"{r['superlu']:.2f} |")
        return "\n".join(L) + "\n"

    def linearity(self):
        """Marginal cost per element-frequency of each chain: the slope of
        ``t = set-up + marginal * elements * n`` fitted to every run of that
        chain (sec. 3's two and the frequency series), each weighted by
        ``1 / t`` (the runs' noise is relative); with two runs, their
        difference quotient."""
        rows = []
        for case, r in self.frf_new.items():
            if not case.startswith("chain:") or not r.get("n1") or r["n1"] not in r \
                    or r["n2"] not in r:
                continue
            runs = {r["n1"]: r[r["n1"]]["time"], r["n2"]: r[r["n2"]]["time"]}
            runs.update({x["nfreq"]: x["time"] for x in self.freq_rows if x["case"] == case})
            n = r["elements"]
            nf = np.array(sorted(runs), dtype=float)
            tt = np.array([runs[k] for k in sorted(runs)])
            A = np.column_stack([np.ones_like(nf), n * nf]) / tt[:, None]
            (setup, marg), *_ = np.linalg.lstsq(A, np.ones_like(tt), rcond=None)
            n1, n2 = int(nf[0]), int(nf[-1])
            rows.append(dict(elements=n, n1=n1, n2=n2, t1=tt[0], t2=tt[-1], marginal=marg,
                             total=tt[-1] / (n * n2), setup=max(0.0, setup), runs=len(runs),
                             build=r["build"]))
        return sorted(rows, key=lambda x: x["elements"])

    def loaded(self, R) -> str:
        """Why a ratio measured beside the reference time ``R`` is not judged
        (the machine was loaded then: :data:`LOADED_RATIO`), or ``""``."""
        quiet = min((r for _, r in self.b.refs), default=None)
        if R is None or quiet is None or R <= LOADED_RATIO * quiet:
            return ""
        return (f"NOT JUDGED: the machine was loaded in this section (reference workload "
                f"{R / REF_BATCH * 1e6:.3g} µs per matrix against the run's quietest "
                f"{quiet / REF_BATCH * 1e6:.3g} µs, over {LOADED_RATIO:g}×); re-run. ")

    def targets(self) -> list[dict]:
        T = []

        def add(name, target, value, unit, ok, R=None, normed=None, ok_norm=None, note=""):
            T.append(dict(name=name, target=target, value=value, unit=unit, ok=ok, R=R,
                          normed=normed, ok_norm=ok_norm, note=note))
        for case, fmax, limit, what in (("system1", 300.0, 0.3, "System 1 (damped) to 300 Hz"),
                                        ("system1", 1000.0, 1.0, "System 1 (damped) to 1 kHz"),
                                        ("fe:0", 500.0, 0.1, "undamped L-shaped line to 500 Hz"),
                                        ("tree:100", 50.0, 1.0,
                                         "damped 100-element tree to 50 Hz")):
            r = self._mode(case, fmax)
            if r is None:
                continue
            nt = norm(r["time"], r["ref"])
            o = self._mode(case, fmax, new=False)
            note = (f"previous solver {o['time']:.2f} s ({o['time'] / r['time']:.0f}× slower)"
                    if o else "")
            add(f"natural frequencies, {what}", f"≤ {limit:g} s", r["time"], "s",
                r["time"] <= limit, r["ref"], nt, nt <= limit, note)
        # forced response against the naive TMM, 10-element chain
        for row in self.naive_rows:
            if row["case"] == "chain:10":
                x = row["tmm"] / row["pipefsi"]
                m = self.new_marginal("chain:10")
                marg = (f"; one more frequency point (set-up excluded, the marginal cost of "
                        f"sec. 3): {m * 10 * 1e3:.3g} ms, {row['tmm'] / (m * 10):.0f}×"
                        if m and m > 0 else "")
                cold = (f"; with the cache of symbolic plans emptied before each call "
                        f"(a pattern not solved before): {row['cold'] * 1e3:.3g} ms, "
                        f"{row['tmm'] / row['cold']:.0f}×" if row.get("cold") else "")
                why = self.loaded(row.get("ref"))
                add("forced response vs the naive TMM per frequency, 10-element chain",
                    "≥ 100×", x, "×", x >= 100 and not why,
                    note=why + f"TMM {row['tmm'] * 1e3:.3g} ms, pipefsi {row['pipefsi'] * 1e3:.3g} ms "
                         "per frequency, set-up included (the plan cache warm, as in any "
                         "study: sec. 3), 1000 frequencies (same process, back to back)"
                         + cold + marg)
        # against the previous march, 1000-element chain
        a, Ra = self.per_elf("chain:1000")
        b, Rb = self.per_elf("chain:1000", new=False)
        if a and b:
            x = b / a
            xr = (b / Rb) / (a / Ra)
            ma, mb = self.new_marginal("chain:1000"), self.prev_marginal("chain:1000")
            j, _ = self._prev_frf("chain:1000")
            add("forced response vs the previous march per element-frequency, 1000-el. chain",
                "≥ 10×", x, "×", x >= 10, None, xr, xr >= 10,
                f"{j['nfreq']} frequencies, set-up included: previous {b * 1e6:.3g} µs, now "
                f"{a * 1e6:.3g} µs per element-frequency"
                + (f"; marginal (set-up excluded): previous {mb * 1e6:.3g} µs, now "
                   f"{ma * 1e6:.3g} µs, {mb / ma:.2g}×" if ma and mb and ma > 0 else ""))
        # loops as fast as trees per unit of arithmetic (sec. 3, loops against trees)
        rows = (self.paired or {}).get("rows") or []
        mid = next((r for r in rows if r["size"] == 100 and "cost" in r), None)
        name = ("loops as fast as trees per unit of arithmetic (the loops' extra µs per "
                "element-frequency per extra multiply-add of their factor, against the tree's "
                "assembly-and-factor µs per multiply-add, ~100 el.)")
        if mid is None:
            add(name, f"≤ {EXTRA_COST_LIMIT:g}", math.nan, "", False,
                note="NOT MEASURED (the section failed or is missing): not met")
        else:
            why = self.loaded(self.paired.get("ref"))
            every = all(r["cost"][1] <= EXTRA_COST_LIMIT for r in rows)
            at = ", ".join(f"{r['cost'][1]:.2f} (~{r['size']} el.)" for r in rows)
            ratios = ", ".join(f"{r['ratio'][1]:.2f} against {r['work_loops'] / r['work_tree']:.2f}"
                               f" (~{r['size']} el.)" for r in rows)
            within = [f"~{r['size']}" for r in rows if r["ratio"][1] <= 1.25]
            beyond = [f"~{r['size']}" for r in rows if r["ratio"][1] > 1.25]
            add(name, f"≤ {EXTRA_COST_LIMIT:g}", mid["cost"][1], "", bool(every) and not why,
                note=why + "equal times per element-frequency are out of reach of a direct "
                     "elimination, whose factor of these networks with loops needs more "
                     "operations than the trees' (sec. 3, loops against trees); so the target "
                     "is that the loops pay for that arithmetic at the tree's rate and for "
                     f"nothing else (1 = exactly; met only if ≤ {EXTRA_COST_LIMIT:g} at every "
                     f"size): {at}; the median of {mid['rounds']} alternating rounds (IQR "
                     f"{mid['cost'][0]:.2f}–{mid['cost'][2]:.2f} at ~100 el.). Time per "
                     f"element-frequency, loops / tree, against the ratio of the factors' "
                     f"multiply-adds: {ratios}; within 25 % at "
                     + (", ".join(within) or "none of the sizes")
                     + (f", not at {', '.join(beyond)} el." if beyond else " el.")
                     + " SuperLU's ratio on the same matrices: "
                     + ", ".join(f"{r['superlu']:.2f}" for r in rows))
        lin = self.linearity()
        if len(lin) >= 2:
            m = [x["marginal"] for x in lin]
            # a marginal <= 0 means the set-up's noise swamped the solve: not measured
            s = max(m) / min(m) if min(m) > 0 else math.nan
            su = [x["setup"] / x["elements"] for x in lin if x["elements"] >= 100]
            add(f"cost linear in elements ({lin[0]['elements']} → {lin[-1]['elements']}): "
                "spread of the marginal µs per element-frequency",
                "≤ 2.5", s, "", bool(s <= 2.5),
                note=("a marginal ≤ 0 (noise): not measured; " if not s == s else "")
                + "marginal " + ", ".join(f"{x['elements']}: {x['marginal'] * 1e6:.3g} µs "
                                             f"({x['runs']} sweeps, {x['n1']}–{x['n2']} f)"
                                             for x in lin)
                + ("; set-up per element " + ", ".join(
                    f"{x['elements']}: {x['setup'] / x['elements'] * 1e3:.3g} ms" for x in lin
                    if x["elements"] >= 100) if su else ""))
        fr = self.freq_rows
        spreads = []
        for case in sorted({x["case"] for x in fr}):
            rows = sorted((x for x in fr if x["case"] == case), key=lambda x: x["nfreq"])
            per = [x["time"] / (x["elements"] * x["nfreq"]) for x in rows if x["nfreq"] >= 1000]
            if len(per) >= 2:
                spreads.append((case, max(per) / min(per), rows))
        if spreads:
            s = max(x[1] for x in spreads)
            add("cost linear in frequencies: spread of µs per element-frequency from 10^3 "
                "frequencies on", "≤ 2.5", s, "", s <= 2.5,
                note="; ".join(f"{label(c)}: " + ", ".join(
                    f"{x['nfreq']} f {x['time'] / (x['elements'] * x['nfreq']) * 1e6:.3g} µs"
                    for x in rows) for c, _, rows in spreads))
        frf_acc, mode_acc = self.acc
        if frf_acc or mode_acc:
            a = max([x["normwise"] for x in frf_acc] or [0.0])
            b = max([x["diff"] for x in mode_acc] or [0.0])
            add("accuracy: equal to the previous solver (max relative difference)", "≤ 1e-9",
                max(a, b), "", max(a, b) <= 1e-9,
                note=f"FRFs {a:.1e} (norm-wise, {len(frf_acc)} models), natural frequencies "
                     f"{b:.1e} ({len(mode_acc)} models)")
        for row in self.start_rows:
            if row["name"].startswith("pipefsi"):
                nt = norm(row["new"], row["ref"])
                add(f"start-up: `{row['name']}` (subprocess wall, best of 5)", "< 0.4 s",
                    row["new"], "s", row["new"] < 0.4, row["ref"], nt, nt < 0.4,
                    f"previous code {row['old']:.3f} s" if "old" in row else "")
        d = self.design_res
        if d and np.isfinite(d.get("grid", math.nan)):
            lim = DESIGN_RECORDED / 20
            nt = norm(d["grid"], d["ref"])
            add("examples/design_system1.py: its 36-variant grid", f"≤ {lim:.1f} s (444 s / 20)",
                d["grid"], "s", d["grid"] <= lim, d["ref"], nt, nt <= lim,
                f"{DESIGN_RECORDED / max(d['grid'], 0.5):.0f}× faster than recorded "
                f"(whole script {d['wall']:.1f} s)")
        return T

    def targets_markdown(self) -> str:
        L = ["| target | required | measured | time / reference | at the issue's reference "
             "speed | met? | notes |", "|---|---|---|---|---|---|---|"]
        for t in self.targets():
            v = f"{t['value']:.3g} {t['unit']}".strip() if t["unit"] != "" else f"{t['value']:.3g}"
            if t["unit"] == "×":
                v = f"{t['value']:.3g}×"
            r = f"{t['value'] / t['R']:.3g}" if t["R"] else "—"
            if t["normed"] is None:
                nn = "—"
            else:
                nn = f"{t['normed']:.3g}" + ("×" if t["unit"] == "×" else " s")
                if t["unit"] == "×":
                    nn += " (speed-up of the reference-scaled times)"
            ok = met(t["ok"])
            if t["ok_norm"] is not None and t["ok_norm"] != t["ok"]:
                ok += f" ({'met' if t['ok_norm'] else 'not met'} at the issue's reference speed)"
            L.append(f"| {t['name']} | {t['target']} | {v} | {r} | {nn} | {ok} | {t['note']} |")
        return "\n".join(L) + "\n"

    def summary_text(self) -> str:
        out = []
        for t in self.targets():
            out.append(f"  {'MET    ' if t['ok'] else 'NOT MET'} {t['name']}: {t['value']:.3g}"
                       f"{t['unit'] if t['unit'] in ('', '×') else ' ' + t['unit']} "
                       f"(required {t['target']})"
                       + (f"; at the issue's reference speed {t['normed']:.3g}"
                          if t["normed"] is not None else "") + (f"; {t['note']}" if t['note'] else ""))
        return "\n".join(out)

    # ---------------------------------------------------------- document
    def write(self, path: Path, started: str, elapsed: float, load_end) -> str:
        info = self.info
        L = [PREFACE]
        refs = self.b.refs
        rmin, rmax = min(r for _, r in refs), max(r for _, r in refs)
        L.append("## Reference workload\n")
        L.append(f"`numpy.linalg.slogdet` of {REF_BATCH} stacked {REF_N}×{REF_N} complex "
                 f"matrices (one call; best of 5), measured before every section in the "
                 f"process that runs it. The issue's targets were set when it took "
                 f"{ISSUE_REF * 1e6:.0f} µs a matrix ({ISSUE_REF * REF_BATCH * 1e3:.0f} ms a "
                 f"batch). In this run: {rmin / REF_BATCH * 1e6:.1f}–"
                 f"{rmax / REF_BATCH * 1e6:.1f} µs a matrix. *time / reference* below is a "
                 f"time divided by the batch time of its section; *at the issue's reference "
                 f"speed* is the time scaled by {ISSUE_REF * 1e6:.0f} µs / (this section's "
                 f"µs a matrix).\n")
        L.append("| section | process | ms per batch | µs per matrix |")
        L.append("|---|---|---|---|")
        for s, r in refs:
            L.append(f"| {s} | this | {r * 1e3:.1f} | {r / REF_BATCH * 1e6:.1f} |")
        for i, r in enumerate(self.prev.get("refs", [])):
            what = ("natural frequencies", "forced response", "end")[min(i, 2)]
            L.append(f"| previous solver, {what} | child | {r * 1e3:.1f} | "
                     f"{r / REF_BATCH * 1e6:.1f} |")
        L.append("\n## Targets of the issue\n")
        L.append(f"A ratio target (the naive TMM, loops against trees) is not judged, and "
                 f"not counted as met, where the reference workload of its section took more "
                 f"than {LOADED_RATIO:g} times the run's quietest: a loaded machine slows the "
                 f"two sides of a ratio differently (`LOADED_RATIO` in `benchmarks/perf.py`).\n")
        L.append(self.targets_markdown())
        if self.b.failures:
            L.append("Failures in this run:\n")
            L += [f"* {x}" for x in self.b.failures]
            L.append("")
        L.append(self.modes_section())
        L.append(self.fe_section())
        L.append(self.frf_section())
        L.append(self.accuracy_section())
        L.append(self.startup_section())
        L.append(self.design_section())
        L.append(self.profile_section())
        dirty = (f" with uncommitted changes in {', '.join(info['dirty'])}" if info["dirty"]
                 else "")
        L.append("## Machine and run\n")
        L.append(f"Code: commit {info['git']}{dirty}; previous solver: commit "
                 f"{PREV_COMMIT[:7]} (`{PREV_COMMIT}`), the last commit with the station-level "
                 f"solver, from a temporary `git worktree`. CPU {info['cpu']}, {info['cores']} "
                 f"cores (shared with other jobs), {info['mem']:.1f} GiB RAM, "
                 f"{info['platform']}, Python {info['python']}, NumPy {info['numpy']}, SciPy "
                 f"{info['scipy']}, BLAS threads {info['blas_threads']} (both solvers). Load "
                 f"average (1 / 5 / 15 min) at the start "
                 f"{' / '.join(f'{x:.2f}' for x in info['load'])}, at the end "
                 f"{' / '.join(f'{x:.2f}' for x in load_end)}: other processes share the cores, "
                 f"so absolute times vary between runs; the ratios within one run, and the "
                 f"reference workload, are the comparison. Started {started}, took "
                 f"{elapsed / 60:.1f} min.\n")
        text = "\n".join(L)
        path.write_text(text)
        return text

    def modes_section(self) -> str:
        L = ["## 1. Natural frequencies\n"]
        L.append("`pf.natural_frequencies(model, f_max)` in-process, best of the runs listed (the "
                 "previous solver: one run each, in its child process). *Factorisations*: "
                 "`n_factorisations` of the result (points where the system was factorised). "
                 "Undamped models: Wittrick–Williams counts on the node system, Newton on the "
                 "projected pencil; damped models: followed from the conservative model by "
                 "continuation in the dissipation, certified by the argument principle (the "
                 "cell algorithm is the fallback). The previous solver: argument principle and "
                 "Beyn's method on cells, a sparse LU per contour point.\n")
        L.append("| model | band | modes | pipefsi [s] | runs [s] | time / reference | "
                 "factorisations | previous [s] | its time / reference | its factorisations "
                 "| speed-up | speed-up of reference-scaled times |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for j, r in self.modes_new:
            name = label(j["case"])
            if "error" in r:
                L.append(f"| {name} | 0–{j['fmax']:.0f} Hz | failed: {r['error']} |" + " |" * 9)
                continue
            o = self._mode(j["case"], j["fmax"], new=False)
            old = (f"{o['time']:.3g} | {o['time'] / o['ref']:.3g} | {o['n_factorisations']} | "
                   f"{o['time'] / r['time']:.0f}× | "
                   f"{(o['time'] / o['ref']) / (r['time'] / r['ref']):.0f}×") if o else \
                "— | — | — | — | —"
            L.append(f"| {name} | 0–{j['fmax']:.0f} Hz | {r['modes']} | {r['time']:.3g} | "
                     f"{', '.join(f'{t:.3g}' for t in r['times'])} | {r['time'] / r['ref']:.3g} | "
                     f"{r['n_factorisations']} | {old} |")
        return "\n".join(L) + "\n"

    def fe_section(self) -> str:
        if not self.fe_rows:
            return "## 2. Against a plain beam finite-element model\n\nNot measured (failed).\n"
        d = self.fe_rows[0]
        L = ["## 2. Against a plain beam finite-element model\n"]
        L.append("`benchmarks/fe_baseline.py`: linear Timoshenko beam + liquid-column elements "
                 "with consistent mass (the elements of the independent test oracle "
                 "`tests/oracles/fe_frame.py`), dense `scipy.linalg.eigh` for the modes up to "
                 f"`f_max`, on undamped models. *FE {d['fe_density']:.0f} el/m*: one mesh, "
                 f"{d['fe_density']:.0f} elements per metre; *Richardson "
                 f"{d['r_density'][0]:.0f}/{d['r_density'][1]:.0f} el/m*: meshes of "
                 f"{d['r_density'][0]:.0f} and {d['r_density'][1]:.0f} elements per metre, "
                 "each solved to 1.3 `f_max`, modes paired by shape and extrapolated as "
                 "`(4 f_h/2 − f_h) / 3` (the oracle's `richardson_frequencies`). Error = max "
                 "over the band's modes of |f_FE − f| / f, the k-th FE frequency against "
                 "pipefsi's k-th; *modes* = how many each finds below `f_max`. Times: best of "
                 "3 (Richardson: 1), in this process, BLAS on one thread. (The issue's figures: "
                 "20 el/m in 0.02–0.05 s but 2–6 % off and missing modes; Richardson at "
                 "120/240 el/m to 1e-6 in 7–12 s.)\n")
        L.append("| model | band | pipefsi: modes | pipefsi [s] | FE 20 el/m [s] | its modes | "
                 "its error | Richardson [s] | its modes | its error | FE time / pipefsi time |"
                 " Richardson time / pipefsi time |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in self.fe_rows:
            L.append(f"| {r['model']} | 0–{r['fmax']:.0f} Hz | {r['modes']} | {r['t_pf']:.3g} | "
                     f"{r['t_fe']:.3g} | {r['fe_modes']} | {r['err_fe']:.1e} | {r['t_r']:.3g} | "
                     f"{r['r_modes']} | {r['err_r']:.1e} | {r['t_fe'] / r['t_pf']:.2g} | "
                     f"{r['t_r'] / r['t_pf']:.0f} |")
        R = d["ref"]
        pf_r = ", ".join(f"{r['t_pf'] / R:.2g}" for r in self.fe_rows)
        ri_r = ", ".join(f"{r['t_r'] / R:.0f}" for r in self.fe_rows)
        L.append(f"\nReference workload of this section: {R * 1e3:.1f} ms per batch; "
                 f"pipefsi's times are {pf_r} reference batches, Richardson's {ri_r}.\n")
        return "\n".join(L) + "\n"

    def frf_section(self) -> str:
        L = ["## 3. Forced response\n"]
        L.append("`pf.frequency_response(model, f, excite, respond)` wall time (system set-up "
                 "and the evaluation of the responses included), frequencies evenly spaced over "
                 "1–1000 Hz, one excitation, two responses; best of up to 3 runs while they "
                 "take less than 5 s together (the previous solver: 3 s; its 1000-frequency "
                 "run of the 1000-element chain once), after one untimed solve of the model "
                 "at two frequencies (pipefsi then has the symbolic plan of the model's "
                 "pattern cached, as in any study and as in every repeat after the first: "
                 "docs/solver.md; the TMM comparison below also gives the time with that "
                 "cache emptied before each call). The previous solver runs the same call "
                 "(march on trees, one sparse LU per frequency on loops) in its child "
                 "process.\n")
        L.append("### Throughput, new against previous\n")
        L.append("| model | elements | pipefsi: frequencies | time [s] | µs per element-frequency "
                 "| time / reference | previous: path | frequencies | time [s] | µs per "
                 "element-frequency | speed-up per element-frequency | speed-up of "
                 "reference-scaled times |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for case, r in self.frf_new.items():
            n2 = r.get("n2")
            if n2 not in r:
                L.append(f"| {label(case)} | failed: {r.get('error', '?')} |" + " |" * 10)
                continue
            a = r[n2]["time"] / (r["elements"] * n2)
            j, o = self._prev_frf(case)
            if o:
                b = o["time"] / (o["elements"] * j["nfreq"])
                old = (f"{o.get('method', '?')} | {j['nfreq']} | {o['time']:.3g} | {b * 1e6:.3g} | "
                       f"{b / a:.2g}× | {(b / o['ref']) / (a / r['ref']):.2g}×")
            else:
                old = "— | — | — | — | — | —"
            L.append(f"| {label(case)} | {r['elements']} | {n2} | {r[n2]['time']:.3g} | "
                     f"{a * 1e6:.3g} | {r[n2]['time'] / r['ref']:.3g} | {old} |")
        L.append(self.loops_section())
        L.append("### Cost linear in elements and in frequencies\n")
        L.append("3-D chains. *marginal* = the slope of t = set-up + marginal × elements × "
                 "frequencies fitted to every sweep of that chain (its two here and those of the "
                 "frequency series below; each weighted by 1/t, the runs' noise being relative; "
                 "with two sweeps n1 < n2 it is (t(n2) − t(n1)) / (elements × (n2 − n1))), so "
                 "that the set-up (building the node system) drops out; "
                 "*set-up* = the fit's intercept; *model built* = `models.chain(n)` (not "
                 "included in the times).\n")
        L.append("| elements | shortest, longest sweep [frequencies] | t(shortest) [s] | t(longest) [s] | µs per "
                 "element-frequency, total (longest) | marginal | set-up [s] | model built [s] |")
        L.append("|---|---|---|---|---|---|---|---|")
        for x in self.linearity():
            L.append(f"| {x['elements']} | {x['n1']}, {x['n2']} | {x['t1']:.3g} | {x['t2']:.3g} | "
                     f"{x['total'] * 1e6:.3g} | {x['marginal'] * 1e6:.3g} | {x['setup']:.2f} | "
                     f"{x['build']:.2f} |")
        L.append("\n| model | frequencies | time [s] | µs per element-frequency |")
        L.append("|---|---|---|---|")
        for x in self.freq_rows:
            L.append(f"| {label(x['case'])} | {x['nfreq']} | {x['time']:.3g} | "
                     f"{x['time'] / (x['elements'] * x['nfreq']) * 1e6:.3g} |")
        L.append("\n### Naive baselines\n")
        L.append("`benchmarks/naive.py`, written from the field equations (docs/solver.md sec. 2): `A(ω)` typed in from the field "
                 "equations, `scipy.linalg.expm(A L)` field matrices, a Python loop over "
                 "frequencies. **TMM**: the seed's transfer-matrix method (product of field and "
                 "point matrices, the far end's 7 conditions, a 7×7 dense solve). **Dense**: the "
                 "same relations over sub-segments with `|λ| h ≤ 3` assembled into one dense "
                 "global system per frequency, `numpy.linalg.solve`. Times per frequency over "
                 "1–1000 Hz; where pipefsi's throughput run has at most 10^5 "
                 "element-frequencies, the TMM (100 frequencies) and pipefsi (1000) run "
                 "in 5 alternating rounds and each takes its best (and pipefsi's throughput "
                 "run), so that a drift of the machine's speed affects both alike; else "
                 "the TMM's best of up to 5 runs. *Difference* = max over responses of "
                 "max_f |H − H_pipefsi| / max_f |H_pipefsi|; the TMM is compared below the "
                 "frequency where Σ max|λ| L over its elements reaches 8 (where the product "
                 "keeps its digits) and, to show why it is not enough, up to 1 kHz.\n")
        L.append("| model | TMM [ms/f] | pipefsi [ms/f] | **speed-up vs TMM** | TMM accurate to "
                 "[Hz] | difference there | TMM difference to 1 kHz | dense [ms/f] | speed-up vs "
                 "dense | dense difference |")
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for r in self.naive_rows:
            dense = (f"{r['dense'] * 1e3:.3g} | {r['dense'] / r['pipefsi']:.0f}× | "
                     f"{r['d_dense']:.1e}" if r["dense"] is not None else "— | — | —")
            band = f"{r['tmm_band']:.0f}" if r["tmm_band"] >= 10 * F_MIN \
                else "nowhere (difference over 1–10 Hz:)"
            L.append(f"| {label(r['case'])} | {r['tmm'] * 1e3:.3g} | {r['pipefsi'] * 1e3:.3g} | "
                     f"**{r['tmm'] / r['pipefsi']:.1f}×** | {band} | {r['d_tmm']:.1e} | "
                     f"{r['d_tmm_full']:.1e} | {dense} |")
        return "\n".join(L) + "\n"

    def accuracy_section(self) -> str:
        frf_acc, mode_acc = self.acc
        L = ["## 4. Accuracy against the previous solver\n"]
        if not frf_acc and not mode_acc:
            L.append("Not measured (the previous solver did not run).\n")
            return "\n".join(L)
        L.append("The forced responses of the previous solver's throughput runs against "
                 "pipefsi's at the same frequencies: *norm-wise* = max over responses of "
                 "max_f |H_new − H_prev| / max_f |H_prev|, *pointwise* = max over responses "
                 "and frequencies of |H_new − H_prev| / |H_prev| (large where a response "
                 "passes near zero); *largest at*: the frequency and response of the largest "
                 "norm-wise difference; *dense there*: the naive dense baseline (section 3, an "
                 "independent third solution; chains only) at that frequency, its difference "
                 "from pipefsi and from the previous solver, in the same norm-wise measure. "
                 "Natural frequencies: max |ω_new − ω_prev| / |ω_prev| over "
                 "the band's modes in ascending order (complex ω for damped models).\n")
        L.append("| model | excitation → responses | frequencies | norm-wise | pointwise | "
                 "largest at | dense there: vs pipefsi | vs previous |")
        L.append("|---|---|---|---|---|---|---|---|")
        for x in frf_acc:
            dn = (f"{x['dense_new']:.1e} | {x['dense_old']:.1e}" if x.get("dense_new") is not None
                  else "— | —")
            L.append(f"| {label(x['case'])} | {x['excite']} → {x['responses']} | {x['nfreq']} | "
                     f"{x['normwise']:.1e} | {x['pointwise']:.1e} | {x['worst_f']:.4g} Hz, "
                     f"{x['worst_resp']} | {dn} |")
        L.append("\n| model | band | modes new / previous | max relative difference |")
        L.append("|---|---|---|---|")
        for x in mode_acc:
            L.append(f"| {label(x['case'])} | 0–{x['fmax']:.0f} Hz | {x['n_new']} / {x['n_old']} | "
                     f"{x['diff']:.1e} |")
        return "\n".join(L) + "\n"

    def startup_section(self) -> str:
        L = ["## 5. Start-up\n"]
        L.append("Wall time of the command as a subprocess (interpreter start included), best of "
                 "5, `.venv/bin/pipefsi`; *previous* = the same entry point with "
                 "`PYTHONPATH` on the previous solver's `src/`.\n")
        L.append("| command | time [s] | time / reference | previous [s] |")
        L.append("|---|---|---|---|")
        for r in self.start_rows:
            L.append(f"| `{r['name']}` | {r['new']:.3f} | {r['new'] / r['ref']:.2f} | "
                     f"{f3(r.get('old'))} |")
        return "\n".join(L) + "\n"

    def design_section(self) -> str:
        d = self.design_res
        L = ["## 6. Design study\n"]
        if not d:
            L.append("Not run (--quick).\n")
            return "\n".join(L)
        L.append(f"`examples/design_system1.py` run as it is (subprocess, all cores for its "
                 f"`pf.sweep`): the grid of {d['variants']} variants (System 1 to 80 Hz, damped) "
                 f"took **{d['grid']:.0f} s** as printed by the script (whole seconds), against "
                 f"{DESIGN_RECORDED:.0f} s recorded in docs/studies.md: "
                 f"**{DESIGN_RECORDED / max(d['grid'], 0.5):.0f}× faster** "
                 f"({d['grid'] / d['ref']:.0f} reference batches; "
                 f"{norm(d['grid'], d['ref']):.1f} s at the issue's reference speed). Its "
                 f"Nelder–Mead search took {d['nm_evals']} evaluations in {d['nm_time']:.0f} s "
                 f"(171 s recorded); the whole script {d['wall']:.1f} s wall. Optimum: "
                 f"{d['optimum']}. The margin grid differs from the one recorded in "
                 f"docs/studies.md by at most {d['grid_diff']:.2f} Hz (printed to 0.01 Hz).\n")
        return "\n".join(L)

    def profile_section(self) -> str:
        if not self.profiles:
            return ""
        L = ["## 7. Where the time goes\n"]
        L.append("cProfile of two calls (pipefsi, this process; cProfile adds overhead): the "
                 "ten functions of `src/pipefsi` with the largest cumulative time (nested: a "
                 "caller's time includes its callees'); *internal* = time in the function "
                 "itself.\n")
        for p in self.profiles:
            L.append(f"**{p['name']}** ({p['total']:.2f} s under cProfile)\n")
            L.append("| function | calls | internal [s] | cumulative [s] |")
            L.append("|---|---|---|---|")
            for name, calls, tot, cum in p["top"]:
                L.append(f"| `{name}` | {calls} | {tot:.2f} | {cum:.2f} |")
            L.append("")
        return "\n".join(L) + "\n"


PREFACE = """\
# Performance

Generated by `benchmarks/perf.py` (`make bench`, or
`.venv/bin/python benchmarks/perf.py`); every number below is measured in
that one run, on the machine described at the end. Do not edit by hand:
re-run the benchmark.

## What is compared

* **pipefsi**: the solver core of `src/pipefsi/solve/nodal.py`. Unknowns are
  the 7 end displacements of every node (`u`, `θ`, and the liquid volume,
  with the pressure as its force); every line element contributes its exact
  dynamic end stiffness (closed-form field matrices of pieces with
  `|λ| h ≤ 3`, joined by halving: no growing exponential is formed), point
  components their polynomial terms. `K(ω)` is complex symmetric and is
  factorised by a sparse `L D Lᵀ` compiled with numba, eight frequencies
  (sixteen for a small model) side by side as SIMD values per real or
  imaginary part (`solve/_simd.py`; the block order or reverse Cuthill–McKee, whichever
  factor is cheaper; the factor's pattern found once),
  the same path for chains, trees and loops, every solution checked by its
  residual (refined once, or solved again with pivoting where needed). The
  forced response solves it chunk by chunk of frequencies (`solve/frf.py`);
  natural frequencies of undamped models come from the Wittrick–Williams
  count (inertia of the block pivots plus the segments' clamped counts) and
  Newton on the projected pencil, damped models are followed from the
  conservative one by continuation, certified by the argument principle on
  `log det K + Σ log D` (`solve/eigen.py`).
* **previous**: the station-level solver of commit `7c4028e`, the last
  with it (every sub-segment's 14-state an unknown; a stabilised march on
  trees, one sparse LU per frequency on loops; natural frequencies by the
  argument principle and Beyn's method on cells, a sparse LU per contour
  point). It runs from a temporary `git worktree` of that commit, in a
  child process, through the same public API, on the same models, in this
  same run.
* **naive TMM / dense**: `benchmarks/naive.py`, a direct port of the seed's
  method and a dense global system (section 3).
* **plain FE**: beam finite elements at the densities engineers use
  (`benchmarks/fe_baseline.py`, section 2).
"""


# ===================================================================== main
def main(opts) -> int:
    started = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    t_start = time.perf_counter()
    info = machine()
    b = Bench(opts)
    b.log(f"pipefsi benchmark{' (quick)' if opts.quick else ''}: {info['cpu']}, {info['cores']} "
          f"cores, commit {info['git']}, BLAS threads {info['blas_threads']}, load "
          f"{' / '.join(f'{x:.2f}' for x in info['load'])}")
    t0 = time.perf_counter()
    warm_up()
    b.log(f"  warm-up (imports, first calls): {time.perf_counter() - t0:.1f} s")
    def safe(title, fn, default):
        b.log(title)
        try:
            return fn()
        except Exception as exc:  # noqa: BLE001 -- reported; the other sections still run
            import traceback
            b.failures.append(f"section '{title}': {type(exc).__name__}: {exc}")
            b.log(traceback.format_exc())
            return default
    prev = Prev(opts, b.log)
    try:
        modes_new = safe("1. natural frequencies (pipefsi)", b.new_modes, [])
        frf_new, freq_rows = safe("2. forced response (pipefsi)", b.new_frf, ({}, []))
        prev_res = safe("3. previous solver (child process)", lambda: b.previous(prev),
                        dict(modes=[], frf=[], refs=[], error="failed"))
        acc = safe("4. accuracy against the previous solver",
                   lambda: b.accuracy(modes_new, frf_new, prev_res), ([], []))
        start_rows = safe("5. start-up", lambda: b.startup(prev), [])
    finally:
        prev.close()
    naive_rows = safe("6. naive baselines", lambda: b.naive(frf_new), [])
    paired = safe("6b. loops against trees, alternating", b.paired, None)
    fe_rows = safe("7. plain finite elements", b.fe, [])
    design = safe("8. design study", b.design, None)
    profiles = safe("9. profiles", b.profiles, [])
    b.ref("end")
    elapsed = time.perf_counter() - t_start
    load_end = os.getloadavg()
    raw = dict(info=info, refs=b.refs, failures=b.failures, modes_new=modes_new, frf_new=frf_new,
               freq_rows=freq_rows, prev_res=prev_res, acc=acc, naive_rows=naive_rows,
               fe_rows=fe_rows, start_rows=start_rows, design=design, profiles=profiles,
               started=started, elapsed=elapsed, load_end=load_end, quick=opts.quick,
               paired=paired)
    try:            # the measurements, should the report need to be written again (--report-from)
        with open(Path(tempfile.gettempdir()) / "pipefsi-perf-last.pkl", "wb") as fh:
            pickle.dump(raw, fh)
    except OSError:
        pass
    return report(opts, b, raw)


def report(opts, b: Bench, raw: dict) -> int:
    info, started, elapsed = raw["info"], raw["started"], raw["elapsed"]
    b.refs, b.failures = raw["refs"], raw["failures"]
    rep = Report(b, info, raw["modes_new"], raw["frf_new"], raw["freq_rows"], raw["prev_res"],
                 raw["acc"], raw["naive_rows"], raw["fe_rows"], raw["start_rows"], raw["design"],
                 raw["profiles"], raw.get("paired"))
    b.log("targets:")
    b.log(rep.summary_text())
    if b.failures:
        b.log("failures:\n  " + "\n  ".join(b.failures))
    out = opts.output or (None if opts.quick else "docs/performance.md")
    if out:
        path = (ROOT / out) if not Path(out).is_absolute() else Path(out)
        rep.write(path, started, elapsed, raw["load_end"])
        b.log(f"wrote {path} ({elapsed / 60:.1f} min)")
    else:
        b.log(f"quick run: {elapsed:.0f} s (nothing written)")
    return 0


if __name__ == "__main__":
    if _opts.child:
        child_main(*_opts.child)
        sys.exit(0)
    if _opts.report_from:
        with open(_opts.report_from, "rb") as _fh:
            _raw = pickle.load(_fh)
        _opts.quick = _raw["quick"]
        sys.exit(report(_opts, Bench(_opts), _raw))
    sys.exit(main(_opts))
