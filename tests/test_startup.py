"""Start-up stays light: ``pipefsi --version`` and ``pipefsi check`` import no heavy stack.

Structural checks only (which modules a fresh interpreter has imported), never
wall-clock time.  Also: the lazy public API still resolves every name, and the
fast unit path of :mod:`pipefsi.units` gives exactly pint's values.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import pipefsi as pf
from pipefsi import units

ROOT = Path(__file__).resolve().parents[1]
SYSTEM1 = ROOT / "examples" / "system1.toml"
HEAVY = ("xarray", "matplotlib", "dask", "distributed", "mpmath")

_PROBE = """
import json, sys
{body}
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in {heavy!r})))
"""


def _imported_after(body: str) -> tuple[list[str], str]:
    """Run ``body`` in a fresh interpreter; the heavy modules it imported and its output."""
    env = dict(os.environ)
    src = str(Path(pf.__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", _PROBE.format(body=body, heavy=HEAVY)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    *out, last = proc.stdout.rstrip("\n").split("\n")
    return json.loads(last), "\n".join(out)


def test_import_pipefsi_is_light():
    heavy, _ = _imported_after("import pipefsi")
    assert heavy == []


def test_version_imports_no_heavy_module():
    heavy, out = _imported_after(
        "from pipefsi.cli import main\nassert main(['--version']) == 0")
    assert out.strip() == f"pipefsi {pf.__version__}"
    assert heavy == []


def test_version_does_not_import_numpy():
    _, out = _imported_after("from pipefsi.cli import main\nmain(['--version'])\n"
                             "print('numpy' in sys.modules, 'scipy' in sys.modules, "
                             "'pint' in sys.modules)")
    assert out.splitlines()[-1] == "False False False"


def test_check_imports_no_heavy_module():
    heavy, out = _imported_after(
        f"from pipefsi.cli import main\nassert main(['check', {str(SYSTEM1)!r}]) == 0\n"
        "print('pint' in sys.modules, 'scipy' in sys.modules)")
    assert heavy == []
    *printed, flags = out.splitlines()
    assert flags == "False False"      # the file's units take the fast path
    assert printed[0].endswith("OK, 'System 1 (assumed geometry)': 6 nodes, 5 elements "
                               "(5 pipes/hoses), line length 2.8 m")
    assert len(printed) == 7


def test_help_of_every_command_imports_no_heavy_module():
    heavy, _ = _imported_after(
        "from pipefsi.cli import main\n"
        "import contextlib, io\n"
        "for cmd in ('check', 'modes', 'frf', 'sweep', 'sensitivity', 'calibrate', "
        "'verify', 'transient'):\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        main([cmd, '--help'])")
    assert heavy == []


def test_lazy_public_api():
    for name in pf.__all__:
        assert getattr(pf, name) is not None, name
    assert set(pf.__all__) <= set(dir(pf))
    ns: dict = {}
    exec("from pipefsi import *", ns)
    assert set(pf.__all__) <= set(ns)
    from pipefsi.analysis import natural_frequencies
    from pipefsi.studies.runner import sweep
    from pipefsi.timedomain.response import transient
    assert pf.natural_frequencies is natural_frequencies
    assert pf.sweep is sweep and pf.studies.sweep is sweep
    assert pf.transient is transient and pf.timedomain.transient is transient
    assert pf.analysis.is_damped is pf.is_damped        # submodules as attributes, as before
    assert pf.io.load is pf.io.modelfile.load
    with pytest.raises(AttributeError):
        pf.no_such_name
    with pytest.raises(AttributeError):
        pf.studies.no_such_name
    with pytest.raises(AttributeError):
        pf.timedomain.no_such_name


# ------------------------------------------------------------------ units
_NUMBERS = ["16.5", "1400", "1e6", "0.3", "-2.5", "7.85", "0", "-0.0", "+3", ".5", "5.",
            "1.5e-3", "2E+06", "0.1", "0.7", "3.3", "123456789012345678901", "1e-300"]


@pytest.mark.parametrize("unit", sorted(units._FAST_UNITS))
def test_fast_units_match_pint_exactly(unit):
    si, _ = units._FAST_UNITS[unit]
    ureg = units._registry()
    spellings = {unit, unit.replace("*", " "), unit.replace("^", "**"),
                 unit.replace("/", " / ").replace("*", " * ")}
    for number in _NUMBERS:
        for spelling in spellings:
            for text in (f"{number} {spelling}", f"  {number}\t {spelling} "):
                fast = units._fast_si(text, si)
                ref = float(ureg.Quantity(text).to(si).magnitude)
                assert fast is not None, text
                assert fast == ref and math.copysign(1, fast) == math.copysign(1, ref), (
                    f"{text!r}: fast path {fast!r}, pint {ref!r} (regenerate the factor of "
                    f"{unit!r} in pipefsi.units._FAST_UNITS from pint)")


@pytest.mark.parametrize("text,kind", [
    ("16.5 mm", "pressure"),     # wrong dimension: pint's message
    ("007 mm", "length"),        # pint's own (odd) reading of leading zeros
    ("1,000 mm", "length"), ("3 yd", "length"), ("2 N/cm", "stiffness"),
    ("16.5mm", "length"), ("1 m^-3", "length"), ("nan mm", "length"), ("", "length"),
    ("1" + "0" * 400 + " m", "length"),
])
def test_other_strings_go_to_pint(text, kind):
    assert units._fast_si(text, units.KINDS[kind][0]) is None
    ureg = units._registry()
    try:
        expected = float(ureg.Quantity(text).to(units.KINDS[kind][0] or "dimensionless").magnitude)
    except Exception:
        with pytest.raises(pf.ModelError):
            units.to_si(text, kind, "here")
    else:
        if math.isfinite(expected):
            assert units.to_si(text, kind, "here") == expected
        else:
            with pytest.raises(pf.ModelError):
                units.to_si(text, kind, "here")


def test_to_si_errors_unchanged():
    with pytest.raises(pf.ModelError, match=r"here: '16.5 mm' is not a pressure"):
        units.to_si("16.5 mm", "pressure", "here")
    with pytest.raises(pf.ModelError, match="is not finite"):
        units.to_si("1e400 mm", "length", "here")
    assert units.to_si("0.32 L", "volume", "here") == 0.32 * 0.0010000000000000002
