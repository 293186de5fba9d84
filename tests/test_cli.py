"""The command line: contract of docs/model-format.md, outputs, one-line errors (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pipefsi as pf
from pipefsi.cli import main
from pipefsi.io import load
from pipefsi.io.results import load_dataset

EX = Path(__file__).resolve().parents[1] / "examples"
S1 = str(EX / "system1.toml")


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_version_and_help(capsys):
    rc, out, _ = _run(capsys, "--version")
    assert rc == 0 and out.startswith("pipefsi ")
    rc, out, _ = _run(capsys, "--help")
    assert rc == 0 and "pipefsi modes" in out and "examples:" in out


def test_check(capsys):
    rc, out, err = _run(capsys, "check", S1)
    assert rc == 0 and "OK" in out and "6 nodes" in out and err == ""


def test_modes_json_contract(capsys):
    """frequencies_hz ascending, a double mode listed twice, damping_ratios same length,
    equal to the Python API's result."""
    rc, out, _ = _run(capsys, "modes", S1, "--fmax", "150", "--json")
    assert rc == 0
    d = json.loads(out)
    f = np.array(d["frequencies_hz"])
    assert np.all(np.diff(f) >= 0) and len(d["damping_ratios"]) == f.size
    ref = pf.natural_frequencies(load(S1), f_max=150.0)
    np.testing.assert_allclose(f, ref.frequency.values, rtol=1e-12)
    assert np.sum(np.isclose(f, f[0], rtol=1e-9)) == 2          # bending pair
    assert all(k in d for k in ("kinds", "energy_shares"))


def test_modes_table_units_and_fmin(capsys):
    rc, out, _ = _run(capsys, "modes", S1, "--fmin", "50 Hz", "--fmax", "0.1 kHz")
    assert rc == 0 and "in [50, 100] Hz" in out


def test_frf_json_contract(capsys):
    """--points evenly spaced frequencies, ends included; SI response per unit excitation."""
    rc, out, _ = _run(capsys, "frf", S1, "--excite", "C2:fx", "--respond", "ACC:p",
                      "--fmin", "1", "--fmax", "300", "--points", "7", "--json")
    assert rc == 0
    d = json.loads(out)
    np.testing.assert_allclose(d["frequency_hz"], np.linspace(1, 300, 7))
    H = pf.frequency_response(load(S1), np.linspace(1, 300, 7), "C2:fx", "ACC:p")["ACC:p"].values
    np.testing.assert_allclose(np.array(d["real"]) + 1j * np.array(d["imag"]), H, rtol=1e-12)


@pytest.mark.parametrize("suffix", [".nc", ".json", ".csv"])
def test_outputs_and_no_overwrite(tmp_path, capsys, suffix):
    out = tmp_path / f"r{suffix}"
    plot = tmp_path / "p.png"
    args = ["frf", S1, "--excite", "C2:fx", "--respond", "ACC:p", "--respond", "H@0.3:ux",
            "--fmin", "1", "--fmax", "200", "--points", "9", "-o", str(out), "--plot", str(plot)]
    rc, _, err = _run(capsys, *args)
    assert rc == 0 and out.stat().st_size > 0 and plot.stat().st_size > 0, err
    if suffix == ".nc":  # lossless, complex values included
        ds = load_dataset(out)
        H = pf.frequency_response(load(S1), np.linspace(1, 200, 9), "C2:fx",
                                  ["ACC:p", "H@0.3:ux"])
        for n in ("ACC:p", "H@0.3:ux"):
            np.testing.assert_array_equal(ds[n].values, H[n].values)
            assert ds[n].attrs["units"] == H[n].attrs["units"]
        assert ds.frequency.attrs["units"] == "Hz"
    else:
        H = pf.frequency_response(load(S1), np.linspace(1, 200, 9), "C2:fx",
                                  ["ACC:p", "H@0.3:ux"])
    if suffix == ".json":       # every field: dims, data (re/im), units, long names, attrs
        d = json.loads(out.read_text())
        assert d["attrs"]["excite"] == "C2:fx"
        fr = d["coords"]["frequency"]
        assert fr["dims"] == ["frequency"] and fr["attrs"]["units"] == "Hz"
        np.testing.assert_array_equal(fr["data"], np.linspace(1, 200, 9))
        for n, unit in (("ACC:p", "Pa/(N)"), ("H@0.3:ux", "m/(N)")):
            v = d["data_vars"][n]
            assert v["dims"] == ["frequency"] and v["attrs"]["units"] == unit
            assert v["attrs"]["long_name"] == H[n].attrs["long_name"]
            # JSON floats are written with repr: the round trip is exact
            np.testing.assert_array_equal(np.array(v["data"]["real"])
                                          + 1j * np.array(v["data"]["imag"]), H[n].values)
    if suffix == ".csv":        # header and 12 significant digits (rel. error <= 5e-12)
        lines = out.read_text().strip().splitlines()
        assert lines[0] == "frequency_hz,ACC:p re,ACC:p im,H@0.3:ux re,H@0.3:ux im"
        tab = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
        assert tab.shape == (9, 5)
        np.testing.assert_allclose(tab[:, 0], np.linspace(1, 200, 9), rtol=5e-12)
        for k, n in ((1, "ACC:p"), (3, "H@0.3:ux")):
            np.testing.assert_allclose(tab[:, k], H[n].values.real, rtol=5e-12, atol=0)
            np.testing.assert_allclose(tab[:, k + 1], H[n].values.imag, rtol=5e-12, atol=0)
    before = out.read_bytes()
    rc, _, err = _run(capsys, *args)
    assert rc == 2 and "exists" in err and "--overwrite" in err and err.count("\n") == 1
    assert out.read_bytes() == before
    rc, _, err = _run(capsys, *args, "--overwrite")
    assert rc == 0 and err == ""
    # the old spelling still works, with one warning line (a deprecated alias)
    rc, _, err = _run(capsys, *args, "--force")
    assert rc == 0 and err == "pipefsi: warning: --force is deprecated; use --overwrite\n"


def test_modes_outputs_roundtrip(tmp_path, capsys):
    out = tmp_path / "m.nc"
    rc, _, _ = _run(capsys, "modes", S1, "--fmax", "120", "-o", str(out), "--plot",
                    str(tmp_path / "m.png"))
    assert rc == 0
    ds = load_dataset(out)
    ref = pf.natural_frequencies(load(S1), f_max=120.0)
    np.testing.assert_array_equal(ds.omega.values, ref.omega.values)
    np.testing.assert_array_equal(ds.node_state.values, ref.node_state.values)
    assert list(ds.kind.values) == list(ref.kind.values)


def _model_text(**edits) -> str:
    text = (EX / "system1.toml").read_text()
    for old, new in edits.items():
        assert old in text
        text = text.replace(old, new)
    return text


@pytest.mark.parametrize("text, words", [
    (_model_text(**{'inner_diameter = "16.5 mm"': 'inner_diameter = "16.5 kg"'}),
     ["[sections.tube] inner_diameter", "not a length"]),
    (_model_text(**{'to = "ACC"': 'to = "NOPE"'}), ["unknown node 'NOPE'"]),
    (_model_text(**{'fluid = "closed"\n\n[nodes.accumulator]': '\n[nodes.accumulator]'}),
     ["node 'ACC'", "liquid condition"]),
    (_model_text(**{'name = "C2"\nposition = [2.2, 0.0, 0.0]': 'name = "C2"\nposition = [9.2, 3.0, 0.0]',
                    'from = "C2"\nto = "ACC"': 'from = "ACC"\nto = "ACC"'}), ["same node"]),
    (_model_text(**{'wall_thickness = "1.2 mm"': 'wall_thickness = "-1.2 mm"'}),
     ["[sections.tube]", "wall_thickness", "> 0"]),
    (_model_text(**{'format = 1': 'format = 2'}), ["[pipefsi] format"]),
    (_model_text(**{'type = "hose"': 'type = "tube"'}), ["[elements H] type", "'pipe'"]),
    (_model_text(**{'fixed = "all"\nfluid = "closed"': 'fixed = ["ux", "uq"]\nfluid = "closed"'}),
     ["[nodes CYL] fixed", "uq"]),
    (_model_text(**{'springs = { uy = 1.0e6, uz = 1.0e6 }\n\n[[nodes]]\nname = "H0"':
                    'springs = { uy = "1e6 N", uz = 1.0e6 }\n\n[[nodes]]\nname = "H0"'}),
     ["[nodes C1] springs.uy", "stiffness"]),
    (_model_text(**{'position = [1.6, 0.0, 0.0]': 'position = [1.0, 0.0, 0.0]'}), ["zero length"]),
])
def test_bad_model_files_one_line_exit_2(tmp_path, capsys, text, words):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    rc, out, err = _run(capsys, "modes", str(f), "--fmax", "100")
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert str(f) in err
    for w in words:
        assert w in err, (w, err)


def test_disconnected_network(tmp_path, capsys):
    text = _model_text(**{'[[elements]]\ntype = "pipe"\nname = "P4"\nfrom = "C2"\nto = "ACC"\nsection = "tube"\n': ''})
    f = tmp_path / "bad.toml"
    f.write_text(text)
    rc, _, err = _run(capsys, "check", str(f))
    assert rc == 2 and "disconnected" in err


@pytest.mark.parametrize("argv, words", [
    (["modes", S1], ["--fmax"]),
    (["modes", S1, "--fmax", "3 m"], ["--fmax", "frequency"]),
    (["frf", S1, "--excite", "C9:fx", "--respond", "ACC:p", "--fmin", "1", "--fmax", "9",
      "--points", "3"], ["unknown node 'C9'", "system1.toml"]),
    (["frf", S1, "--excite", "C2:fx", "--respond", "ACC:temperature", "--fmin", "1", "--fmax", "9",
      "--points", "3"], ["unknown quantity"]),
    (["frf", S1, "--excite", "C2:fx", "--respond", "ACC:p", "--fmin", "1", "--fmax", "9",
      "--points", "0"], ["--points"]),
    (["modes", S1, "--fmax", "10", "-o", "x.xlsx"], ["unknown result format"]),
    (["nonsense"], ["invalid choice"]),
])
def test_bad_command_lines(capsys, argv, words):
    rc, out, err = _run(capsys, *argv)
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)


def test_missing_file_one_line(capsys):
    rc, _, err = _run(capsys, "check", "/nonexistent/model.toml")
    assert rc == 2 and "/nonexistent/model.toml" in err and "cannot read" in err


def test_debug_shows_traceback(capsys):
    with pytest.raises(pf.ModelError):
        main(["--debug", "check", "/nonexistent/model.toml"])


def test_progress_line_appears_only_after_its_delay(capsys):
    from pipefsi.cli import DelayedProgress
    quiet = DelayedProgress("natural frequencies", delay=3600.0)
    quiet(1, 4)
    quiet.close()
    assert capsys.readouterr().err == ""
    bar = DelayedProgress("natural frequencies", delay=0.0)
    bar(1, 4)
    bar(4, 4)
    bar.close()
    err = capsys.readouterr().err
    assert "natural frequencies" in err and "4/4" in err and err.endswith("\n")


def test_natural_frequencies_reports_progress():
    import pipefsi as pf
    calls = []
    model = pf.io.load(Path(__file__).resolve().parent.parent / "examples" / "system1.toml")
    pf.natural_frequencies(model, f_max=60.0, progress=lambda a, b: calls.append((a, b)))
    assert calls and calls[-1][0] == calls[-1][1]
    assert all(a <= b for a, b in calls)
