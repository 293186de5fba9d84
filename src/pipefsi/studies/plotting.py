"""Figures of parameter studies (matplotlib; functions return Figures)."""

from __future__ import annotations

import numpy as np

__all__ = ["tracks", "frf_overlay"]


def tracks(ds, *, dim: str | None = None, title: str | None = None):
    """Natural frequency against a parameter, one line per tracked mode, coloured by kind.

    Parameters
    ----------
    ds : xarray.Dataset
        A modes sweep with tracks (:func:`pipefsi.studies.sweep`); along a
        grid's first parameter by default.  For several parameters, the
        other parameters are fixed at their first values.
    """
    from ..plot import _KIND_COLORS, _plt
    plt = _plt()
    if "tracked_frequency" not in ds:
        raise ValueError("tracks: the sweep has no mode tracks (a modes sweep with MAC shapes)")
    dim = dim or ds.attrs.get("tracked_along")
    tf = ds["tracked_frequency"]
    others = [d for d in tf.dims if d not in (dim, "track")]
    tf = tf.isel({d: 0 for d in others})
    kinds = ds["track_kind"].isel({d: 0 for d in others if d in ds["track_kind"].dims}).values
    x = ds[dim].values
    fig, ax = plt.subplots(figsize=(7, 5))
    seen = set()
    for t in range(tf.sizes["track"]):
        y = tf.isel(track=t).values
        if not np.any(np.isfinite(y)):
            continue
        k = str(kinds[t]) or "unknown"
        ax.plot(x, y, "-o", ms=3, color=_KIND_COLORS.get(k, "0.5"),
                label=k if k not in seen else None)
        seen.add(k)
    unit = ds[dim].attrs.get("units", "")
    ax.set_xlabel(f"{dim} [{unit}]")
    ax.set_ylabel("natural frequency [Hz]")
    ax.set_title(title or f"{ds.attrs.get('model', '')}: modes tracked by MAC")
    ax.legend(fontsize="small", title="kind")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def frf_overlay(ds, response: str | None = None, *, title: str | None = None):
    """FRF magnitude in dB for every point of an ``frf`` sweep, one curve per point."""
    from ..plot import _plt
    plt = _plt()
    names = [v for v in ds.data_vars if "frequency" in ds[v].dims]
    response = response or names[0]
    h = ds[response]
    pdims = [d for d in h.dims if d != "frequency"]
    stacked = h.stack(_p=pdims) if pdims else h.expand_dims(_p=[0])
    fig, ax = plt.subplots(figsize=(8, 5))
    f = ds["frequency"].values
    for i in range(stacked.sizes["_p"]):
        col = stacked.isel(_p=i)
        lab = ", ".join(f"{d}={float(col[d]):.4g}" for d in pdims) if pdims else response
        if "point" in pdims:
            lab = ", ".join(f"{c}={float(col[c]):.4g}" for c in col.coords
                            if c not in ("frequency", "_p", "point") and col[c].ndim == 0)
        ax.plot(f, 20 * np.log10(np.maximum(np.abs(col.values), 1e-300)), lw=1, label=lab)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"|{response}| [dB re 1 {h.attrs.get('units', '')}]")
    ax.set_title(title or f"{ds.attrs.get('model', '')}: {response}")
    if stacked.sizes["_p"] <= 12:
        ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
