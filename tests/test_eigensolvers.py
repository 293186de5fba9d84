"""The eigensolver's three paths give the same natural frequencies.

* undamped models: Wittrick-Williams counts and Newton on the node system;
* damped models: continuation from the conservative model, certified by the
  argument principle on the region's boundary;
* the cell algorithm (argument principle per cell, Beyn, refinement), the
  fallback of the continuation.

Each pair solves the same exact eigenproblem by different means, so they
agree to rounding: rtol 1e-9 on the eigenvalues (measured 1e-14 .. 1e-11;
the bound of the issue that replaced the station-level solver).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pipefsi as pf
import pipefsi.analysis
from pipefsi.solve import eigen
from pipefsi.variants import damping_scaled

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _cells(monkeypatch, model, f_max):
    monkeypatch.setattr(pipefsi.analysis, "damped_by_continuation", lambda *a, **k: None)
    return pf.natural_frequencies(model, f_max=f_max)


@pytest.mark.parametrize("name, f_max", [("system1.toml", 300.0), ("tee.toml", 400.0),
                                         ("hose_accumulator.toml", 300.0)])
def test_continuation_equals_cell_algorithm(monkeypatch, caplog, name, f_max):
    model = pf.io.load(EXAMPLES / name)
    assert pf.is_damped(model)
    with caplog.at_level("DEBUG", logger="pipefsi.solve.eigen"):
        a = pf.natural_frequencies(model, f_max=f_max)
    # the continuation gave this result (it logs why whenever it gives up)
    assert not any("continuation" in r.getMessage() for r in caplog.records)
    with monkeypatch.context() as mp:
        b = _cells(mp, model, f_max)
    assert a.sizes["mode"] == b.sizes["mode"] > 5
    np.testing.assert_allclose(a.omega.values, b.omega.values, rtol=1e-9)
    # the same eigenspaces: multiplets and kinds
    assert list(a.kind.values) == list(b.kind.values)


def test_continuation_failure_falls_back(monkeypatch, caplog):
    # a Newton step that never converges: the cell algorithm takes over and
    # the result is the same
    model = pf.io.load(EXAMPLES / "tee.toml")
    ref = pf.natural_frequencies(model, f_max=300.0)
    monkeypatch.setattr(eigen, "_newton_clusters", lambda *a, **k: None)
    with caplog.at_level("DEBUG", logger="pipefsi.solve.eigen"):
        ds = pf.natural_frequencies(model, f_max=300.0)
    assert any("continuation" in r.getMessage() for r in caplog.records)
    np.testing.assert_allclose(ds.omega.values, ref.omega.values, rtol=1e-9)


def test_count_mismatch_falls_back(monkeypatch, caplog):
    # the certification: if the region's count disagrees with what was
    # followed, the result must not be returned as complete
    model = pf.io.load(EXAMPLES / "system1.toml")
    ref = pf.natural_frequencies(model, f_max=200.0)
    real = eigen._region_count
    monkeypatch.setattr(eigen, "_region_count", lambda *a, **k: (real(*a, **k)[0] + 1, 0))
    with caplog.at_level("DEBUG", logger="pipefsi.solve.eigen"):
        ds = pf.natural_frequencies(model, f_max=200.0)
    assert any("counted" in r.getMessage() for r in caplog.records)
    np.testing.assert_allclose(ds.omega.values, ref.omega.values, rtol=1e-9)


def test_undamped_wittrick_williams_equals_cell_algorithm():
    # an undamped L-frame: WW + Newton against the cell algorithm run directly
    model = damping_scaled(pf.io.load(EXAMPLES / "system2.toml"), 0.0)
    assert not pf.is_damped(model)
    wmax = 2 * math.pi * 400.0
    system = pipefsi.analysis._system_for(model, wmax, False, 0.5)
    a = eigen.undamped_eigenvalues(system, 0.0, wmax)
    b = eigen.eigenvalues_in_band(system, 0.0, wmax, damped=True, max_damping_ratio=0.01)
    assert a.omega.size == b.omega.size > 10
    np.testing.assert_allclose(a.omega.real, b.omega.real, rtol=1e-9)
    assert np.all(np.abs(b.omega.imag) < 1e-9 * np.abs(b.omega))


def test_damping_scaled_is_conservative_at_zero_and_identity_at_one():
    for name in ("system1.toml", "tee.toml", "hose_accumulator.toml"):
        model = pf.io.load(EXAMPLES / name)
        assert not pf.is_damped(damping_scaled(model, 0.0))
        w = 2 * math.pi * np.array([13.0 + 2j, 170.0 - 5j])
        s1 = pipefsi.analysis._system_for(model, 2 * math.pi * 300, True, 0.5)
        s2 = pipefsi.analysis._system_for(damping_scaled(model, 1.0), 2 * math.pi * 300, True, 0.5)
        # identical systems (rtol 1e-14: the same arithmetic)
        a = [m.toarray() for m in s1.matrices(w)]
        b = [m.toarray() for m in s2.matrices(w)]
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-14 * np.abs(x).max())


def _clamped_line(split: bool):
    fl = pf.Fluid(870.0, 1.4e9)
    steel = pf.Material(7850.0, 2.07e11, 0.3)
    tube = pf.Section(0.0165, steel, wall_thickness=0.0012)
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, 2.0), fixed="all", fluid="closed")]
    if not split:
        return pf.Model(fl, nodes, [pf.Pipe("P", "A", "B", tube)])
    nodes.insert(1, pf.Node("M", (0, 0, 1.0)))
    return pf.Model(fl, nodes, [pf.Pipe("P1", "A", "M", tube), pf.Pipe("P2", "M", "B", tube)])


def test_modes_at_rest_on_every_node_are_found(caplog):
    # A clamped line split at its middle: the antisymmetric torsion and axial
    # modes have the middle node at rest, so the nodes alone do not see them
    # (the count does: Wittrick-Williams includes each element's clamped
    # resonances).  The solver must retry with interior nodes and give the
    # same spectrum as the unsplit line (rtol 1e-9: the same exact problem).
    whole = pf.natural_frequencies(_clamped_line(False), f_max=2500.0)
    with caplog.at_level("DEBUG", logger="pipefsi.solve.eigen"):
        split = pf.natural_frequencies(_clamped_line(True), f_max=2500.0)
    assert any("not certified" in r.getMessage() for r in caplog.records)
    assert "torsion" in set(whole.kind.values)
    assert whole.sizes["mode"] == split.sizes["mode"] > 10
    np.testing.assert_allclose(split.omega.values, whole.omega.values, rtol=1e-9)
    assert list(split.kind.values) == list(whole.kind.values)


@pytest.mark.parametrize("name", ["system1.toml", "tee.toml", "hose_accumulator.toml"])
def test_system_with_values_equals_a_fresh_one(name):
    # the continuation re-uses the system's structure for each damping step:
    # the matrices must be those of a system built from the variant (same
    # arithmetic: rtol 1e-14)
    from pipefsi.solve.nodal import NodalSystem
    model = pf.io.load(EXAMPLES / name)
    base = NodalSystem(model, 2000.0, interior=True)
    w = np.array([60.0 + 4j, 700.0 - 3j])
    for t in (0.0, 0.4):
        variant = damping_scaled(model, t)
        a = [m.toarray() for m in base.with_values(variant).matrices(w)]
        b = [m.toarray() for m in NodalSystem(variant, 2000.0, interior=True).matrices(w)]
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-14 * np.abs(y).max())


@pytest.mark.parametrize("height", [2.9, 3.1, 4.4, 6.2, 9.0])
def test_stacked_cells_of_a_growing_search_keep_their_levels_off_the_real_axis(height):
    """A growing search (models with flow) stacks columns symmetric about the real
    axis, where an undamped model with flow has its eigenvalues: no level may lie
    on it, for any shift of the levels.  (An even stack put its middle level on
    the axis; the clamped semicircle with flow of examples/bend_with_flow.toml
    then failed with 'could not place contours away from eigenvalues'.)"""
    for shift in (0.0, 0.29, -0.4, 0.4, 0.18):
        cell = eigen._Cell(1.0, 2.0, -height / 2, height / 2, shift=shift)
        subs = cell.stack(True)
        assert len(subs) % 2 == 1
        assert subs[0].y0 == cell.y0 and subs[-1].y1 == cell.y1
        h = height / len(subs)
        for sub in subs[1:]:
            assert abs(sub.y0) >= 0.09 * h        # levels stay off the axis by 0.1 of a cell


@pytest.mark.slow
def test_undamped_semicircle_with_flow_finds_its_real_modes():
    """The example that exposed the even stack, to 30 Hz (slow: 8 s; the example
    test of tests/test_modelfile.py takes it to 100 Hz): all modes real, and those
    below 10 Hz the same as a search to 10 Hz finds (other cells, other levels);
    Newton refines each to ~1e-12, so 1e-9 leaves room for the conditioning."""
    m = pf.io.load(Path(__file__).resolve().parents[1] / "examples" / "bend_with_flow.toml")
    ds = pf.natural_frequencies(m, f_max=30.0)
    assert np.max(np.abs(ds.damping_ratio.values)) < 1e-9
    low = pf.natural_frequencies(m, f_max=10.0).omega.values
    w = ds.omega.values
    w = w[w.real < 2 * np.pi * 10.0]
    assert w.size == low.size and np.allclose(w, low, rtol=1e-9, atol=0.0)
