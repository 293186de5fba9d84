"""Parameter studies: sweeps, MAC tracking, sensitivities, calibration, execution.

References are closed forms (the decoupled liquid column ``f = n c / 2L``
and the ``c``-independence of the clamped tube's bending modes, both exact
for ``nu = 0``, docs/theory.md#field-equations), direct calls of the analyses the
sweep wraps, and finite differences of re-solved eigenvalues.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import pipefsi as pf
from pipefsi.cli import main
from pipefsi.errors import ModelError
from pipefsi.studies import (add_tracks, calibrate, frf_peaks, latin_hypercube_points, mac,
                             parse_values, path_unit_kind, random_points, sensitivities, sweep)
from pipefsi.studies import runner as sweep_mod

DATA = Path(__file__).parent / "data"
COLUMN = DATA / "sweep_column.toml"
L = 1.0          # m, length of the column model
F_MAX = 700.0    # Hz: 3 bending pairs and the first liquid mode
# Eigenvalues are converged to ~1e-12 relative (residual check 1e-8 on the
# vector); 1e-9 leaves room for the station-to-station interpolation.
RTOL_EIG = 1e-9


@pytest.fixture(scope="module")
def column():
    return pf.io.load(COLUMN)


# ------------------------------------------------------------ values, paths
def test_parse_values_ranges_lists_and_units():
    np.testing.assert_allclose(parse_values("0.3 m:0.9 m:7", "length"), np.linspace(0.3, 0.9, 7))
    np.testing.assert_allclose(parse_values("1 GPa,2e9, 3000 MPa", "pressure"), [1e9, 2e9, 3e9])
    np.testing.assert_allclose(parse_values("5:5:1", "length"), [5.0])
    for bad in ("1:2", "1:2:0", "1:2:x", "", "1 m:2 s:3", "1,inf"):
        with pytest.raises(ModelError):
            parse_values(bad, "length", "test")


def test_path_unit_kinds():
    assert path_unit_kind("materials.steel.youngs_modulus") == "pressure"
    assert path_unit_kind("sections.tube.wall_thickness") == "length"
    assert path_unit_kind("elements.H.length") == "length"
    assert path_unit_kind("elements.V1.resistance") == "resistance"
    assert path_unit_kind("nodes.N4.springs.uy") == "stiffness"
    assert path_unit_kind("nodes.N4.springs.rx") == "rotational_stiffness"
    assert path_unit_kind("nodes.N4.dampers.uz") == "damping"
    assert path_unit_kind("nodes.ACC.accumulator.mean_pressure") == "pressure"
    assert path_unit_kind("fluid.bulk_modulus") == "pressure"
    for bad in ("materials.steel.name", "nodes.A.position", "foo.bar", "sections.tube"):
        with pytest.raises(ModelError, match="parameter"):
            path_unit_kind(bad)


def test_samples_seeded_and_stratified():
    b = {"a": (0.0, 1.0), "b": (10.0, 20.0)}
    r1, r2 = random_points(b, 50, seed=3), random_points(b, 50, seed=3)
    assert r1 == r2 and r1 != random_points(b, 50, seed=4)
    n = 40
    lhs = latin_hypercube_points(b, n, seed=1)
    for k, (lo, hi) in b.items():
        x = np.array([p[k] for p in lhs])
        assert np.all((x >= lo) & (x <= hi))
        strata = np.floor((x - lo) / (hi - lo) * n).astype(int)
        assert sorted(strata) == list(range(n))      # each stratum exactly once


# ------------------------------------------------------------ sweeps
def test_grid_sweep_matches_closed_form_and_direct_calls(column):
    c = np.array([900.0, 1000.0, 1100.0, 1200.0])
    ds = sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=1)
    assert ds["frequency"].dims == ("sections.tube.wave_speed", "mode")
    assert ds["sections.tube.wave_speed"].attrs["units"] == "m/s"
    assert list(ds["status"].values) == ["done"] * 4
    # the liquid mode is n c / 2L (exact, decoupled)
    for i, ci in enumerate(c):
        f = ds["frequency"].values[i]
        k = ds["kind"].values[i]
        liq = f[k == "liquid"]
        np.testing.assert_allclose(liq, [ci / (2 * L)], rtol=RTOL_EIG)
    # the same numbers as natural_frequencies of the variant
    direct = pf.natural_frequencies(column.replace("sections.tube.wave_speed", 1100.0), F_MAX)
    n = int(ds["n_modes"].values[2])
    np.testing.assert_allclose(ds["frequency"].values[2, :n], direct["frequency"].values,
                               rtol=1e-12)


def test_mac_tracking_keeps_identity_through_a_crossing(column):
    # the liquid mode (c / 2L: 450 -> 600 Hz) crosses the third bending pair
    # (524 Hz, independent of c): by rank the 5th mode changes identity
    c = np.linspace(900.0, 1200.0, 7)
    ds = sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=1)
    kinds = ds["kind"].values
    rank_liquid = [int(np.flatnonzero(kinds[i] == "liquid")[0]) for i in range(c.size)]
    assert len(set(rank_liquid)) > 1                          # the crossing happens
    tf = ds["tracked_frequency"].values                       # (step, track)
    tk = ds["track_kind"].values
    assert tf.shape[1] == 7                                   # no track broken
    liquid = np.flatnonzero(tk == "liquid")
    assert liquid.size == 1
    np.testing.assert_allclose(tf[:, liquid[0]], c / (2 * L), rtol=RTOL_EIG)
    for t in np.flatnonzero(tk == "bending"):                 # each bending track constant
        np.testing.assert_allclose(tf[:, t], tf[0, t], rtol=RTOL_EIG)
    # re-tracking offline gives the same tracks
    again = add_tracks(ds.drop_vars(["mode_track", "tracked_frequency", "track_kind", "track"]))
    np.testing.assert_array_equal(again["mode_track"].values, ds["mode_track"].values)


def test_mac_definition():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((3, 8)) + 1j * rng.standard_normal((3, 8))
    M = mac(a, (2 - 3j) * a)                                  # scale-invariant
    np.testing.assert_allclose(np.diag(M), 1.0, rtol=1e-14)
    q = np.linalg.qr(a.T)[0].T                                # orthonormal rows
    np.testing.assert_allclose(mac(q, q), np.eye(3), atol=1e-14)


@pytest.mark.slow
def test_two_parameter_grid_and_lhs_sample(column):
    ds = sweep(column, {"sections.tube.wave_speed": [900.0, 1200.0],
                        "elements.P2.length": "0.6 m:0.8 m:2"}, f_max=F_MAX, workers=1,
               track_modes=False, points_per_element=0)
    assert ds["frequency"].dims == ("sections.tube.wave_speed", "elements.P2.length", "mode")
    for i, ci in enumerate([900.0, 1200.0]):
        for j, l2 in enumerate([0.6, 0.8]):
            f = ds["frequency"].values[i, j]
            liq = f[ds["kind"].values[i, j] == "liquid"]
            Lt = 0.4 + l2
            expect = np.arange(1, 10) * ci / (2 * Lt)
            np.testing.assert_allclose(liq, expect[expect <= F_MAX], rtol=RTOL_EIG)
    s = sweep(column, {"sections.tube.wave_speed": (900.0, 1200.0)}, sampling="lhs", n=3,
              seed=5, f_max=F_MAX, workers=1, points_per_element=0)
    assert s["frequency"].dims == ("point", "mode")
    for i, ci in enumerate(s["sections.tube.wave_speed"].values):
        liq = s["frequency"].values[i][s["kind"].values[i] == "liquid"]
        np.testing.assert_allclose(liq, [ci / (2 * L)], rtol=RTOL_EIG)


def test_frf_sweep_equals_direct_response(column):
    f = np.linspace(10.0, 600.0, 25)
    ds = sweep(column, {"sections.tube.wave_speed": [900.0, 1100.0]}, analysis="frf",
               frequencies=f, excite="M:fy", respond=["M:uy", "A:p"], workers=1)
    assert ds["M:uy"].dims == ("sections.tube.wave_speed", "frequency")
    d = pf.frequency_response(column.replace("sections.tube.wave_speed", 1100.0), f, "M:fy",
                              ["M:uy"])
    np.testing.assert_allclose(ds["M:uy"].values[1], d["M:uy"].values, rtol=1e-12)


def test_failed_point_is_recorded_not_fatal(column, tmp_path):
    out = tmp_path / "s.nc"
    ds = sweep(column, {"elements.P2.length": [0.6, -1.0]}, f_max=300.0, workers=1, output=out)
    assert list(ds["status"].values) == ["done", "failed"]
    assert "is outside length > 0" in str(ds["error"].values[1])
    assert ds.attrs["n_failed"] == 1
    saved = pf.io.load_dataset(out) if hasattr(pf.io, "load_dataset") else None
    from pipefsi.io.results import load_dataset
    saved = load_dataset(out)
    assert list(saved["status"].values) == ["done", "failed"]


def test_interrupted_sweep_resumes_without_recomputing(column, tmp_path, monkeypatch):
    out = tmp_path / "sweep.nc"
    c = [900.0, 1000.0, 1100.0, 1200.0]
    calls = []
    real = sweep_mod.evaluate_point

    def counting(model, values, spec, variant=None):
        calls.append(values["sections.tube.wave_speed"])
        return real(model, values, spec, variant)

    monkeypatch.setattr(sweep_mod, "evaluate_point", counting)

    def stop_after_two(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=1, output=out,
              progress=stop_after_two, checkpoint_s=1e9)
    assert calls == c[:2]
    from pipefsi.io.results import load_dataset
    part = load_dataset(out)                  # written on the interruption
    assert list(part["status"].values) == ["done", "done", "pending", "pending"]
    calls.clear()
    ds = sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=1, output=out)
    assert calls == c[2:]                     # only the missing points
    fresh = sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=1)
    np.testing.assert_allclose(ds["frequency"].values, fresh["frequency"].values, rtol=1e-12)
    np.testing.assert_array_equal(ds["mode_track"].values, fresh["mode_track"].values)
    calls.clear()
    sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=1, output=out)
    assert calls == []                        # complete: nothing recomputed
    # another sweep is not written over the file without asking
    with pytest.raises(ModelError, match="another sweep"):
        sweep(column, {"sections.tube.wave_speed": c[:2]}, f_max=F_MAX, workers=1, output=out)
    foreign = tmp_path / "notes.nc"
    foreign.write_text("my notes")
    with pytest.raises(ModelError, match="something else"):
        sweep(column, {"sections.tube.wave_speed": c[:1]}, f_max=F_MAX, workers=1,
              output=foreign)
    assert foreign.read_text() == "my notes"


@pytest.mark.slow
def test_process_pool_equals_in_process(column):
    c = [950.0, 1150.0]
    a = sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=2)
    b = sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=1)
    np.testing.assert_allclose(a["frequency"].values, b["frequency"].values, rtol=1e-12)


@pytest.mark.slow
def test_dask_local_cluster(column):
    distributed = pytest.importorskip("distributed")
    c = [950.0, 1150.0]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        a = sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX,
                  scheduler=cluster.scheduler_address)
    b = sweep(column, {"sections.tube.wave_speed": c}, f_max=F_MAX, workers=1)
    np.testing.assert_allclose(a["frequency"].values, b["frequency"].values, rtol=1e-12)


@pytest.mark.slow
def test_unreachable_scheduler_is_a_clear_error(column):
    pytest.importorskip("distributed")
    with pytest.raises(ModelError, match="cannot reach the Dask scheduler"):
        sweep(column, {"sections.tube.wave_speed": [900.0, 1000.0]}, f_max=F_MAX,
              scheduler="tcp://127.0.0.1:1")


# ------------------------------------------------------------ sensitivities
def test_sensitivity_closed_form_liquid_and_bending(column):
    ds = pf.natural_frequencies(column, F_MAX)
    s = sensitivities(column, ds, ["sections.tube.wave_speed"])
    d = s["dfrequency"].values[:, 0]
    liq = ds["kind"].values == "liquid"
    # f = c / 2L  ->  df/dc = 1 / 2L exactly; the bending modes do not depend on c.
    # The matrix derivative is a central difference (h = 1e-5 c): O(h^2) truncation,
    # rounding ~1e-16 / 1e-5; 1e-8 relative bounds both.
    np.testing.assert_allclose(d[liq], 1 / (2 * L), rtol=1e-8)
    np.testing.assert_allclose(d[~liq], 0.0, atol=1e-8 / (2 * L))


def test_sensitivity_scaling_laws(column):
    # G follows E (no shear modulus given), so every structural frequency
    # scales as sqrt(E): elasticity 1/2; the decoupled liquid mode does not
    # feel E. f = c / 2L gives the elasticity -P2/L = -0.6 to the length of P2.
    ds = pf.natural_frequencies(column, F_MAX)
    s = sensitivities(column, ds, ["materials.steel.youngs_modulus", "elements.P2.length"])
    el = s["elasticity"].values
    liq = ds["kind"].values == "liquid"
    np.testing.assert_allclose(el[~liq, 0], 0.5, rtol=1e-7)    # difference error 1e-10
    np.testing.assert_allclose(el[liq, 0], 0.0, atol=1e-7)
    np.testing.assert_allclose(el[liq, 1], -0.6, rtol=1e-7)


@pytest.mark.parametrize("path", ["materials.steel.youngs_modulus", "elements.P2.length",
                                  "nodes.M.springs.uy", "materials.steel.density"])
def test_sensitivity_against_finite_differences(column, path):
    ds = pf.natural_frequencies(column, F_MAX)
    s = sensitivities(column, ds, [path])
    d = s["dfrequency"].values[:, 0]
    p0 = float(s["value"].values[0])
    h = 1e-4 * (abs(p0) if p0 else 1e5)
    # forward differences: a repeated frequency that a parameter splits (the
    # spring in uy) has one-sided derivatives, returned in ascending order
    fp = pf.natural_frequencies(column.replace(path, p0 + h), F_MAX)["frequency"].values
    fm = pf.natural_frequencies(column.replace(path, p0 - h), F_MAX)["frequency"].values if \
        p0 - h > 0 or path.endswith("uy") is False else None
    fwd = (fp - ds["frequency"].values) / h
    scale = np.max(np.abs(d))
    # forward difference error ~ h f'' ~ 1e-4 relative; eigenvalue noise 1e-12 / 1e-4
    np.testing.assert_allclose(fwd, d, rtol=0, atol=3e-4 * scale)
    if fm is not None and not path.endswith("uy"):
        cen = (fp - fm) / (2 * h)            # central: O(h^2) = 1e-8
        np.testing.assert_allclose(cen, d, rtol=0, atol=1e-6 * scale)


@pytest.mark.slow
def test_sensitivity_of_a_damped_mode():
    # a cantilevered tube with a dashpot at the tip: complex eigenvalues
    steel = pf.Material(7850.0, 2.07e11, 0.3, name="steel")
    tube = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3, name="tube")
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"),
             pf.Node("B", (0, 0, 0.8), fluid="closed", dampers={"uy": 20.0})]
    m = pf.Model(pf.Fluid(870.0, 1.4e9), nodes, [pf.Pipe("P", "A", "B", tube)])
    ds = pf.natural_frequencies(m, 200.0)
    assert np.any(ds["damping_ratio"].values > 1e-3)
    path = "nodes.B.dampers.uy"
    s = sensitivities(m, ds, [path])
    h = 1e-3
    fp = pf.natural_frequencies(m.replace(path, 20.0 + h), 200.0)
    fm = pf.natural_frequencies(m.replace(path, 20.0 - h), 200.0)
    damped = ds["damping_ratio"].values > 1e-6
    for var, key in (("frequency", "dfrequency"), ("damping_ratio", "ddamping_ratio")):
        cen = (fp[var].values - fm[var].values) / (2 * h)
        d = s[key].values[:, 0]
        # central difference O(h^2): relative 1e-6 of the largest derivative
        np.testing.assert_allclose(cen[damped], d[damped], rtol=0,
                                   atol=1e-6 * np.max(np.abs(d[damped])))


# ------------------------------------------------------------ calibration
@pytest.mark.slow
def test_calibration_recovers_known_parameters(column):
    # c = 920 keeps the liquid mode (460 Hz) below the third bending pair
    # (502 Hz at E = 190 GPa), as in the starting model: the default
    # identification by nearest frequency is right (a crossing needs ``modes``)
    truth = column.replace("sections.tube.wave_speed", 920.0) \
        .replace("materials.steel.youngs_modulus", 1.9e11)
    ds = pf.natural_frequencies(truth, F_MAX)
    _, first = np.unique(ds["multiplet"].values, return_index=True)
    measured = ds["frequency"].values[np.sort(first)]
    res = calibrate(column, {"sections.tube.wave_speed": (800.0, 1400.0),
                             "materials.steel.youngs_modulus": (1.5e11, 2.5e11)},
                    measured, f_max=F_MAX)
    assert res.success
    # exact data: the fit is limited by the optimiser's tolerance (1e-8 on the cost)
    assert res.values["sections.tube.wave_speed"] == pytest.approx(920.0, rel=1e-6)
    assert res.values["materials.steel.youngs_modulus"] == pytest.approx(1.9e11, rel=1e-6)
    np.testing.assert_allclose(res.fitted, measured, rtol=1e-7)
    assert "fitted" in res.table()


@pytest.mark.slow
def test_calibration_follows_modes_through_a_crossing(column):
    # start c = 900 (liquid 450 Hz below the 524 Hz bending pair), truth
    # c = 1200 (600 Hz, above it): by rank the liquid mode is the wrong one
    truth = column.replace("sections.tube.wave_speed", 1200.0)
    ds = pf.natural_frequencies(truth, F_MAX)
    liquid = float(ds["frequency"].values[ds["kind"].values == "liquid"][0])
    bend3 = float(ds["frequency"].values[ds["kind"].values == "bending"][-1])
    start = column.replace("sections.tube.wave_speed", 900.0)
    d0 = pf.natural_frequencies(start, F_MAX)
    liq0 = int(d0["mode"].values[d0["kind"].values == "liquid"][0])
    b30 = int(d0["mode"].values[d0["kind"].values == "bending"][-1])
    res = calibrate(start, {"sections.tube.wave_speed": (800.0, 1400.0)}, [liquid, bend3],
                    modes=[liq0, b30], f_max=F_MAX)
    assert res.values["sections.tube.wave_speed"] == pytest.approx(1200.0, rel=1e-6)
    assert np.all(res.mac > 0.9)


def test_calibration_rejects_bad_input(column):
    with pytest.raises(ModelError):
        calibrate(column, {}, [100.0])
    with pytest.raises(ModelError):
        calibrate(column, {"sections.tube.wave_speed": (1400.0, 800.0)}, [100.0])
    with pytest.raises(ModelError):
        calibrate(column, {"sections.tube.wave_speed": (800.0, 1400.0)}, [-1.0])


def test_frf_peaks_of_a_single_dof_oscillator():
    # |H| of m x'' + c x' + k x = F peaks at wn sqrt(1 - 2 zeta^2)
    fn, zeta = 50.0, 0.02
    f = np.linspace(1.0, 120.0, 20001)
    r = f / fn
    H = 1.0 / (1 - r ** 2 + 2j * zeta * r)
    peaks = frf_peaks(f, H)
    assert peaks.size == 1
    # parabolic refinement on a 6 mHz grid: error far below 1e-5 relative
    assert peaks[0] == pytest.approx(fn * math.sqrt(1 - 2 * zeta ** 2), rel=1e-5)


# ------------------------------------------------------------ command line
def test_cli_sweep_json_contract_and_resume(tmp_path, capsys):
    out = tmp_path / "s.nc"
    args = ["sweep", str(COLUMN), "--param", "sections.tube.wave_speed=900 m/s:1200 m/s:3",
            "--fmax", "700", "--workers", "1", "--json", "-o", str(out)]
    assert main(args) == 0
    js = json.loads(capsys.readouterr().out)
    assert [p["values"]["sections.tube.wave_speed"] for p in js["points"]] == [900, 1050, 1200]
    for p in js["points"]:
        c = p["values"]["sections.tube.wave_speed"]
        liq = [f for f, k in zip(p["frequencies_hz"], p["kinds"]) if k == "liquid"]
        assert liq == pytest.approx([c / 2], rel=RTOL_EIG)
        assert len(p["damping_ratios"]) == len(p["frequencies_hz"])
    assert main(args) == 0                     # resumes: complete, nothing to do
    assert json.loads(capsys.readouterr().out) == js


def test_cli_sensitivity_and_calibrate(tmp_path, capsys):
    assert main(["sensitivity", str(COLUMN), "--param", "sections.tube.wave_speed",
                 "--fmax", "700", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    i = js["kinds"].index("liquid")
    assert js["dfrequency_dp"][i][0] == pytest.approx(1 / (2 * L), rel=1e-8)
    assert main(["sensitivity", str(COLUMN), "--param", "sections.tube.nope", "--fmax",
                 "700"]) == 2
    assert "nope" in capsys.readouterr().err
    # calibrate the wave speed to the liquid mode measured at 480 Hz: c = 960 m/s
    out = tmp_path / "fitted.toml"
    assert main(["calibrate", str(COLUMN), "--param", "sections.tube.wave_speed=800,1300",
                 "--measured", "480", "--modes", "5", "--fmax", "700", "--json",
                 "-o", str(out)]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["values"]["sections.tube.wave_speed"] == pytest.approx(960.0, rel=1e-7)
    fitted = pf.io.load(out)
    assert fitted.sections[0].wave_speed == pytest.approx(960.0, rel=1e-7)
    assert main(["calibrate", str(COLUMN), "--param", "sections.tube.wave_speed=800,1300",
                 "--measured", "480", "-o", str(out)]) == 2          # exists: not replaced
    assert "exists" in capsys.readouterr().err


def test_cli_sweep_errors(tmp_path, capsys):
    base = ["sweep", str(COLUMN), "--fmax", "700", "--workers", "1"]
    for param, msg in (("elements.X.length=1:2:2", "unknown element 'X'"),
                       ("materials.steel.youngs_modulus=1 m:2 m:2", "is not a pressure"),
                       ("sections.tube.wave_speed", "expected PATH=VALUES"),
                       ("sections.tube.wave_speed=1:2", "expected a:b:n")):
        assert main(base + ["--param", param]) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err and err.count("\n") == 1
    assert main(base + ["--param", "elements.P2.length=0.6,-1", "--quiet"]) == 1
    assert "1 of 2 points failed" in capsys.readouterr().err
