"""Model files: round trips, every example loads and solves, the loader never crashes."""

from __future__ import annotations

import copy
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pipefsi as pf
from pipefsi.io import dumps, from_dict, load, loads, save, to_dict

EX = Path(__file__).resolve().parents[1] / "examples"
FILES = sorted(EX.glob("*.toml"))


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_examples_load_round_trip_and_solve(path):
    """Each example: loads, writes back to the same model (to_dict equal after a
    round trip through TOML text) and has natural frequencies to 100 Hz whose
    residuals verify, identical for the original and the round-tripped model
    (the band only bounds the cost: the 20 m Delft pipe has 17 modes to 100 Hz)."""
    m = load(path)
    d = to_dict(m)
    m2 = loads(dumps(m), "roundtrip")
    assert to_dict(m2) == d
    ds = pf.natural_frequencies(m, f_max=100.0)
    assert ds.sizes["mode"] > 0 and float(ds.residual.max()) < 1e-8
    ds2 = pf.natural_frequencies(m2, f_max=100.0)
    np.testing.assert_array_equal(ds.omega.values, ds2.omega.values)


def test_units_give_the_same_model():
    """'16.5 mm' and 0.0165 are the same value (pint conversion, to rounding)."""
    text = (EX / "system1.toml").read_text()
    m1 = loads(text)
    m2 = loads(text.replace('inner_diameter = "16.5 mm"', "inner_diameter = 0.0165")
               .replace('bulk_modulus = "1400 MPa"', "bulk_modulus = 1.4e9"))
    s1 = m1.element("P1").section
    s2 = m2.element("P1").section
    assert s1.inner_diameter == pytest.approx(s2.inner_diameter, rel=1e-15)
    assert m1.fluid.bulk_modulus == pytest.approx(m2.fluid.bulk_modulus, rel=1e-15)


def test_absurd_position_is_refused():
    """Found by the fuzz test: a coordinate of 1.34e154 m overflowed the length."""
    text = (EX / "system1.toml").read_text().replace("position = [1.0, 0.0, 0.0]",
                                                      "position = [1.3407807929942597e+154, 0.0, 0.0]")
    with pytest.raises(pf.ModelError, match="within"):
        loads(text, "big.toml")


def test_save_refuses_to_overwrite(tmp_path):
    m = load(EX / "system1.toml")
    p = save(m, tmp_path / "m.toml")
    with pytest.raises(pf.ModelError, match="exists"):
        save(m, p)
    save(m, p, overwrite=True)
    assert to_dict(load(p)) == to_dict(m)


BASE = tomllib.loads((EX / "system1.toml").read_text())
_JUNK = st.one_of(st.none(), st.booleans(), st.integers(-10, 10),
                  st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                  st.lists(st.integers(), max_size=4), st.dictionaries(st.text(max_size=5),
                                                                       st.integers(), max_size=3))


def _paths(d, prefix=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


PATHS = list(_paths(BASE))


# derandomize: the same examples in every run (CI must not flake); found once
# this way: a coordinate of 1e154 overflowed a length instead of being refused
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)
@given(st.lists(st.tuples(st.sampled_from(PATHS), st.sampled_from(["set", "delete"]), _JUNK),
                min_size=1, max_size=4))
def test_fuzz_loader_never_crashes(edits):
    """Random corruption of a valid model: the loader returns a Model or raises
    ModelError -- never another exception (hypothesis)."""
    d = copy.deepcopy(BASE)
    for path, op, junk in edits:
        parent = d
        try:
            for k in path[:-1]:
                parent = parent[k]
            if op == "delete":
                del parent[path[-1]]
            else:
                parent[path[-1]] = junk
        except (KeyError, IndexError, TypeError):
            continue
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", pf.RangeWarning)
        try:
            from_dict(d, "fuzz.toml")
        except pf.ModelError as exc:
            assert str(exc).startswith("fuzz.toml")
    for w in caught:      # a value outside its usual range: a warning naming the file
        assert issubclass(w.category, pf.RangeWarning) and str(w.message).startswith("fuzz.toml")


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.text(max_size=200))
def test_fuzz_text_never_crashes(text):
    try:
        loads(text, "fuzz.toml")
    except pf.ModelError as exc:
        assert str(exc).startswith("fuzz.toml")
