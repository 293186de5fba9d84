"""Parameters of a study: dotted model paths, their units, values and samples.

A parameter is a dotted path into the model (``materials.steel.youngs_modulus``,
``sections.tube.wall_thickness``, ``nodes.C1.springs.uy``,
``elements.V1.resistance``, ``nodes.ACC.accumulator.mean_pressure`` or the
derived ``elements.H1.length``; see :mod:`pipefsi.variants`).  Values are SI;
text values may carry units (``"0.3 m:0.9 m:7"``), converted with the unit
kind the path has in the model file.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError
from ..io import modelfile as _mf
from ..units import to_si

__all__ = ["path_kind", "parse_values", "current_value", "grid_points", "random_points",
           "latin_hypercube_points", "SI_UNITS"]

# SI unit written in results, per unit kind
SI_UNITS = {
    "length": "m", "pressure": "Pa", "density": "kg/m^3", "volume": "m^3", "mass": "kg",
    "viscosity": "Pa s", "velocity": "m/s", "stiffness": "N/m", "rotational_stiffness": "N m/rad",
    "damping": "N s/m", "rotational_damping": "N m s/rad", "inertia": "kg m^2",
    "resistance": "Pa s/m^3", "inertance": "kg/m^4", "frequency": "Hz", "flow": "m^3/s",
    "dimensionless": "1",
}


def path_kind(path: str) -> str:
    """Unit kind of the value at a dotted model path (as in the model file).

    Raises
    ------
    ModelError
        For a path whose last key is not a numeric model value.
    """
    parts = path.split(".")
    head, key = parts[0], parts[-1]
    table = None
    if head == "fluid" and len(parts) == 2:
        table = _mf._FLUID
    elif head == "materials" and len(parts) == 3:
        table = _mf._MATERIAL
    elif head == "sections" and len(parts) == 3:
        table = _mf._SECTION
    elif head == "elements" and len(parts) == 3:
        if key == "length":
            return "length"
        table = _mf._ELEMENT
    elif head == "nodes" and len(parts) == 4 and parts[2] in ("springs", "dampers"):
        rot = key in ("rx", "ry", "rz")
        if parts[2] == "springs":
            return "rotational_stiffness" if rot else "stiffness"
        return "rotational_damping" if rot else "damping"
    elif head == "nodes" and len(parts) == 4 and parts[2] == "accumulator":
        table = _mf._ACCUMULATOR
    elif head == "nodes" and len(parts) == 3:
        table = _mf._NODE
    if table is None:
        raise ModelError(f"parameter '{path}': unknown path; expected fluid.KEY, materials.NAME.KEY, "
                         "sections.NAME.KEY, nodes.NAME.KEY, nodes.NAME.springs.DOF, "
                         "nodes.NAME.accumulator.KEY or elements.NAME.KEY")
    kind = table.get(key)
    if kind is None or key == "position":
        allowed = sorted(k for k, v in table.items() if v is not None and k != "position")
        raise ModelError(f"parameter '{path}': {key!r} is not a numeric value that can be varied; "
                         f"allowed keys here: {', '.join(allowed)}")
    return kind


def _one(text: str, kind: str, where: str) -> float:
    text = text.strip()
    try:
        return float(text)
    except ValueError:
        return to_si(text, kind, where)


def parse_values(text: str, kind: str, where: str = "command line") -> np.ndarray:
    """Values from ``a:b:n`` (``n`` evenly spaced, ends included) or ``v1,v2,…``.

    Each value is a number (SI) or a quantity with a unit of ``kind``.

    Returns
    -------
    numpy.ndarray, shape (n,)
        SI values.
    """
    text = str(text).strip()
    if not text:
        raise ModelError(f"{where}: no values given; expected a:b:n or v1,v2,...")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ModelError(f"{where}: {text!r}: expected a:b:n (start, stop, number of values)")
        a, b = (_one(p, kind, where) for p in parts[:2])
        try:
            n = int(parts[2])
        except ValueError:
            raise ModelError(f"{where}: {text!r}: the number of values {parts[2]!r} must be an "
                             "integer >= 1") from None
        if n < 1:
            raise ModelError(f"{where}: {text!r}: the number of values must be >= 1")
        vals = np.linspace(a, b, n) if n > 1 else np.array([a])
    else:
        vals = np.array([_one(p, kind, where) for p in text.split(",") if p.strip() != ""])
        if vals.size == 0:
            raise ModelError(f"{where}: no values given; expected a:b:n or v1,v2,...")
    if not np.all(np.isfinite(vals)):
        raise ModelError(f"{where}: values must be finite, got {text!r}")
    return vals


def current_value(model, path: str) -> float:
    """The model's present value at ``path`` (SI), e.g. the start of a fit."""
    parts = path.split(".")
    head = parts[0]
    if head == "elements" and len(parts) == 3 and parts[2] == "length":
        model.element(parts[1])
        return float(model.length(parts[1]))
    if head == "fluid":
        obj = model.fluid
    elif head == "materials":
        mats = [s.material for s in model.sections if s.material.name == parts[1]]
        if not mats:
            raise ModelError(f"parameter '{path}': unknown material {parts[1]!r}")
        obj = mats[0]
    elif head == "sections":
        secs = [s for s in model.sections if s.name == parts[1]]
        if not secs:
            raise ModelError(f"parameter '{path}': unknown section {parts[1]!r}")
        obj = secs[0]
        if parts[2] == "wall_thickness":
            return float(obj.thickness)
        if parts[2] == "outer_diameter":
            return float(obj.inner_diameter + 2 * obj.thickness)
    elif head == "nodes":
        obj = model.node(parts[1])
        if len(parts) == 4 and parts[2] in ("springs", "dampers"):
            return float(getattr(obj, parts[2]).get(parts[3], 0.0))
        if len(parts) == 4 and parts[2] == "accumulator":
            if obj.accumulator is None:
                raise ModelError(f"parameter '{path}': node {obj.name!r} has no accumulator")
            obj = obj.accumulator
    elif head == "elements":
        obj = model.element(parts[1])
    else:
        raise ModelError(f"parameter '{path}': unknown path")
    v = getattr(obj, parts[-1], None)
    if v is None:
        raise ModelError(f"parameter '{path}': the model has no value there to start from")
    return float(v)


def grid_points(values: dict[str, np.ndarray]) -> list[dict[str, float]]:
    """All combinations (C order: the last parameter varies fastest)."""
    keys = list(values)
    mesh = np.meshgrid(*[np.asarray(values[k], float) for k in keys], indexing="ij")
    flat = [m.ravel() for m in mesh]
    return [{k: float(flat[j][i]) for j, k in enumerate(keys)} for i in range(flat[0].size)]


def _bounds(bounds: dict[str, tuple[float, float]]):
    for k, (lo, hi) in bounds.items():
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ModelError(f"parameter '{k}': bounds must be finite with low <= high, "
                             f"got ({lo}, {hi})")
    return list(bounds), np.array([b[0] for b in bounds.values()]), \
        np.array([b[1] for b in bounds.values()])


def random_points(bounds: dict[str, tuple[float, float]], n: int, seed: int = 0) -> list[dict]:
    """``n`` independent uniform samples in the box ``bounds`` (seeded)."""
    keys, lo, hi = _bounds(bounds)
    u = np.random.default_rng(seed).random((int(n), len(keys)))
    x = lo + u * (hi - lo)
    return [{k: float(x[i, j]) for j, k in enumerate(keys)} for i in range(x.shape[0])]


def latin_hypercube_points(bounds: dict[str, tuple[float, float]], n: int,
                           seed: int = 0) -> list[dict]:
    """``n`` Latin-hypercube samples in the box (``scipy.stats.qmc``, seeded):
    each parameter's range is cut into ``n`` equal strata, each hit once."""
    from scipy.stats import qmc
    keys, lo, hi = _bounds(bounds)
    u = qmc.LatinHypercube(d=len(keys), seed=seed).random(int(n))
    x = lo + u * (hi - lo)
    return [{k: float(x[i, j]) for j, k in enumerate(keys)} for i in range(x.shape[0])]


