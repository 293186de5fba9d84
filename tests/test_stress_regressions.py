"""Regression cases found by random stress runs of the eigensolver.

Completeness is checked by consistency: the modes of a band must be the same
whatever the band's upper end (the cells are laid out differently each time).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse.linalg as spl

import pipefsi as pf
from pipefsi.solve import eigen
from oracles.station import eigen as station_eigen
from oracles.station.system import GlobalSystem

DATA = Path(__file__).parent / "data"


def _winding(system, corners, n0: int = 60, max_step: float = 0.25) -> float:
    """Winding number of ``det G`` along the closed polygon ``corners`` [rad/s].

    Independent of the solver: ``det G`` of the station-level system (the
    previous solver, kept as the oracle in tests/oracles/station) from its
    sparse LU, ``n0`` equal steps per side, each bisected until the phase
    turns by less than ``max_step`` rad -- about a sixth of the solver's pi/2
    bound.
    """
    def phase(z: complex) -> float:
        return station_eigen.logdet(spl.splu(system.matrix(z))).imag

    total = 0.0
    for a, b in zip(corners, corners[1:] + corners[:1]):
        ts = list(np.linspace(0.0, 1.0, n0 + 1))
        ph = [phase(a + t * (b - a)) for t in ts]
        i = 0
        while i < len(ts) - 1:
            d = (ph[i + 1] - ph[i] + math.pi) % (2 * math.pi) - math.pi
            if abs(d) > max_step and ts[i + 1] - ts[i] > 1e-9:
                tm = 0.5 * (ts[i] + ts[i + 1])
                ts.insert(i + 1, tm)
                ph.insert(i + 1, phase(a + tm * (b - a)))
                continue
            total += d
            i += 1
    return total / (2 * math.pi)


def _loss_factor_frame(eta: float) -> pf.Model:
    """Liquid-free L frame (as in test_damping): a loss factor eta scales every
    eigenvalue by sqrt(1 + j eta) exactly."""
    fl = pf.Fluid(1e-9, 1e18)
    mat = pf.Material(7850.0, 2.07e11, 0.3, loss_factor=eta)
    sec = pf.Section(0.0165, mat, wall_thickness=0.0012)
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, 0.8)),
             pf.Node("C", (0.5, 0, 0.8), fixed=["ux", "uy", "uz"], fluid="closed")]
    return pf.Model(fl, nodes, [pf.Pipe("P1", "A", "B", sec), pf.Pipe("P2", "B", "C", sec)])


def _cell_algorithm_only(monkeypatch) -> None:
    """Damped models are solved by continuation from the conservative model;
    these cases test the cell algorithm (the fallback), so switch the
    continuation off."""
    import pipefsi.analysis
    monkeypatch.setattr(pipefsi.analysis, "damped_by_continuation", lambda *a, **k: None)


@pytest.fixture(scope="module")
def undamped_frame_omega() -> np.ndarray:
    """Eigenvalues [rad/s] of the undamped frame below 900 Hz."""
    return pf.natural_frequencies(_loss_factor_frame(0.0), f_max=900.0).omega.values


def test_spoilt_pass1_approximation_is_solved_again(monkeypatch, caplog, undamped_frame_omega):
    """Stress seed 9: a cell with 9 eigenvalues, one 4 % of its width from an
    edge, gave pass-1 approximations off by up to 3.5 Hz (one spurious), so no
    counted circle could confirm them ("could not isolate").  Such a cell is now
    laid out again in halves.  Here one pass-1 approximation of one cell is
    replaced by a spurious point (the midpoint of two of its eigenvalues) every
    time that cell is evaluated; the result must still be complete and exact:
    the damped eigenvalues equal the undamped ones times sqrt(1 + 0.05 j)
    (rtol 1e-9, as in test_damping: refined eigenvalues agree to ~1e-13)."""
    w0 = undamped_frame_omega
    orig = eigen._beyn_from_moments
    spoilt: list[tuple[complex, float]] = []

    def spoil(A0, A1, k, center, radius):
        lam, X, sv = orig(A0, A1, k, center, radius)
        if k >= 2 and (not spoilt or spoilt[0] == (center, radius)):
            spoilt[:1] = [(center, radius)]
            lam = lam.copy()
            lam[1] = 0.5 * (lam[0] + lam[1])
        return lam, X, sv

    monkeypatch.setattr(eigen, "_beyn_from_moments", spoil)
    _cell_algorithm_only(monkeypatch)
    with caplog.at_level("DEBUG", logger="pipefsi.solve.eigen"):
        ds = pf.natural_frequencies(_loss_factor_frame(0.05), f_max=900.0)
    assert spoilt, "the spoilt cell was never evaluated: the test would prove nothing"
    assert any("re-solving" in r.getMessage() for r in caplog.records)
    w1 = ds.omega.values
    assert w1.size == w0.size > 5
    np.testing.assert_allclose(w1, w0 * np.sqrt(1 + 0.05j), rtol=1e-9)



def test_refined_eigenvalue_in_the_wrong_cell_is_caught(monkeypatch, caplog, undamped_frame_omega):
    """A circle led by a poor approximation may confirm an eigenvalue of another
    cell (or of none), while one of the cell's own is never found; only the
    per-cell check (each cell holds exactly its count) can tell.  Here the first
    refinement moves one refined eigenvalue up by 2.5 initial cell widths (into
    another cell: cells are at most about twice that wide); the check must
    reject the round and the final result be exact (rtol 1e-9 against the
    sqrt(1 + j eta) scaling, as above)."""
    w0 = undamped_frame_omega
    orig = eigen._refine
    calls = []

    def misplace(s, approx, vecs, width, floor):
        calls.append(1)
        moved = False
        for lam, X in orig(s, approx, vecs, width, floor):
            if len(calls) == 1 and not moved and lam.size == 1:
                lam = lam + 2.5 * width
                moved = True
            yield lam, X

    monkeypatch.setattr(eigen, "_refine", misplace)
    _cell_algorithm_only(monkeypatch)
    with caplog.at_level("DEBUG", logger="pipefsi.solve.eigen"):
        ds = pf.natural_frequencies(_loss_factor_frame(0.05), f_max=900.0)
    assert len(calls) >= 2 and any("re-solving" in r.getMessage() for r in caplog.records)
    w1 = ds.omega.values
    assert w1.size == w0.size > 5
    np.testing.assert_allclose(w1, w0 * np.sqrt(1 + 0.05j), rtol=1e-9)


def test_edge_shared_with_a_done_cell_moves_with_it():
    """Stress seed 16 (f_max 1 kHz): a cell being solved again, whose right
    neighbour was already done, took its right edge for the band's end and moved
    it outward over the neighbour; both then counted the same eigenvalue (two
    approximations, one eigenvalue: "could not isolate").  Now the shared edge
    moves to a gap and the neighbour is redone with its new left edge: the cells
    still tile the band without overlap or hole."""
    def make_cell(a, b):
        return eigen._Cell(a, b, -0.5 * (b - a), 0.5 * (b - a))

    done = [(make_cell(0.0, 10.0), 1, np.array([5.0 + 0j]), np.zeros((3, 1))),
            (make_cell(20.0, 30.0), 1, np.array([25.0 + 0j]), np.zeros((3, 1)))]
    pending = [make_cell(10.0, 20.0)]
    eigen._move_edge(pending, done, 19.9 + 0.1j, make_cell, 1e-3, [13.0 + 0j, 25.0 + 0j])
    cells = sorted([c for c, *_ in done] + pending, key=lambda c: c.x0)
    assert [c.x0 for c in cells][0] == 0.0 and cells[-1].x1 == 30.0
    for a, b in zip(cells[:-1], cells[1:]):
        assert a.x1 == b.x0
    moved = [c for c in cells if c.x0 < 19.9 < c.x1]
    assert moved and min(abs(19.9 - moved[0].x0), abs(moved[0].x1 - 19.9)) > 0.5

@pytest.mark.slow
def test_dense_damped_spectrum_any_band_end():
    """Once: edges oscillated between two close eigenvalues (500 Hz) or crept
    towards the band end (637 Hz) until the solver gave up.  Now every band
    gives the same modes below its end; rtol 1e-7 (refined eigenvalues agree
    to ~1e-12; 1e-7 leaves room for clusters resolved differently)."""
    m = pf.io.load(DATA / "stress_dense_damped.toml")
    ref = pf.natural_frequencies(m, f_max=1000.0)
    for f_max in (500.0, 637.0):
        ds = pf.natural_frequencies(m, f_max=f_max)
        cut = 0.98 * f_max
        a = ref.frequency.values[ref.frequency.values < cut]
        b = ds.frequency.values[ds.frequency.values < cut]
        assert a.size == b.size
        np.testing.assert_allclose(b, a, rtol=1e-7)


@pytest.mark.slow
def test_damping_limit_is_a_property_of_the_result():
    """A mode with damping ratio 0.57 was reported or not depending on the cell
    layout; now the result holds exactly the modes with ratio <= max_damping_ratio."""
    m = pf.io.load(DATA / "stress_overdamped.toml")
    a = pf.natural_frequencies(m, f_max=1000.0)
    b = pf.natural_frequencies(m, f_max=637.0)
    assert float(a.damping_ratio.max()) <= 0.5 and float(b.damping_ratio.max()) <= 0.5
    cut = 0.98 * 637.0
    fa = a.frequency.values[a.frequency.values < cut]
    fb = b.frequency.values[b.frequency.values < cut]
    assert fa.size == fb.size
    np.testing.assert_allclose(fa, fb, rtol=1e-7)
    c = pf.natural_frequencies(m, f_max=100.0, max_damping_ratio=0.7)
    assert np.any(np.isclose(c.frequency.values, 17.9671, atol=1e-3))
    assert np.isclose(c.damping_ratio.values, 0.5702, atol=1e-3).any()


@pytest.mark.slow
def test_dense_damped_cluster_seed9():
    """Stress seed 9, trial 0 (damped, 125 modes to 1 kHz): once "could not isolate
    the eigenvalue(s) near 944.228 Hz" -- a spurious pass-1 approximation, the
    true pair being 947.72 + 42.76j and 947.73 + 45.94j Hz.  Checked independently
    of the solver's contours: the winding number of det G around the searched
    region of [880, 1000) Hz (Im from -5 Hz up to damping ratio 0.5) equals the
    number of modes reported there, and a circle around each of them, a third of
    the distance to the nearest other one, winds exactly once (the reported
    values are distinct eigenvalues, none spurious).  Counts are integers to
    1e-6 (the phase is exact to rounding; a miss would be off by 1)."""
    m = pf.io.load(DATA / "known_failure_seed9.toml")
    ds = pf.natural_frequencies(m, f_max=1000.0)
    assert float(ds.residual.max()) < 1e-10
    om = ds.omega.values
    system = GlobalSystem(m, 2 * math.pi * 1000.0 * (1.3 + math.tan(math.asin(0.5))))
    tan = math.tan(math.asin(0.5))
    x0, x1 = 2 * math.pi * 880.0, 2 * math.pi * 1000.0
    y0 = -2 * math.pi * 5.0
    region = [complex(x0, y0), complex(x1, y0), complex(x1, tan * x1), complex(x0, tan * x0)]
    k = _winding(system, region)
    sel = om[(om.real >= x0) & (om.real < x1)]
    assert abs(k - round(k)) < 1e-6
    assert round(k) == sel.size >= 6
    for z in sel:
        d = np.min(np.abs(np.delete(om, np.argmin(np.abs(om - z))) - z))
        circle = list(z + d / 3 * np.exp(2j * math.pi * np.arange(12) / 12))
        assert _winding(system, circle, n0=4) == pytest.approx(1.0, abs=1e-6)
