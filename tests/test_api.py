"""The public API's names and the results contract (docs/develop.md, "Naming").

Renamed names keep working as deprecated aliases; a modes dataset carries a
documented ModesInfo that mode shapes and sensitivities read (never guess).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pipefsi as pf
from pipefsi.cli import main
from pipefsi.io.results import load_dataset, save_dataset
from pipefsi.results import ModesInfo, modes_info

EX = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def column():
    """A clamped steel tube with a closed liquid column: modes to 300 Hz are cheap."""
    oil = pf.Fluid(870.0, 1.4e9)
    steel = pf.Material(7850.0, 2.07e11, 0.3, name="steel")
    tube = pf.Section(16.5e-3, steel, wall_thickness=1.2e-3, name="tube")
    nodes = [pf.Node("A", (0, 0, 0), fixed="all", fluid="closed"), pf.Node("M", (0, 0, 0.6)),
             pf.Node("B", (0, 0, 1.2), fixed="all", fluid="closed")]
    model = pf.Model(oil, nodes, [pf.Pipe("P1", "A", "M", tube), pf.Pipe("P2", "M", "B", tube)])
    return model, pf.natural_frequencies(model, f_max=300.0)


def test_modes_carry_their_info_through_selection_and_files(column, tmp_path):
    model, modes = column
    info = modes_info(modes)
    assert info == ModesInfo(model="", f_min_hz=0.0, f_max_hz=300.0, damped=False,
                             max_damping_ratio=0.5)
    assert modes_info(modes.isel(mode=[0])) == info
    save_dataset(modes, tmp_path / "m.nc")
    assert modes_info(load_dataset(tmp_path / "m.nc")) == info
    shapes = pf.mode_shapes(model, modes.isel(mode=[0]), points_per_element=3)
    assert modes_info(shapes) == info


def test_a_dataset_without_the_contract_is_refused_not_guessed(column):
    """mode_shapes and sensitivities read one contract; without it, one clear error."""
    model, modes = column
    bare = modes.copy()
    bare.attrs = {}
    with pytest.raises(pf.ModelError, match="not a result of natural_frequencies"):
        pf.mode_shapes(model, bare)
    with pytest.raises(pf.ModelError, match="not a result of natural_frequencies"):
        pf.sensitivities(model, bare, ["fluid.bulk_modulus"])


def test_frequency_response_old_keyword_f(column):
    model, _ = column
    f = np.array([50.0, 120.0])
    new = pf.frequency_response(model, frequencies=f, excite="M:fx", respond="M:ux")
    with pytest.warns(DeprecationWarning, match="'f' is deprecated; use 'frequencies'"):
        old = pf.frequency_response(model, f=f, excite="M:fx", respond="M:ux")
    np.testing.assert_array_equal(new["M:ux"].values, old["M:ux"].values)
    with pytest.raises(TypeError, match="both"):
        pf.frequency_response(model, f=f, frequencies=f, excite="M:fx", respond="M:ux")


def test_sweep_old_keyword_mac_points(column):
    model, _ = column
    with pytest.warns(DeprecationWarning, match="'mac_points' is deprecated; use "
                                                "'points_per_element'"):
        ds = pf.sweep(model, {"fluid.bulk_modulus": [1.4e9]}, f_max=100.0, workers=1,
                      mac_points=0, track_modes=False)
    assert "shape" not in ds and list(ds["status"].values) == ["done"]


def test_cli_old_option_spellings_still_work(capsys):
    """--max-damping and --force: one warning line each, same result as the new names."""
    args = ["modes", str(EX / "system1.toml"), "--fmax", "60", "--json"]
    assert main(args + ["--max-damping-ratio", "0.3"]) == 0
    new = capsys.readouterr()
    assert new.err == ""
    assert main(args + ["--max-damping", "0.3"]) == 0
    old = capsys.readouterr()
    assert old.out == new.out
    assert old.err == "pipefsi: warning: --max-damping is deprecated; use --max-damping-ratio\n"


def test_calibration_result_as_a_dataset():
    """The one analysis that returns no Dataset converts to one."""
    from pipefsi.studies.calibration import CalibrationResult
    m = pf.io.load(EX / "system1.toml")
    res = CalibrationResult(
        params=["fluid.bulk_modulus"], values={"fluid.bulk_modulus": 1.5e9},
        initial={"fluid.bulk_modulus": 1.4e9}, bounds={"fluid.bulk_modulus": (1e9, 2e9)},
        std_error={"fluid.bulk_modulus": 1e7}, measured=np.array([10.0, 20.0]),
        fitted=np.array([10.1, 19.9]), initial_fitted=np.array([9.0, 21.0]),
        matched_mode=np.array([1, 2]), model=m, cost=1e-4, n_evaluations=3, success=True,
        message="ok", mac=np.array([0.99, 0.98]))
    ds = res.to_dataset()
    assert ds["value"].sel(parameter="fluid.bulk_modulus") == 1.5e9
    assert list(ds["units"].values) == ["Pa"]
    np.testing.assert_array_equal(ds["fitted"].values, [10.1, 19.9])
    assert ds.attrs["success"] == 1 and ds.sizes["measurement"] == 2
