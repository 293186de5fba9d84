"""Faults a long sweep must survive (docs/reliability.md, "Faults").

* a Dask worker process killed in the middle of a sweep (the OS process,
  by pid): every point completes and equals an undisturbed run;
* a local-pool worker that dies: its points go to a fresh pool (``retries``);
* ``pipefsi sweep`` killed by SIGKILL at random moments, several times: the
  output is always a complete, readable checkpoint, and the rerun computes
  only the missing points;
* an output that cannot be written is refused before any computing; a disk
  that fills during a checkpoint keeps the previous checkpoint and exits 1;
* two sweeps on the same output file: the second is refused, and a lock
  left by a killed run does not block the next one.

The reference of every "equals" is the same sweep run undisturbed in this
process; the values are then bit-identical (the same code on the same
inputs), so the comparisons are exact.
"""

from __future__ import annotations

import errno
import json
import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pipefsi as pf
from pipefsi.cli import main
from pipefsi.errors import ModelError, OutputError
from pipefsi.io import results as results_io
from pipefsi.io.results import load_dataset
from pipefsi.studies import runner, sweep

DATA = Path(__file__).parent / "data"
COLUMN = DATA / "sweep_column.toml"
PARAM = "sections.tube.wave_speed"
F_MAX = 300.0     # Hz: two clamped-clamped bending pairs; ~0.2 s a point


@pytest.fixture(scope="module")
def column():
    return pf.io.load(COLUMN)


def _speeds(n):
    return list(np.linspace(900.0, 1200.0, n))


def _cli(out, n, *extra):
    return [sys.executable, "-m", "pipefsi", "sweep", str(COLUMN), "--param",
            f"{PARAM}=900:1200:{n}", "--fmax", str(F_MAX), "--workers", "1", "--quiet",
            "-o", str(out), *extra]


def _env():
    env = dict(os.environ)
    src = str(Path(pf.__file__).parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _assert_same(a, b):
    np.testing.assert_array_equal(a["frequency"].values, b["frequency"].values)
    np.testing.assert_array_equal(a["damping_ratio"].values, b["damping_ratio"].values)
    np.testing.assert_array_equal(a["status"].values, b["status"].values)


# ----------------------------------------------------------------- lost workers
@pytest.mark.slow
def test_dask_worker_killed_mid_sweep(column):
    """Kill one of two LocalCluster worker processes (SIGKILL by pid) once a
    quarter of the points are done; Dask reschedules its tasks, the nanny
    restarts it, and the sweep returns every point, equal to an undisturbed run."""
    distributed = pytest.importorskip("distributed")
    c = _speeds(12)
    killed = []
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        pids = client.run(os.getpid)              # worker address -> OS pid

        def kill_one(done, total):
            if done == 3 and not killed:
                pid = sorted(pids.values())[0]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        a = sweep(column, {PARAM: c}, f_max=F_MAX, scheduler=client, retries=2,
                  progress=kill_one)
        after = set(client.run(os.getpid).values())
    assert killed and killed[0] not in after      # the process really died
    assert list(a["status"].values) == ["done"] * 12
    b = sweep(column, {PARAM: c}, f_max=F_MAX, workers=1)
    _assert_same(a, b)


def _die_once(model, values):
    """A variant whose first evaluation kills its worker process (a lost worker)."""
    marker = Path(os.environ["PIPEFSI_TEST_MARKER"])
    if values["x"] == 2.0 and not marker.exists():
        marker.write_text("died")
        os._exit(1)
    return model.replace(PARAM, 900.0 + 100.0 * values["x"])


@pytest.mark.slow
def test_local_pool_worker_lost_is_retried(column, tmp_path, monkeypatch):
    """A worker of the process pool dies (os._exit) on one point: with
    retries=1 the lost points run in a fresh pool and all complete; with
    retries=0 they are recorded as failed (and retried by the next run)."""
    monkeypatch.setenv("PIPEFSI_TEST_MARKER", str(tmp_path / "marker"))
    xs = {"x": [0.0, 1.0, 2.0, 3.0]}
    a = sweep(column, xs, f_max=F_MAX, workers=2, retries=1, variant=_die_once)
    assert list(a["status"].values) == ["done"] * 4
    b = sweep(column, xs, f_max=F_MAX, workers=1, variant=_die_once)
    _assert_same(a, b)
    (tmp_path / "marker").unlink()
    c = sweep(column, xs, f_max=F_MAX, workers=2, retries=0, variant=_die_once)
    st = list(c["status"].values)
    assert st[2] == "failed" and "Broken" in str(c["error"].values[2])


def test_retries_must_be_a_count(column, capsys):
    with pytest.raises(ModelError, match="retries must be >= 0"):
        sweep(column, {PARAM: [900.0]}, f_max=F_MAX, retries=-1)
    assert main(["sweep", str(COLUMN), "--param", f"{PARAM}=900,1000", "--fmax", "300",
                 "--retries", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--retries must be >= 0" in err[0]


# ----------------------------------------------------------------- killed runs
def test_sigkill_at_random_moments_never_corrupts_and_resume_computes_only_the_rest(
        column, tmp_path):
    """SIGKILL ``pipefsi sweep -o`` (a real subprocess, checkpoint after every
    point) at 4 seeded random moments; after each kill the output is absent
    or a complete readable sweep whose points are each done or pending, and
    the stale lock and temporary files do not stop the next run.  The final
    run reports computing exactly the points that were still pending."""
    n = 10
    out = tmp_path / "sweep.nc"
    rng = random.Random(17)
    history = []
    for trial in range(4):
        proc = subprocess.Popen(_cli(out, n, "--checkpoint", "0"), env=_env(),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.7, 2.4))          # start-up is ~0.7 s, a point ~0.2 s
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if out.exists():
            part = load_dataset(out)               # never half written: it reads back whole
            st = [str(s) for s in part["status"].values]
            assert set(st) <= {"done", "pending"} and len(st) == n
            done = np.array(st) == "done"
            assert np.all(np.isfinite(part["frequency"].values[done, :4]))
            history.append(int(done.sum()))
    assert history == sorted(history)              # checkpoints only ever grow
    pending = n - (history[-1] if history else 0)
    fin = subprocess.run(_cli(out, n), env=_env(), capture_output=True, text=True,
                         timeout=300)
    assert fin.returncode == 0, fin.stderr
    assert f"{pending} points computed, {n - pending} read back" in fin.stderr
    assert not list(tmp_path.glob(".sweep.tmp*"))  # temporary files of killed runs removed
    fresh = sweep(column, {PARAM: _speeds(n)}, f_max=F_MAX, workers=1)
    _assert_same(load_dataset(out), fresh)


# ----------------------------------------------------------------- outputs
def _counting(monkeypatch):
    calls = []
    real = runner.evaluate_point

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)
    monkeypatch.setattr(runner, "evaluate_point", counting)
    return calls


def test_unwritable_output_refused_before_computing(tmp_path, monkeypatch, capsys):
    """Exit 2 and one line, and no point computed, for an output in a
    read-only directory (mode 555; as root, whom modes do not stop, /proc,
    where nobody may create a file), a missing directory, a directory, and
    a path through a regular file."""
    calls = _counting(monkeypatch)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    (tmp_path / "d.nc").mkdir()
    (tmp_path / "plain").write_text("")
    root = hasattr(os, "geteuid") and os.geteuid() == 0
    cases = [(tmp_path / "missing" / "s.nc", "does not exist"),
             (tmp_path / "d.nc", "is a directory"),
             (tmp_path / "plain" / "s.nc", "is not a directory")]
    if not root:
        cases.append((ro / "s.nc", "is not writable"))
    if Path("/proc/self").is_dir():
        cases.append((Path("/proc/pipefsi-test.nc"), "cannot write the sweep output there"))
    try:
        for target, why in cases:
            rc = main(["sweep", str(COLUMN), "--param", f"{PARAM}=900,1000", "--fmax", "300",
                       "--workers", "1", "-o", str(target)])
            err = capsys.readouterr().err.strip().splitlines()
            assert rc == 2 and len(err) == 1 and why in err[0], err
        assert calls == []                          # refused before any point was computed
    finally:
        ro.chmod(0o755)


def test_full_disk_keeps_previous_checkpoint_and_exits_1(column, tmp_path, monkeypatch,
                                                          capsys):
    """The third checkpoint write fails with ENOSPC after writing part of its
    temporary file: the sweep stops with exit 1 and one line, the file holds
    the second checkpoint intact, no temporary file is left, and the rerun
    resumes from it."""
    out = tmp_path / "s.nc"
    real = results_io.save_dataset
    writes = []

    def filling(ds, path, **kw):
        writes.append(path)
        if len(writes) == 3:
            Path(path).write_bytes(b"CDF\x01 partial")     # the disk fills mid-write
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(ds, path, **kw)
    monkeypatch.setattr(results_io, "save_dataset", filling)
    args = ["sweep", str(COLUMN), "--param", f"{PARAM}=900:1200:5", "--fmax", "300",
            "--workers", "1", "--checkpoint", "0", "--quiet", "-o", str(out)]
    rc = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1, err
    assert "checkpoint not written (No space left on device)" in err[0]
    assert "the previous checkpoint (2 of 5 points done) is kept" in err[0]
    kept = load_dataset(out)
    assert [str(s) for s in kept["status"].values] == ["done", "done"] + ["pending"] * 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.nc"]   # no temp, no lock
    monkeypatch.setattr(results_io, "save_dataset", real)
    calls = _counting(monkeypatch)
    assert main(args) == 0
    assert len(calls) == 3                                 # only the missing points
    fresh = sweep(column, {PARAM: _speeds(5)}, f_max=F_MAX, workers=1)
    _assert_same(load_dataset(out), fresh)


def test_write_failure_in_the_api_is_an_output_error(column, tmp_path, monkeypatch):
    def full(ds, path, **kw):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    monkeypatch.setattr(results_io, "save_dataset", full)
    with pytest.raises(OutputError, match="no checkpoint was written"):
        sweep(column, {PARAM: [900.0, 1000.0]}, f_max=F_MAX, workers=1,
              output=tmp_path / "s.nc", checkpoint_s=0)
    assert not list(tmp_path.iterdir())


def test_second_sweep_on_the_same_output_is_refused_and_stale_lock_does_not_block(
        column, tmp_path, capsys):
    """A running sweep holds the lock: a second one (API and CLI) is refused
    with one line naming the file and the holder.  After the first is killed
    (SIGKILL: the kernel drops its flock) the lock file is still there, yet a
    new sweep runs and completes."""
    out = tmp_path / "s.nc"
    lock = tmp_path / ".s.nc.lock"
    proc = subprocess.Popen(_cli(out, 60, "--checkpoint", "0"), env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while not out.exists() and time.monotonic() - t0 < 60:   # first checkpoint: running
            time.sleep(0.05)
        assert out.exists() and lock.exists()
        with pytest.raises(ModelError, match=rf"another sweep is writing this file "
                           rf"\(process {proc.pid}\)"):
            sweep(column, {PARAM: _speeds(60)}, f_max=F_MAX, workers=1, output=out)
        rc = main(["sweep", str(COLUMN), "--param", f"{PARAM}=900:1200:60", "--fmax", "300",
                   "--workers", "1", "-o", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and "another sweep is writing" in err[0]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert lock.exists()                                   # left behind by the killed run
    ds = sweep(column, {PARAM: _speeds(60)[:2]}, f_max=F_MAX, workers=1,
               output=tmp_path / "other.nc")
    assert list(ds["status"].values) == ["done", "done"]
    part = load_dataset(out)
    n_before = int((part["status"].values == "done").sum())
    with pytest.raises(KeyboardInterrupt):                  # the stale lock does not block
        sweep(column, {PARAM: _speeds(60)}, f_max=F_MAX, workers=1, output=out,
              progress=_stop_after(n_before + 1))
    assert not lock.exists()                               # released and removed
    again = load_dataset(out)
    assert int((again["status"].values == "done").sum()) == n_before + 1


def _stop_after(n):
    def stop(done, total):
        if done >= n:
            raise KeyboardInterrupt
    return stop


# ----------------------------------------------------------------- hostile models
def _bar(oil, steel_nu=0.3, a=None, b=None, L=1.0):
    steel = pf.Material(7850.0, 2.07e11, steel_nu)
    tube = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3)
    return pf.Model(oil, [pf.Node("A", (0, 0, 0), fluid="closed", **(a or {})),
                          pf.Node("B", (0, 0, L), fluid="closed", **(b or {}))],
                    [pf.Pipe("P", "A", "B", tube)])


OIL = pf.Fluid(870.0, 1.4e9)
CLAMP = {"fixed": "all"}


@pytest.fixture(scope="module")
def clamped_modes():
    return pf.natural_frequencies(_bar(OIL, a=CLAMP, b=CLAMP), f_max=800.0).frequency.values


def test_stiff_spring_equals_a_support(clamped_modes):
    """Springs of 1e15 N/m (and N m/rad) in place of a clamp: the same
    frequencies.  The spring's compliance against the tube's (axial EA/L ~
    1.4e7 N/m, bending 12 EI/L^3 ~ 4e4 N/m) shifts a frequency by at most
    ~EA/(L k) / 2 ~ 7e-9 relative; rtol 5e-8."""
    springs = {d: 1e15 for d in ("ux", "uy", "uz", "rx", "ry", "rz")}
    got = pf.natural_frequencies(_bar(OIL, a=CLAMP, b={"springs": springs}),
                                 f_max=800.0).frequency.values
    assert got.size == clamped_modes.size == 7
    np.testing.assert_allclose(got, clamped_modes, rtol=5e-8)


def test_tiny_mass_changes_nothing(clamped_modes):
    """A 1e-9 kg mass on a clamped node (it cannot move) and on a free node
    of a cantilever: the frequencies of the massless model, to 1e-9 (the
    mass is 1e-8 of the tube's, its effect at most that)."""
    got = pf.natural_frequencies(_bar(OIL, a=CLAMP, b={**CLAMP, "mass": 1e-9}),
                                 f_max=800.0).frequency.values
    np.testing.assert_allclose(got, clamped_modes, rtol=1e-12)
    free = pf.natural_frequencies(_bar(OIL, a=CLAMP), f_max=400.0).frequency.values
    light = pf.natural_frequencies(_bar(OIL, a=CLAMP, b={"mass": 1e-9}),
                                   f_max=400.0).frequency.values
    assert free.size == light.size > 4
    np.testing.assert_allclose(light, free, rtol=1e-8)


def test_coincident_roots_of_a_symmetric_tee():
    """Three identical clamped arms at 120 degrees in a plane (a Y): the
    symmetry group C3v gives pairs of coincident frequencies.  Every
    frequency must appear with the multiplicity of the FE oracle's spectrum
    (an independent method), in the same count below 300 Hz."""
    from oracles import fe_frame
    steel = pf.Material(7850.0, 2.07e11, 0.3)
    tube = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3)
    ang = np.deg2rad([90.0, 210.0, 330.0])
    ends = {f"E{i}": (0.6 * np.cos(t), 0.6 * np.sin(t), 0.0) for i, t in enumerate(ang)}
    nodes = [pf.Node("C", (0, 0, 0))] + [pf.Node(n, p, fixed="all", fluid="closed")
                                         for n, p in ends.items()]
    model = pf.Model(OIL, nodes, [pf.Pipe(f"P{i}", "C", f"E{i}", tube) for i in range(3)])
    got = pf.natural_frequencies(model, f_max=300.0).frequency.values
    fe = {"nodes": {"C": {"position": (0.0, 0.0, 0.0)},
                    **{n: {"position": p, "fixed": "all", "fluid": "closed"}
                       for n, p in ends.items()}},
          "elements": [{"from": "C", "to": n, "Ri": 8.25e-3, "Ro": 9.45e-3, "E": 2.07e11,
                        "nu": 0.3, "rho_t": 7850.0, "rho_f": 870.0, "K": 1.4e9}
                       for n in ends]}
    ref = fe_frame.richardson_frequencies(fe, 24, 300.0)
    ref = ref[ref < 300.0]
    assert got.size == ref.size == 6
    # Richardson 24/48 on 0.6 m arms: error ~(kh)^4/650, measured 1e-4 with
    # 12/24 at 270 Hz, so ~1e-5 with 24/48; rtol 5e-5
    np.testing.assert_allclose(got, ref, rtol=5e-5)
    pairs = np.flatnonzero(np.diff(got) / got[1:] < 1e-9)
    assert pairs.size >= 2                       # coincident roots, each listed twice


def test_mechanism_elastic_modes_and_static_load():
    """A free-free pipe is a mechanism.  Its elastic modes are right (the
    free-free Timoshenko pairs equal the FE oracle's, which drops rigid
    modes below 1e-3 Hz; compared without pipefsi's labels: every mode above
    0 Hz), and a static load on the mechanism is an error naming the
    singularity, not NaN."""
    from oracles import fe_frame
    model = _bar(OIL)
    ds = pf.natural_frequencies(model, f_max=300.0)
    got = ds.frequency.values[ds.frequency.values > 0]
    fe = {"nodes": {"A": {"position": (0.0, 0.0, 0.0), "fluid": "closed"},
                    "B": {"position": (0.0, 0.0, 1.0), "fluid": "closed"}},
          "elements": [{"from": "A", "to": "B", "Ri": 8.25e-3, "Ro": 9.45e-3, "E": 2.07e11,
                        "nu": 0.3, "rho_t": 7850.0, "rho_f": 870.0, "K": 1.4e9}]}
    ref = fe_frame.richardson_frequencies(fe, 16, 300.0)
    ref = ref[ref < 300.0]
    assert got.size == ref.size == 4
    np.testing.assert_allclose(got, ref, rtol=1e-4)
    with pytest.raises(pf.SolverError, match="singular at 0 Hz"):
        pf.frequency_response(model, [0.0, 10.0], "A:fx", "B:ux")


def _rigid_motions(points):
    """The six rigid motions (translations, rotations about the origin) at
    ``points``: (6, n_points, 6) of (u, theta)."""
    out = np.zeros((6, len(points), 6))
    for k in range(3):
        out[k, :, k] = 1.0
        th = np.eye(3)[k]
        for i, x in enumerate(points):
            out[3 + k, i, :3] = np.cross(th, x)
            out[3 + k, i, 3:] = th
    return out


def test_mechanism_reports_its_rigid_body_modes(capsys, tmp_path):
    """The free-free pipe's six rigid-body modes: frequency exactly 0,
    ``kind = "rigid"``, one multiplet, listed first, counted in the
    attributes and the CLI.  Their shapes at the nodes span exactly the six
    rigid motions built in the test (u = t + theta x r); the liquid moves
    with the closed pipe (P = zeta = 0); and they are orthonormal in the
    kinetic energy computed here from the geometry alone: for a rigid motion
    along the straight pipe, int (m |u|^2 + r |theta_perp|^2 + rho_t J
    theta_z^2) ds in closed form, with m = rho_t At + rho_f Af, r = rho_t I +
    rho_f If, J = 2 I."""
    ds = pf.natural_frequencies(_bar(OIL), f_max=300.0)
    rigid = ds.kind.values == "rigid"
    assert int(rigid.sum()) == 6 == ds.attrs["n_rigid_body_modes"]
    assert np.all(rigid[:6]) and not np.any(rigid[6:])
    assert np.all(ds.omega.values[:6] == 0) and np.all(ds.frequency.values[:6] == 0)
    assert np.all(ds.damping_ratio.values[:6] == 0)
    assert len(set(ds.multiplet.values[:6])) == 1
    assert len(set(ds.multiplet.values[:6]) & set(ds.multiplet.values[6:])) == 0
    assert np.all(ds.residual.values[:6] < 1e-12)      # K(0) x = 0 to rounding
    x = ds.node_state.values[:6]                          # (6, node, 14)
    pts = [np.zeros(3), np.array([0.0, 0.0, 1.0])]
    R = _rigid_motions(pts).reshape(6, -1)                # (6, 12)
    U = x[:, :, :6].reshape(6, -1)                        # (6, 12)
    # the same 6-dimensional space: each basis expresses the other exactly
    for A, B in ((U, R), (R, U)):
        C, *_ = np.linalg.lstsq(B.T, A.T, rcond=None)
        assert np.max(np.abs(B.T @ C - A.T)) < 1e-9 * np.abs(A).max()
    # the liquid moves with the wall: zeta/Af (relative displacement) and P
    # zero to rounding; "zero" for P: the pressure of a strain 1e-9 of the
    # mode's largest translation over the length, K u / L
    u_max = np.abs(x[:, :, 0:3]).max()
    assert np.max(np.abs(x[:, :, 13])) / (math.pi * 8.25e-3 ** 2) < 1e-9 * u_max
    assert np.max(np.abs(x[:, :, 12])) < 1e-9 * 1.4e9 * u_max / 1.0
    # mass Gram matrix from the geometry
    Ri, Ro, L = 8.25e-3, 9.45e-3, 1.0
    At, Af = math.pi * (Ro ** 2 - Ri ** 2), math.pi * Ri ** 2
    I, If = math.pi * (Ro ** 4 - Ri ** 4) / 4, math.pi * Ri ** 4 / 4
    m, r, rJ = 7850.0 * At + 870.0 * Af, 7850.0 * I + 870.0 * If, 7850.0 * 2 * I
    uA, th = x[:, 0, 0:3], x[:, 0, 3:6]
    ez = np.array([0.0, 0.0, 1.0])
    c = np.cross(th, ez)                  # u(s) = uA + s (theta x ez)
    G = (m * (L * uA.conj() @ uA.T + L ** 2 / 2 * (uA.conj() @ c.T + c.conj() @ uA.T)
              + L ** 3 / 3 * c.conj() @ c.T)
         + r * L * th[:, :2].conj() @ th[:, :2].T + rJ * L * np.outer(th[:, 2].conj(), th[:, 2]))
    # unit modal kinetic energy, int rho |u|^2 = 1; 1e-9: the energies are
    # integrated by Gauss rules exact for these quadratics, to rounding
    np.testing.assert_allclose(G, np.eye(6), atol=1e-9)
    # mode shapes along the element: the rigid motion, linear in s
    sh = pf.mode_shapes(_bar(OIL), ds.isel(mode=slice(0, 6)), points_per_element=5)
    s = sh.distance.values
    u = sh.state.values[:, :, 0:3]
    want = uA[:, None, :] + s[None, :, None] * c[:, None, :]
    assert np.max(np.abs(u - want)) < 1e-9 * np.abs(uA).max()
    # the CLI says so
    p = tmp_path / "free.toml"
    pf.io.save(_bar(OIL), p)
    assert main(["modes", str(p), "--fmax", "300"]) == 0
    out = capsys.readouterr().out
    assert "of which 6 rigid-body modes at 0 Hz" in out
    assert sum(1 for line in out.splitlines() if line.split()[3:4] == ["rigid"]) == 6
    assert main(["modes", str(p), "--fmax", "300", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["rigid_body_modes"] == 6 and js["kinds"][:6] == ["rigid"] * 6


def test_rigid_modes_damped_and_above_f_min():
    """A lossy wall (complex K) keeps the six rigid modes; a band with
    f_min > 0 has none."""
    lossy = pf.Model(OIL, [pf.Node("A", (0, 0, 0), fluid="closed"),
                           pf.Node("B", (0, 0, 1.0), fluid="closed")],
                     [pf.Pipe("P", "A", "B", pf.Section(
                         16.5e-3, pf.Material(7850.0, 2.07e11, 0.3, loss_factor=0.02),
                         wall_thickness=1.2e-3))])
    ds = pf.natural_frequencies(lossy, f_max=300.0)
    assert int((ds.kind.values == "rigid").sum()) == 6
    assert np.all(ds.frequency.values[6:] > 0)
    ds = pf.natural_frequencies(_bar(OIL), f_max=300.0, f_min=1.0)
    assert "rigid" not in set(ds.kind.values) and ds.attrs["n_rigid_body_modes"] == 0


def test_liquid_column_between_open_ends_is_a_rigid_mode():
    """A clamped pipe open to reservoirs at both ends: the liquid column can
    move through it with no restoring force -- one rigid mode, all liquid
    (zeta uniform, P = 0), normalised to int rho_f Af w^2 = 1, so
    |zeta| = Af |w| = sqrt(Af / (rho_f L)) (geometry only)."""
    tube = _bar(OIL).element("P").section
    m = pf.Model(OIL, [pf.Node("A", (0, 0, 0), fluid="open", fixed="all"),
                       pf.Node("B", (0, 0, 1.0), fluid="open", fixed="all")],
                 [pf.Pipe("P", "A", "B", tube)])
    ds = pf.natural_frequencies(m, f_max=300.0)
    assert ds.attrs["n_rigid_body_modes"] == 1 and ds.kind.values[0] == "rigid"
    share = ds.energy_share.sel(mode=1)
    assert float(share.sel(energy_kind="axial_liquid")) == pytest.approx(1.0, abs=1e-12)
    Af = math.pi * 8.25e-3 ** 2
    zeta = ds.node_state.values[0, :, 13]
    np.testing.assert_allclose(np.abs(zeta), math.sqrt(Af / (870.0 * 1.0)), rtol=1e-9)
    assert np.max(np.abs(ds.node_state.values[0, :, 12])) < 1e-6    # P [Pa] per unit mode


def test_rigid_null_space_by_iteration_equals_the_dense_svd(monkeypatch):
    """The sparse path (inverse subspace iteration, used beyond 200
    unknowns) gives the same rigid subspace as the dense SVD (compared by
    their orthogonal projectors at the nodes)."""
    from pipefsi import analysis
    from pipefsi.solve.nodal import NodalSystem
    tee = pf.Model(OIL, [pf.Node("A", (0, 0, 0), fluid="closed"),
                         pf.Node("B", (0, 0, 0.6)), pf.Node("C", (0.5, 0, 0.6), fluid="closed"),
                         pf.Node("D", (0, 0.4, 0.6), fluid="closed")],
                   [pf.Pipe("P1", "A", "B", _bar(OIL).element("P").section),
                    pf.Pipe("P2", "B", "C", _bar(OIL).element("P").section),
                    pf.Pipe("P3", "B", "D", _bar(OIL).element("P").section)])
    system = NodalSystem(tee, 2 * math.pi * 300.0)
    X1 = analysis.rigid_body_basis(system)
    monkeypatch.setattr(analysis, "_DENSE_NULL_LIMIT", 0)
    X2 = analysis.rigid_body_basis(system)
    assert X1.shape[1] == X2.shape[1] == 6
    P1, P2 = (Q @ Q.conj().T for Q in (np.linalg.qr(X)[0] for X in (X1, X2)))
    assert np.max(np.abs(P1 - P2)) < 1e-9


def test_sensitivities_of_rigid_modes():
    """A density changes no static stiffness: the rigid modes stay at 0 Hz
    (derivative 0) and the elastic ones get theirs; a spring on a free DOF
    restrains them: an error naming the parameter."""
    from pipefsi.studies import sensitivities
    model = pf.Model(OIL, [pf.Node("A", (0, 0, 0), fluid="closed"),
                           pf.Node("B", (0, 0, 1.0), fluid="closed", springs={"ux": 0.0})],
                     [pf.Pipe("P", "A", "B", _bar(OIL).element("P").section)])
    ds = pf.natural_frequencies(model, f_max=300.0)
    s = sensitivities(model, ds, ["fluid.density"])
    assert np.all(s.dfrequency.values[:6] == 0)
    assert np.all(s.dfrequency.values[6:] < 0)        # heavier liquid, lower frequencies
    with pytest.raises(pf.SolverError, match="nodes.B.springs.ux.*rigid-body"):
        sensitivities(model, ds, ["nodes.B.springs.ux"])


def test_results_never_hold_nan_or_inf():
    """An FRF evaluated at (the computed value of) an undamped natural
    frequency is large and finite, never NaN or inf; at an exact
    singularity (0 Hz on a mechanism) it is an error saying why
    (test above)."""
    mm = _bar(OIL, a=CLAMP, b={"fixed": ["ux", "uz", "rx", "ry", "rz"]})
    fr = pf.natural_frequencies(mm, f_max=300).frequency.values
    h = pf.frequency_response(mm, fr, "B:fy", ["B:uy", "A:p", "P@0.5:my"])
    for v in h.data_vars.values():
        assert np.all(np.isfinite(v.values))
    assert np.abs(h["B:uy"].values[0]) > 1e3      # at resonance: m/N, huge


def test_frf_chunks_stay_within_the_memory_budget(monkeypatch):
    """frequency_response solves chunk by chunk (pipefsi.solve.frf.chunk_size,
    a 256 MiB budget per chunk): a line of 150 elements gets chunks no
    larger than a short line's; the chunk shrinks with the budget, down to
    one frequency, never to zero; and an FRF solved in chunks of at most 3
    (a small budget) equals the FRF solved in one chunk.

    What is not built: a model whose single-frequency factorisation exceeds
    the machine's memory gets chunks of one frequency and is neither refused
    nor given an estimate (docs/reliability.md, open items)."""
    from pipefsi.solve import frf as frf_mod
    from pipefsi.solve.nodal import NodalSystem
    steel = pf.Material(7850.0, 2.07e11, 0.3)
    tube = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3)
    n = 150
    nodes = [pf.Node(f"N{i}", (0, 0, 0.05 * i), fixed="all" if i in (0, n) else (),
                     fluid="closed" if i in (0, n) else None) for i in range(n + 1)]
    long = pf.Model(OIL, nodes, [pf.Pipe(f"P{i}", f"N{i}", f"N{i + 1}", tube)
                                 for i in range(n)])
    short = _bar(OIL, a=CLAMP, b=CLAMP)
    sys_long = NodalSystem(long, 2e3, stations="ends")
    sys_short = NodalSystem(short, 2e3, stations="ends")
    c_long, c_short = frf_mod.chunk_size(sys_long), frf_mod.chunk_size(sys_short)
    assert 1 <= c_long <= c_short
    budget = frf_mod._CHUNK_BYTES
    monkeypatch.setattr(frf_mod, "_CHUNK_BYTES", budget // 1000)
    small = frf_mod.chunk_size(sys_long)
    assert 1 <= small < c_long
    monkeypatch.setattr(frf_mod, "_CHUNK_BYTES", 1)
    assert frf_mod.chunk_size(sys_long) == 1          # never 0: one frequency at a time
    b = budget
    while frf_mod.chunk_size(sys_short) > 3 and b > 1:   # a budget of a few frequencies
        b //= 2
        monkeypatch.setattr(frf_mod, "_CHUNK_BYTES", b)
    c3 = frf_mod.chunk_size(sys_short)
    assert 1 <= c3 <= 3
    f = np.linspace(5.0, 900.0, 10)                   # at least four chunks
    a = pf.frequency_response(short, f, "A:q", "P@0.3:p")["P@0.3:p"].values
    monkeypatch.setattr(frf_mod, "_CHUNK_BYTES", budget)
    b = pf.frequency_response(short, f, "A:q", "P@0.3:p")["P@0.3:p"].values   # one chunk
    # the same system and the same elimination per frequency, so chunking can
    # change nothing but rounding (one point lies near the ~600 Hz liquid
    # resonance, |H| ~ 3e11); rtol 1e-12
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_a_solve_that_would_not_fit_in_memory_is_refused(monkeypatch, tmp_path, capsys):
    """With less memory available than one frequency's factorisation needs
    (simulated: the available memory is patched), natural_frequencies and
    frequency_response refuse before solving, with MemoryEstimateError
    naming the estimate and how to reduce it; the CLI exits 2 with one
    line.  The estimate is the compiled elimination's work memory (the
    solver's own ``work_bytes``, numba allocations that tracemalloc cannot
    see) plus the NumPy factorisation of the eigensolvers and the vectors;
    that second part is checked against what one frequency really
    allocates: the tracemalloc peak of the NumPy factorisation and solve at
    one frequency on a 60-element 3-D chain (measured 1.17 MB against 1.43
    MB; 5.9 MB in all) is below it, and not below a quarter of it."""
    import tracemalloc
    from pipefsi import analysis
    from pipefsi.solve.nodal import NodalSystem
    tube = _bar(OIL).element("P").section
    pts = [(0.3 * i, 0.1 * (i % 3), 0.07 * (i % 4)) for i in range(61)]
    chain = pf.Model(OIL, [pf.Node(f"N{i}", p, fixed="all" if i == 0 else (),
                                   fluid="closed" if i in (0, 60) else None)
                           for i, p in enumerate(pts)],
                     [pf.Pipe(f"P{i}", f"N{i}", f"N{i + 1}", tube) for i in range(60)])
    system = NodalSystem(chain, 2 * math.pi * 100.0, interior=True)
    w = np.array([2 * math.pi * 37.0])
    system.factorise(w).solve(np.ones((1, system.size), complex))        # warm-up
    tracemalloc.start()
    system.factorise(w).solve(np.ones((1, system.size), complex))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    from pipefsi.solve.kernel import work_bytes
    est = analysis.memory_estimate(system, 1)
    numpy_part = est - work_bytes(system.elimination_plan, 1)   # the rest: the compiled path's
    assert 0.25 * numpy_part < peak < numpy_part < est
    assert analysis.memory_estimate(system, 30) > est
    model = _bar(OIL, a=CLAMP)
    monkeypatch.setattr(analysis, "available_memory", lambda: 1000)
    # a solve this small is not checked at all on a real machine (its need is
    # below _MEMORY_CHECK_BYTES): the check is forced here
    monkeypatch.setattr(analysis, "_MEMORY_CHECK_BYTES", 0)
    with pytest.raises(pf.MemoryEstimateError, match=r"GiB.*available.*reduce the model"):
        pf.natural_frequencies(model, f_max=300.0)
    with pytest.raises(pf.MemoryEstimateError, match="frequency response"):
        pf.frequency_response(model, [10.0], "B:fx", "B:ux")
    p = tmp_path / "m.toml"
    pf.io.save(model, p)
    assert main(["modes", str(p), "--fmax", "300"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "GiB" in err and "natural frequencies" in err
    # the real machine: this small model fits (the check is silent)
    monkeypatch.undo()
    assert analysis.available_memory() is None or analysis.available_memory() > est
    pf.natural_frequencies(model, f_max=300.0)      # fits: the check is silent
