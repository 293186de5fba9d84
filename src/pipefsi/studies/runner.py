"""Parameter sweeps: many variants of one model, in parallel, resumable.

:func:`sweep` evaluates an analysis (``"modes"`` or ``"frf"``) at every
point of a grid or of a random / Latin-hypercube sample of dotted-path
parameters and returns one :class:`xarray.Dataset`: for a grid, one
dimension per parameter (named by its path), for a sample one dimension
``point`` with the parameters as coordinates.

Execution is in-process (``workers=1``), on a local process pool (default:
all cores) or on an existing Dask cluster (``scheduler="tcp://…"`` or a
``distributed.Client``).  With ``output=FILE.nc`` the result is written
there as it grows (atomically: a temporary file in the same directory,
flushed to disk and renamed over the old one, at most every
``checkpoint_s`` seconds and at the end); a sweep started again with the
same output file and the same model, parameters and analysis resumes:
finished points are read back, not recomputed.  While a sweep runs it holds
an exclusive lock (``fcntl.flock``) on ``.NAME.nc.lock`` next to the output,
so a second sweep on the same file is refused; the operating system
releases the lock when the process ends, however it ends.  A point whose
analysis fails is recorded with its error (``status`` = ``"failed"``,
``error`` = the message) and does not stop the others; a point lost with
its worker process is submitted again up to ``retries`` times.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import math
import os
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping, Sequence

import numpy as np

from .._deprecation import renamed
from .. import errors
from ..errors import ModelError, OutputError, PipefsiError, PipefsiWarning, SolverError
from ..model import Model
from .params import (SI_UNITS, current_value, grid_points, latin_hypercube_points, parse_values, path_unit_kind,
                     random_points)
from .tracking import mac_vectors, track

if TYPE_CHECKING:   # xarray is imported where a dataset is built (start-up time)
    import xarray as xr

__all__ = ["sweep", "evaluate_point", "SweepSpec"]

_STATUS = ("pending", "done", "failed")


class SweepSpec(dict):
    """What a sweep computes at every point (JSON-serialisable)."""


def _spec(analysis, f_max, f_min, max_damping_ratio, frequencies, excite, respond, mac_points):
    if analysis not in ("modes", "frf"):
        raise ModelError(f"sweep: analysis {analysis!r} unknown; allowed: modes, frf")
    if analysis == "modes":
        if f_max is None:
            raise ModelError("sweep: analysis 'modes' needs f_max (Hz)")
        if not (float(f_max) > 0 and math.isfinite(float(f_max))):
            raise ModelError(f"sweep: f_max must be a frequency > 0 Hz, got {f_max}")
        return SweepSpec(analysis="modes", f_max=float(f_max), f_min=float(f_min),
                         max_damping_ratio=float(max_damping_ratio),
                         mac_points=int(mac_points))
    if frequencies is None or excite is None or not respond:
        raise ModelError("sweep: analysis 'frf' needs frequencies, excite and respond")
    f = np.asarray(frequencies, dtype=float).reshape(-1)
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ModelError("sweep: frequencies must be finite and >= 0 Hz")
    respond = [respond] if isinstance(respond, str) else list(respond)
    return SweepSpec(analysis="frf", frequencies=f.tolist(), excite=str(excite),
                     respond=[str(r) for r in respond])


def evaluate_point(model: Model, values: Mapping[str, float], spec: Mapping,
                   variant: Callable | None = None) -> dict:
    """One point of a sweep: the variant's analysis, or the error it raised.

    Runs in worker processes: only picklable values.

    Parameters
    ----------
    model : Model
    values : mapping of path -> float
        The point.
    spec : mapping
        What to compute (a :class:`SweepSpec`).
    variant : callable(model, values) -> Model, optional
        Builds the variant instead of ``model.replace``.

    Returns
    -------
    dict
        ``status`` (``"done"`` or ``"failed"``), ``error`` and, for
        ``modes``: ``frequency`` [Hz], ``damping_ratio``, ``kind``, ``shape``
        (MAC vectors); for ``frf``: ``response`` (dict location -> complex
        array); ``warnings``: the pipefsi warnings the point raised, as
        ``(category name, message)`` pairs (a worker process does not show
        them; the sweep re-issues them in the caller's process).
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PipefsiWarning)
        out = _evaluate(model, values, spec, variant)
    seen = []
    for w in caught:
        if issubclass(w.category, PipefsiWarning):
            item = (w.category.__name__, str(w.message))
            if item not in seen:
                seen.append(item)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    out["warnings"] = seen
    return out


def _warning_class(name: str) -> type:
    """The pipefsi warning class called ``name`` (:class:`PipefsiWarning` if none is)."""
    cls = getattr(errors, name, PipefsiWarning)
    return cls if isinstance(cls, type) and issubclass(cls, PipefsiWarning) else PipefsiWarning


def _reissue(result: dict, values: Mapping[str, float], shown: dict) -> dict:
    """Issue a point's pipefsi warnings in this process (the first of each kind in
    full, the later ones counted in ``shown``); returns the result without them."""
    for cat, msg in result.pop("warnings", ()):
        shown[cat] = shown.get(cat, 0) + 1
        if shown[cat] == 1:
            at = ", ".join(f"{k} = {v:g}" for k, v in values.items())
            warnings.warn(_warning_class(cat)(f"sweep point {at}: {msg}"), stacklevel=2)
    return result


def _evaluate(model: Model, values: Mapping[str, float], spec: Mapping,
              variant: Callable | None) -> dict:
    """The work of :func:`evaluate_point`."""
    from ..analysis import (divergence_count, frequency_response, has_mean_flow, has_prestress,
                            natural_frequencies)
    try:
        if variant is not None:
            m = variant(model, dict(values))
            if not isinstance(m, Model):
                raise ModelError("sweep: the variant function must return a pipefsi.Model")
        else:
            m = model
            for path, v in values.items():
                m = m.replace(path, float(v))
        if spec["analysis"] == "modes":
            ds = natural_frequencies(m, spec["f_max"], spec["f_min"],
                                     max_damping_ratio=spec["max_damping_ratio"])
            shape = mac_vectors(m, ds, spec["mac_points"]) if spec["mac_points"] > 0 \
                else np.zeros((ds.sizes["mode"], 0), complex)
            n_div = 0
            if has_mean_flow(m) or has_prestress(m):
                try:
                    n_div = divergence_count(m)
                except SolverError:
                    n_div = -1
            return {"status": "done", "error": "", "n_divergence": n_div,
                    "frequency": ds["frequency"].values.astype(float),
                    "damping_ratio": ds["damping_ratio"].values.astype(float),
                    "kind": [str(k) for k in ds["kind"].values],
                    "shape": shape.astype(np.complex64)}
        ds = frequency_response(m, spec["frequencies"], spec["excite"], spec["respond"])
        return {"status": "done", "error": "",
                "response": {k: ds[k].values for k in ds.data_vars},
                "units": {k: ds[k].attrs.get("units", "") for k in ds.data_vars}}
    except PipefsiError as exc:
        return {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
    except Exception as exc:  # noqa: BLE001 - a failed point must not end the sweep
        return {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}


# ---------------------------------------------------------------- points
def _points(model, params, sampling, n, seed, free_names=False):
    if not params:
        raise ModelError("sweep: give at least one parameter")
    kinds = {}
    for path in params:
        if free_names:            # a variant function interprets the names: plain numbers
            if any(isinstance(v, str) for v in params.values()):
                raise ModelError("sweep: with a variant function, give values as numbers")
            kinds[path] = "dimensionless"
            continue
        kinds[path] = path_unit_kind(path)
        try:                                                 # the path exists in this model
            model.replace(path, current_value(model, path))
        except ModelError as exc:
            msg = str(exc)
            raise ModelError(msg if msg.startswith("parameter") else
                             f"parameter '{path}': {msg}") from None
    if sampling == "grid":
        vals = {}
        for path, v in params.items():
            if isinstance(v, str):
                arr = parse_values(v, kinds[path], f"parameter '{path}'")
            else:
                arr = np.atleast_1d(np.asarray(v, dtype=float))
                if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
                    raise ModelError(f"parameter '{path}': values must be a non-empty 1-D list "
                                     "of finite numbers")
            vals[path] = arr
        return grid_points(vals), vals, kinds
    if sampling not in ("random", "lhs"):
        raise ModelError(f"sweep: sampling {sampling!r} unknown; allowed: grid, random, lhs")
    if n is None or int(n) < 1:
        raise ModelError(f"sweep: sampling {sampling!r} needs n >= 1 samples")
    bounds = {}
    for path, v in params.items():
        if isinstance(v, str):
            arr = parse_values(v, kinds[path], f"parameter '{path}'")
        else:
            arr = np.asarray(v, dtype=float).reshape(-1)
        if arr.size != 2 and not (arr.size >= 2 and isinstance(v, str) and ":" in v):
            raise ModelError(f"parameter '{path}': sampling {sampling!r} needs bounds low,high "
                             "(or low:high:n)")
        bounds[path] = (float(arr.min()), float(arr.max()))
    pts = (random_points if sampling == "random" else latin_hypercube_points)(bounds, int(n), seed)
    return pts, None, kinds


# ---------------------------------------------------------------- dataset
def _build(points, grid, kinds, spec, results, attrs) -> xr.Dataset:
    import xarray as xr
    npt = len(points)
    status = np.array([results[i]["status"] if i in results else "pending" for i in range(npt)],
                      dtype=object)
    error = np.array([results[i].get("error", "") if i in results else "" for i in range(npt)],
                     dtype=object)
    data: dict[str, tuple] = {}
    if spec["analysis"] == "modes":
        width = max([len(r["frequency"]) for r in results.values() if r["status"] == "done"],
                    default=0)
        width = max(width, 1)   # netCDF-3 reads a dimension of length 0 as unlimited
        nsh = max([r["shape"].shape[1] for r in results.values()
                   if r["status"] == "done" and r["shape"].size], default=0)
        f = np.full((npt, width), np.nan)
        z = np.full((npt, width), np.nan)
        kind = np.full((npt, width), "", dtype=object)
        nmodes = np.zeros(npt, dtype=int)
        ndiv = np.zeros(npt, dtype=int)
        shape = np.zeros((npt, width, nsh), dtype=np.complex64) if nsh else None
        for i, r in results.items():
            if r["status"] != "done":
                nmodes[i] = -1
                continue
            k = len(r["frequency"])
            nmodes[i] = k
            ndiv[i] = r.get("n_divergence", 0)
            f[i, :k] = r["frequency"]
            z[i, :k] = r["damping_ratio"]
            kind[i, :k] = r["kind"]
            if shape is not None and r["shape"].size:
                shape[i, :k] = r["shape"]
        data["frequency"] = (("mode",), f, {"units": "Hz", "long_name": "natural frequency"})
        data["damping_ratio"] = (("mode",), z, {"units": "1", "long_name": "damping ratio"})
        data["kind"] = (("mode",), kind, {"units": "1", "long_name": "dominant kind of motion"})
        data["n_modes"] = ((), nmodes, {"units": "1",
                                        "long_name": "number of modes in the band (-1: failed)"})
        data["n_divergence"] = ((), ndiv, {
            "units": "1", "long_name": "modes passed through 0 Hz under mean flow "
            "(pipefsi.analysis.divergence_count; -1: not countable)"})
        if shape is not None:
            data["shape"] = (("mode", "mac_dof"), shape,
                             {"units": "kg^0.5 m", "long_name": "MAC shape vector (see "
                              "pipefsi.studies.tracking)"})
    else:
        fr = np.asarray(spec["frequencies"])
        for loc in spec["respond"]:
            h = np.full((npt, fr.size), np.nan + 0j)
            unit = ""
            for i, r in results.items():
                if r["status"] == "done":
                    h[i] = r["response"][loc]
                    unit = r["units"][loc]
            data[loc] = (("frequency",), h, {"units": unit,
                                             "long_name": f"response {loc} per unit {spec['excite']}"})
    data["status"] = ((), status, {"units": "1", "long_name": "pending, done or failed"})
    data["error"] = ((), error, {"units": "1", "long_name": "error message of a failed point"})

    coords = {}
    if spec["analysis"] == "frf":
        coords["frequency"] = ("frequency", np.asarray(spec["frequencies"]),
                               {"units": "Hz", "long_name": "frequency"})
    if grid is not None:
        dims = list(grid)
        shp = tuple(len(grid[p]) for p in dims)
        for p in dims:
            coords[p] = (p, np.asarray(grid[p]), {"units": SI_UNITS[kinds[p]],
                                                   "long_name": f"parameter {p}"})
        vars_ = {k: (tuple(dims) + d, np.asarray(v).reshape(shp + np.asarray(v).shape[1:]), a)
                 for k, (d, v, a) in data.items()}
    else:
        coords["point"] = ("point", np.arange(npt), {"units": "1", "long_name": "sample number"})
        for p in kinds:
            coords[p] = ("point", np.array([pt[p] for pt in points]),
                         {"units": SI_UNITS[kinds[p]], "long_name": f"parameter {p}"})
        vars_ = {k: (("point",) + d, v, a) for k, (d, v, a) in data.items()}
    return xr.Dataset(vars_, coords=coords, attrs=attrs)


def _flat(ds: xr.Dataset, name: str, grid) -> np.ndarray:
    v = ds[name]
    if grid is not None:
        dims = list(grid)
        rest = [d for d in v.dims if d not in dims]
        v = v.transpose(*dims, *rest)
        return np.asarray(v.values).reshape((-1,) + tuple(v.sizes[d] for d in rest))
    return np.asarray(v.values)


def _read_back(ds: xr.Dataset, grid, spec) -> dict[int, dict]:
    status = _flat(ds, "status", grid).astype(str)
    error = _flat(ds, "error", grid).astype(str)
    out = {}
    if spec["analysis"] == "modes":
        f = _flat(ds, "frequency", grid)
        z = _flat(ds, "damping_ratio", grid)
        kind = _flat(ds, "kind", grid).astype(str)
        nm = _flat(ds, "n_modes", grid)
        ndv = _flat(ds, "n_divergence", grid) if "n_divergence" in ds else np.zeros_like(nm)
        sh = _flat(ds, "shape", grid) if "shape" in ds else None
    for i, s in enumerate(status):
        if s == "failed":
            out[i] = {"status": "failed", "error": str(error[i])}
        elif s == "done":
            if spec["analysis"] == "modes":
                k = int(nm[i])
                out[i] = {"status": "done", "error": "", "n_divergence": int(ndv[i]),
                          "frequency": f[i, :k],
                          "damping_ratio": z[i, :k], "kind": list(kind[i, :k]),
                          "shape": (sh[i, :k].astype(np.complex64) if sh is not None
                                    else np.zeros((k, 0), np.complex64))}
            else:
                out[i] = {"status": "done", "error": "",
                          "response": {loc: _flat(ds, loc, grid)[i] for loc in spec["respond"]},
                          "units": {loc: ds[loc].attrs.get("units", "") for loc in spec["respond"]}}
    return out


def _tmp_name(path: Path, pid: int | str) -> Path:
    return path.with_name(f".{path.stem}.tmp{pid}{path.suffix}")


def _write(ds: xr.Dataset, path: Path) -> None:
    """Replace ``path`` by ``ds`` atomically: the old file or the new, never a mix.

    The dataset goes to a temporary file in the same directory (same file
    system, so the rename is atomic), is flushed to disk (``fsync``) and is
    renamed over ``path`` (``os.replace``); the directory entry is synced
    too.  On any error the temporary file is removed and ``path`` is left
    as it was.
    """
    from ..io.results import save_dataset
    tmp = _tmp_name(path, os.getpid())
    try:
        save_dataset(ds, tmp, overwrite=True)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
        with contextlib.suppress(OSError):       # not every file system syncs directories
            dfd = os.open(path.parent, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
    finally:
        if tmp.exists():
            tmp.unlink()


class _OutputLock:
    """Exclusive ``flock`` on ``.NAME.lock`` beside an output file.

    ``flock`` locks are released by the kernel when the process ends (even
    by SIGKILL), so a lock file left behind by a killed run never blocks
    the next one.  The lock file is removed on release; an acquirer that
    opened a file another process was removing notices (the inode it locked
    is no longer the one at the path) and tries again.
    """

    def __init__(self, path: Path) -> None:
        self.output = path
        self.path = path.with_name(f".{path.name}.lock")
        self.fd: int | None = None

    def acquire(self) -> None:
        import fcntl
        for _ in range(100):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise ModelError(f"{self.path.parent}: cannot write the sweep output there "
                                 f"({exc.strerror})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise
                holder = _read_pid(self.path)
                raise ModelError(f"{self.output}: another sweep "
                                 f"is writing this file{holder} (lock {self.path.name}); wait for "
                                 "it to end, or choose another output file") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self.fd = fd
                return
            os.close(fd)                         # removed by its previous holder: again
        raise ModelError(f"{self.path}: could not take the output lock")

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)                 # still holding it: nobody else has it
        os.close(self.fd)
        self.fd = None

    def __enter__(self):
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _read_pid(path: Path) -> str:
    try:
        pid = int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return ""
    return f" (process {pid})"


def _check_writable(path: Path) -> None:
    """Refuse an output path that cannot be written, before any computing."""
    parent = path.parent
    if path.is_dir():
        raise ModelError(f"{path}: is a directory; give a file name ending in .nc")
    if parent.exists() and not parent.is_dir():
        raise ModelError(f"{path}: {parent} is not a directory")
    if not parent.is_dir():
        raise ModelError(f"{path}: the directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ModelError(f"{path}: the directory {parent} is not writable")


# ---------------------------------------------------------------- tracking
def add_tracks(ds: xr.Dataset, dim: str | None = None, *, min_mac: float = 0.5) -> xr.Dataset:
    """Add ``mode_track`` (mode identity by MAC) and ``tracked_frequency`` to a modes sweep.

    Modes are followed along ``dim`` (default: the first parameter
    dimension of a grid, or ``point`` of a sample taken in its order) for
    every combination of the other parameters.  ``mode_track`` (same dims as
    ``frequency``) numbers each mode's identity, ``tracked_frequency``
    (``dim`` x ``track``) is its frequency along the sweep (NaN where the
    mode is outside the band or the point failed), and ``track_kind`` its
    dominant kind where it first appears.

    Parameters
    ----------
    ds : xarray.Dataset
        A modes sweep with MAC shape vectors.
    dim : str, optional
        The dimension to follow the modes along.
    min_mac : float
        Smallest MAC accepted as the same mode.

    Returns
    -------
    xarray.Dataset
    """
    if "shape" not in ds or "frequency" not in ds:
        raise ModelError("add_tracks: needs a modes sweep computed with MAC shape vectors")
    if dim is None:
        dim = [d for d in ds["frequency"].dims if d not in ("mode",)][0]
    others = [d for d in ds["frequency"].dims if d not in (dim, "mode")]
    f = ds["frequency"].transpose(*others, dim, "mode")
    sh = ds["shape"].transpose(*others, dim, "mode", "mac_dof")
    kd = ds["kind"].transpose(*others, dim, "mode")
    oshape = tuple(ds.sizes[d] for d in others)
    n_dim = ds.sizes[dim]
    F = f.values.reshape((-1, n_dim, f.sizes["mode"]))
    S = sh.values.reshape((-1, n_dim, f.sizes["mode"], sh.sizes["mac_dof"]))
    K = kd.values.reshape((-1, n_dim, f.sizes["mode"]))
    ids = [track(list(F[g]), list(S[g]), min_similarity=min_mac) for g in range(F.shape[0])]
    width = max([int(i.max()) + 1 for i in ids if i.size] + [1])   # no 0-length dims
    tf = np.full((F.shape[0], n_dim, width), np.nan)
    tk = np.full((F.shape[0], width), "", dtype=object)
    for g, idg in enumerate(ids):
        for k in range(n_dim):
            for j, t in enumerate(idg[k]):
                if t >= 0:
                    tf[g, k, t] = F[g, k, j]
                    if not tk[g, t]:
                        tk[g, t] = str(K[g, k, j])
    idarr = np.stack(ids).reshape(oshape + (n_dim, f.sizes["mode"]))
    out = ds.copy()
    out["mode_track"] = (tuple(others) + (dim, "mode"), idarr,
                    {"units": "1", "long_name": f"mode identity along {dim} (by MAC; -1: none)"})
    out["tracked_frequency"] = (tuple(others) + (dim, "track"), tf.reshape(oshape + (n_dim, width)),
                                {"units": "Hz", "long_name": "natural frequency of each tracked mode"})
    out["track_kind"] = (tuple(others) + ("track",), tk.reshape(oshape + (width,)),
                         {"units": "1", "long_name": "kind of the tracked mode where it appears"})
    out["mode_track"] = out["mode_track"].transpose(*ds["frequency"].dims)
    out = out.assign_coords(track=("track", np.arange(width), {"units": "1",
                                                               "long_name": "tracked mode"}))
    out.attrs["tracked_along"] = dim
    return out


# ---------------------------------------------------------------- execution
def _executor(workers, scheduler, retries=0):
    """(submit, as_completed, shutdown) for the chosen backend.

    On Dask, ``retries`` is passed to ``Client.submit``: the scheduler runs
    a task again when it raised; a task whose worker died is rescheduled by
    Dask itself (up to ``distributed.scheduler.allowed-failures`` times).
    """
    if scheduler is not None:
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise ModelError("sweep: a Dask scheduler needs the optional extra: "
                             "pip install 'pipefsi[dask]'") from None
        client = scheduler if hasattr(scheduler, "submit") else None
        own = client is None
        if own:
            try:
                client = Client(str(scheduler), timeout="10s")
            except Exception as exc:  # noqa: BLE001
                raise ModelError(f"sweep: cannot reach the Dask scheduler {scheduler!r}: "
                                 f"{exc}") from None

        def submit(*a):
            return client.submit(evaluate_point, *a, pure=False, retries=retries)

        def done(futs):
            for fut in as_completed(futs):
                yield fut

        def close():
            if own:
                client.close()
        return submit, done, close
    import concurrent.futures as cf
    import multiprocessing as mp
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))

    def submit(*a):
        return pool.submit(evaluate_point, *a)

    def done(futs):
        yield from cf.as_completed(futs)

    def close():
        pool.shutdown(wait=True, cancel_futures=True)
    return submit, done, close


@renamed(mac_points="points_per_element")
def sweep(model: Model, params: Mapping[str, Sequence[float] | str], *,
          analysis: str = "modes", f_max: float | None = None, f_min: float = 0.0,
          max_damping_ratio: float = 0.5, frequencies: Sequence[float] | None = None,
          excite: str | None = None, respond: str | Sequence[str] | None = None,
          sampling: str = "grid", n: int | None = None, seed: int = 0,
          workers: int | None = None, scheduler=None, retries: int = 0,
          output: str | Path | None = None, overwrite: bool = False, checkpoint_s: float = 10.0,
          progress: Callable[[int, int], None] | None = None,
          points_per_element: int = 3, track_modes: bool = True,
          variant: Callable[[Model, dict], Model] | None = None) -> xr.Dataset:
    """Evaluate an analysis over many variants of ``model``.

    Parameters
    ----------
    model : Model
    params : mapping of dotted path -> values
        ``sampling="grid"``: a 1-D list of SI values, or text ``"a:b:n"`` /
        ``"v1,v2,…"`` (units allowed).  ``"random"`` / ``"lhs"``: bounds
        ``(low, high)`` or text ``"low,high"``.
    analysis : {"modes", "frf"}
        ``modes``: :func:`~pipefsi.natural_frequencies` in
        ``[f_min, f_max]`` Hz; ``frf``: :func:`~pipefsi.frequency_response`
        at ``frequencies`` [Hz] for ``excite`` and ``respond``.
    f_max, f_min : float
        ``modes``: the band [Hz] (``f_max`` required).
    max_damping_ratio : float
        ``modes`` of damped models: largest damping ratio searched for.
    frequencies : sequence of float
        ``frf``: frequencies [Hz].
    excite : str
        ``frf``: excitation ``NODE:DOF``.
    respond : str or sequence of str
        ``frf``: response locations.
    sampling : {"grid", "random", "lhs"}
        Full grid (a dimension per parameter), or ``n`` seeded samples
        (dimension ``point``).
    n : int
        ``random`` / ``lhs``: number of samples.
    seed : int
        ``random`` / ``lhs``: seed of the samples.
    workers : int, optional
        Local processes (default: all cores; 1 = in this process).
    scheduler : str or distributed.Client, optional
        Run on an existing Dask cluster instead (address ``tcp://host:port``).
    retries : int
        How many more times a point is submitted when its execution raised
        (on Dask: ``Client.submit(retries=...)``) or its worker process was
        lost (local pool: the lost points go to a fresh pool).  A point whose
        analysis fails is not retried: it is recorded as ``failed``.
    output : path, optional
        netCDF file written as the sweep goes and read back to resume it.
        An existing file that holds another sweep is not touched unless
        ``overwrite``.  Its directory must be writable (checked before any
        computing); a second sweep on the same file while this one runs is
        refused (:class:`~pipefsi.errors.ModelError`).
    overwrite : bool
        Replace an ``output`` file that holds another sweep.
    checkpoint_s : float
        Longest time between two writes of ``output`` [s] (0: after every
        point).
    progress : callable(done, total), optional
    points_per_element : int
        Stations per element for the MAC shape vectors (0: no shapes, no
        tracking), as in :func:`~pipefsi.studies.mac_vectors`.  The old
        keyword ``mac_points`` still works, with a ``DeprecationWarning``.
    track_modes : bool
        Add mode tracks by MAC (:func:`add_tracks`) to a modes sweep.
    variant : callable(model, values) -> Model, optional
        Builds each variant instead of ``model.replace(path, value)`` per
        parameter, for design variables that are not one model value (a
        clamp moved along a line changes two lengths).  ``params`` names
        are then free and their values plain numbers; with worker processes
        the function must be importable (defined at module level).

    Returns
    -------
    xarray.Dataset
        ``frequency``, ``damping_ratio``, ``kind`` (… x ``mode``, NaN/"" past
        a point's mode count), ``n_modes``, ``shape``, ``status``, ``error``
        and with tracking ``mode_track``, ``tracked_frequency``, ``track_kind``;
        for ``frf`` one complex variable per response (… x ``frequency``).
        Attributes record the model, the analysis, the failures
        (``n_failed``) and how many points this call computed
        (``n_evaluated``; the others were read back from ``output``).

    Raises
    ------
    ModelError
        Invalid request, an output that cannot be written or is in use.
    OutputError
        A checkpoint could not be written (disk full, ...): the sweep stops,
        the previous checkpoint is kept.
    """
    if not isinstance(model, Model):
        raise ModelError("sweep: model must be a pipefsi.Model")
    spec = _spec(analysis, f_max, f_min, max_damping_ratio, frequencies, excite, respond,
                 points_per_element)
    points, grid, kinds = _points(model, dict(params), sampling, n, seed, variant is not None)
    from ..io.modelfile import to_dict
    vname = None if variant is None else f"{getattr(variant, '__module__', '')}." \
        f"{getattr(variant, '__qualname__', repr(variant))}"
    ident = json.dumps({"model": to_dict(model), "spec": spec, "sampling": sampling,
                        "variant": vname,
                        "points": points}, sort_keys=True, default=str)
    digest = hashlib.sha256(ident.encode()).hexdigest()
    attrs = {"model": model.name, "analysis": spec["analysis"], "sampling": sampling,
             "seed": int(seed), "sweep_id": digest,
             "spec": json.dumps(spec, sort_keys=True)}

    if int(retries) < 0:
        raise ModelError(f"sweep: retries must be >= 0, got {retries}")
    out_path = Path(output) if output is not None else None
    if out_path is not None:
        if out_path.suffix != ".nc":
            raise ModelError(f"{out_path}: a sweep is saved as netCDF (.nc)")
        _check_writable(out_path)
    lock = _OutputLock(out_path) if out_path is not None else contextlib.nullcontext()
    with lock:
        if out_path is not None:
            for stale in out_path.parent.glob(_tmp_name(out_path, "*").name):
                with contextlib.suppress(OSError):   # left by a killed run; we hold the lock
                    stale.unlink()
        results = _resume(out_path, digest, grid, spec, overwrite)
        n_read = len(results)
        _run_points(model, points, spec, variant, results, workers, scheduler, int(retries),
                    progress, _Checkpoint(out_path, checkpoint_s,
                                          lambda: _build(points, grid, kinds, spec, results,
                                                         attrs), n_read))
        failed = sorted(i for i, r in results.items() if r["status"] == "failed")
        attrs["n_failed"] = len(failed)
        attrs["n_evaluated"] = len(results) - n_read
        ds = _build(points, grid, kinds, spec, results, attrs)
        if spec["analysis"] == "modes" and track_modes and "shape" in ds:
            ds = add_tracks(ds)
        if out_path is not None:
            _save_final(ds, out_path, results, len(points))
    return ds


def _resume(out_path, digest, grid, spec, overwrite) -> dict[int, dict]:
    """Points already done in ``out_path`` (a sweep with the same fingerprint)."""
    if out_path is None or not out_path.exists():
        return {}
    old = _open_existing(out_path)
    if old is not None and old.attrs.get("sweep_id") == digest:
        return {i: r for i, r in _read_back(old, grid, spec).items()
                if r["status"] == "done"}     # failed points are tried again
    if not overwrite:
        raise ModelError(f"{out_path}: exists and holds "
                         f"{'another sweep' if old is not None else 'something else'}; "
                         "not overwritten (use --overwrite, or another output file)")
    return {}


class _Checkpoint:
    """Writes the growing result at most every ``interval`` seconds."""

    def __init__(self, path, interval, build, n_read):
        self.path, self.interval, self.build = path, float(interval), build
        self.last = time.monotonic()
        self.broken = False
        self.saved = n_read          # points in the file as it is now

    def __call__(self, results, total, final=False) -> None:
        if self.path is None or self.broken:
            return
        if final or time.monotonic() - self.last >= self.interval:
            n = len(results)
            try:
                _write(self.build(), self.path)
            except OSError as exc:
                self.broken = True
                raise OutputError(_write_failure(self.path, exc, self.saved, total)) from None
            self.saved = n
            self.last = time.monotonic()


def _write_failure(path, exc, saved, total) -> str:
    kept = (f"the previous checkpoint ({saved} of {total} points done) is kept"
            if path.exists() else "no checkpoint was written")
    return (f"{path}: checkpoint not written ({exc.strerror or exc}); the sweep stopped, "
            f"{kept}; free space and run the same command again to resume")


def _save_final(ds, out_path, results, total) -> None:
    try:
        _write(ds, out_path)
    except OSError as exc:
        raise OutputError(_write_failure(out_path, exc, len(results), total)) from None


def _run_points(model, points, spec, variant, results, workers, scheduler, retries,
                progress, checkpoint) -> None:
    """Evaluate the points not in ``results`` (filled in place), checkpointing."""
    todo = [i for i in range(len(points)) if i not in results]
    total = len(points)
    if progress:
        progress(total - len(todo), total)
    workers = os.cpu_count() or 1 if workers is None else int(workers)
    shown: dict = {}
    try:
        if scheduler is None and (workers <= 1 or len(todo) <= 1):
            for i in todo:
                results[i] = _reissue(evaluate_point(model, points[i], spec, variant),
                                      points[i], shown)
                if progress:
                    progress(len(results), total)
                checkpoint(results, total)
            return
        for attempt in range(retries + 1):
            if not todo:
                break
            lost = _run_round(model, points, spec, variant, results, todo, workers, scheduler,
                              retries, progress, checkpoint, last=attempt == retries, shown=shown)
            todo = lost
    finally:
        checkpoint(results, total, final=True)   # also on KeyboardInterrupt: what is done is kept
        for cat, n in shown.items():
            if n > 1:
                warnings.warn(_warning_class(cat)(
                    f"sweep: {n - 1} more points gave a {cat} (the first is shown above)"),
                    stacklevel=2)


def _run_round(model, points, spec, variant, results, todo, workers, scheduler, retries,
               progress, checkpoint, last, shown) -> list[int]:
    """One pass over ``todo`` on a pool; returns the points lost with a worker."""
    total = len(points)
    submit, completed, close = _executor(workers, scheduler, retries)
    lost = []
    try:
        futs = {submit(model, points[i], spec, variant): i for i in todo}
        for fut in completed(list(futs)):
            i = futs[fut]
            try:
                results[i] = _reissue(fut.result(), points[i], shown)
            except Exception as exc:  # noqa: BLE001 - a worker died (evaluate_point never raises)
                if scheduler is None and not last:
                    lost.append(i)                # a fresh pool tries it again
                    continue
                results[i] = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            if progress:
                progress(len(results), total)
            checkpoint(results, total)
    finally:
        close()
    return lost


def _open_existing(path: Path) -> xr.Dataset | None:
    from ..io.results import load_dataset
    try:
        return load_dataset(path)
    except Exception:  # noqa: BLE001 - not a dataset of ours
        return None
