"""Parameters of a study: dotted model paths, their units, values and samples.

A parameter is a dotted path into the model (``materials.steel.youngs_modulus``,
``sections.tube.wall_thickness``, ``nodes.C1.springs.uy``,
``elements.V1.resistance``, ``nodes.ACC.accumulator.mean_pressure`` or the
derived ``elements.H1.length``).  Paths, their unit kinds and their ranges
come from the parameter schema (:mod:`pipefsi.schema`), values from
:func:`pipefsi.variants.value_at`.  Values are SI; text values may carry
units (``"0.3 m:0.9 m:7"``), converted with the unit kind of the path.
"""

from __future__ import annotations

import math

import numpy as np

from .. import schema
from ..errors import ModelError
from .._deprecation import renamed, warn_renamed
from ..units import UNIT_KINDS, to_si
from ..variants import value_at

__all__ = ["path_unit_kind", "path_kind", "parse_values", "current_value", "grid_points", "random_points",
           "latin_hypercube_points", "SI_UNITS"]

#: SI unit written in results, per unit kind (a view of :data:`pipefsi.units.UNIT_KINDS`)
SI_UNITS = {name: k.label for name, k in UNIT_KINDS.items()}


def path_unit_kind(path: str) -> str:
    """Unit kind of the value at a dotted model path (:func:`pipefsi.schema.resolve`).

    Parameters
    ----------
    path : str

    Returns
    -------
    str
        A key of :data:`pipefsi.units.UNIT_KINDS`.

    Raises
    ------
    ModelError
        For a path whose last key is not a numeric model value.
    """
    return schema.resolve(path).unit_kind


def path_kind(path: str) -> str:
    """Deprecated name of :func:`path_unit_kind`.

    Parameters
    ----------
    path : str

    Returns
    -------
    str
    """
    warn_renamed("path_kind", "path_unit_kind", "pipefsi.studies")
    return path_unit_kind(path)


def _one(text: str, unit_kind: str, where: str) -> float:
    return to_si(text.strip(), unit_kind, where)


@renamed(kind="unit_kind")
def parse_values(text: str, unit_kind: str, where: str = "command line") -> np.ndarray:
    """Values from ``a:b:n`` (``n`` evenly spaced, ends included) or ``v1,v2,…``.

    Each value is a number (SI) or a quantity with a unit of ``unit_kind``.

    Parameters
    ----------
    text : str
        ``a:b:n`` or ``v1,v2,...``.
    unit_kind : str
        A key of :data:`pipefsi.units.UNIT_KINDS` (:func:`path_unit_kind`).
    where : str
        Location for messages.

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
        a, b = (_one(p, unit_kind, where) for p in parts[:2])
        try:
            n = int(parts[2])
        except ValueError:
            raise ModelError(f"{where}: {text!r}: the number of values {parts[2]!r} must be an "
                             "integer >= 1") from None
        if n < 1:
            raise ModelError(f"{where}: {text!r}: the number of values must be >= 1")
        vals = np.linspace(a, b, n) if n > 1 else np.array([a])
    else:
        vals = np.array([_one(p, unit_kind, where) for p in text.split(",") if p.strip() != ""])
        if vals.size == 0:
            raise ModelError(f"{where}: no values given; expected a:b:n or v1,v2,...")
    if not np.all(np.isfinite(vals)):
        raise ModelError(f"{where}: values must be finite, got {text!r}")
    return vals


def current_value(model, path: str) -> float:
    """The model's value in use at ``path`` (SI), e.g. the start of a fit.

    Parameters
    ----------
    model : Model
    path : str

    Returns
    -------
    float
    """
    return value_at(model, path)


def grid_points(values: dict[str, np.ndarray]) -> list[dict[str, float]]:
    """All combinations (C order: the last parameter varies fastest).

    Parameters
    ----------
    values : dict of path -> (n_k,) array
        The values of each parameter.

    Returns
    -------
    list of dict
        One ``{path: value}`` per point.
    """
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
    """``n`` independent uniform samples in the box ``bounds`` (seeded).

    Parameters
    ----------
    bounds : dict of path -> (low, high)
    n : int
        Number of samples.
    seed : int
        Seed of the generator.

    Returns
    -------
    list of dict
        One ``{path: value}`` per sample.
    """
    keys, lo, hi = _bounds(bounds)
    u = np.random.default_rng(seed).random((int(n), len(keys)))
    x = lo + u * (hi - lo)
    return [{k: float(x[i, j]) for j, k in enumerate(keys)} for i in range(x.shape[0])]


def latin_hypercube_points(bounds: dict[str, tuple[float, float]], n: int,
                           seed: int = 0) -> list[dict]:
    """``n`` Latin-hypercube samples in the box (``scipy.stats.qmc``, seeded).

    Each parameter's range is cut into ``n`` equal strata, each hit once.

    Parameters
    ----------
    bounds : dict of path -> (low, high)
    n : int
        Number of samples.
    seed : int
        Seed of the generator.

    Returns
    -------
    list of dict
        One ``{path: value}`` per sample.
    """
    from scipy.stats import qmc
    keys, lo, hi = _bounds(bounds)
    u = qmc.LatinHypercube(d=len(keys), seed=seed).random(int(n))
    x = lo + u * (hi - lo)
    return [{k: float(x[i, j]) for j, k in enumerate(keys)} for i in range(x.shape[0])]


