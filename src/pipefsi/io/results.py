"""Saving and loading results (netCDF, JSON, CSV) without loss.

netCDF-3 (scipy engine, no extra dependency) has no complex type: a complex
variable ``v`` is stored as ``v__real`` and ``v__imag`` and recombined on
loading; string variables are stored as text.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ModelError

if TYPE_CHECKING:   # xarray is imported where a dataset is read (start-up time)
    import xarray as xr

__all__ = ["save_dataset", "load_dataset", "dataset_to_json", "SUFFIXES"]

SUFFIXES = (".nc", ".json", ".csv")
_RE, _IM = "__real", "__imag"


def _split_complex(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy()
    for name in list(ds.variables):
        v = ds[name]
        if np.iscomplexobj(v.values):
            attrs = dict(v.attrs)
            out = out.drop_vars(name)
            out[f"{name}{_RE}"] = (v.dims, v.values.real, {**attrs, "complex_part": "real"})
            out[f"{name}{_IM}"] = (v.dims, v.values.imag, {**attrs, "complex_part": "imag"})
        elif v.dtype == object:
            out[name] = (v.dims, v.values.astype(str), dict(v.attrs))
    # netCDF attributes must be numbers, strings or arrays of them
    for k, a in list(out.attrs.items()):
        if isinstance(a, bool):
            out.attrs[k] = int(a)
    return out


def _join_complex(ds: xr.Dataset) -> xr.Dataset:
    out = ds
    for name in list(ds.variables):
        if name.endswith(_RE) and name[:-len(_RE)] + _IM in ds.variables:
            base = name[:-len(_RE)]
            re, im = ds[name], ds[base + _IM]
            attrs = {k: v for k, v in re.attrs.items() if k != "complex_part"}
            out = out.drop_vars([name, base + _IM])
            out[base] = (re.dims, re.values + 1j * im.values, attrs)
    return out


def dataset_to_json(ds: xr.Dataset) -> dict:
    """A JSON-ready dict of a result (complex values as real/imag lists).

    Parameters
    ----------
    ds : xarray.Dataset

    Returns
    -------
    dict
    """
    def enc(x):
        x = np.asarray(x)
        if np.iscomplexobj(x):
            return {"real": x.real.tolist(), "imag": x.imag.tolist()}
        if x.dtype == object or x.dtype.kind in "US":
            return x.astype(str).tolist()
        return x.tolist()
    return {
        "attrs": {k: (v.item() if hasattr(v, "item") else v) for k, v in ds.attrs.items()},
        "coords": {k: {"dims": list(v.dims), "data": enc(v.values), "attrs": dict(v.attrs)}
                   for k, v in ds.coords.items()},
        "data_vars": {k: {"dims": list(v.dims), "data": enc(v.values), "attrs": dict(v.attrs)}
                      for k, v in ds.data_vars.items()},
    }


def save_dataset(ds: xr.Dataset, path: str | Path, *, overwrite: bool = False,
                 csv_table=None) -> Path:
    """Write a result to ``.nc`` (lossless), ``.json`` or ``.csv``.

    CSV is for reading by eye and spreadsheets, netCDF for lossless round
    trips.

    Parameters
    ----------
    ds : xarray.Dataset
    path : str or Path
        ``.nc``, ``.json`` or ``.csv``.
    overwrite : bool
        Replace an existing file (otherwise it is not touched).
    csv_table : callable(ds) -> str, optional
        The CSV layout.

    Returns
    -------
    Path
    """
    p = Path(path)
    if p.suffix not in SUFFIXES:
        raise ModelError(f"{p}: unknown result format {p.suffix!r}; use one of {', '.join(SUFFIXES)}")
    if p.exists() and not overwrite:
        raise ModelError(f"{p}: exists; not overwritten (use overwrite=True, or --overwrite)")
    if p.suffix == ".nc":
        _split_complex(ds).to_netcdf(p, engine="scipy")
    elif p.suffix == ".json":
        p.write_text(json.dumps(dataset_to_json(ds), indent=1), encoding="utf-8")
    else:
        if csv_table is None:
            raise ModelError(f"{p}: no CSV layout for this result; use .nc or .json")
        p.write_text(csv_table(ds), encoding="utf-8")
    return p


def load_dataset(path: str | Path) -> xr.Dataset:
    """Read a result written by :func:`save_dataset` as ``.nc``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    xarray.Dataset
        With its complex variables recombined.
    """
    import xarray as xr
    p = Path(path)
    with xr.open_dataset(p, engine="scipy") as ds:
        return _join_complex(ds.load())
