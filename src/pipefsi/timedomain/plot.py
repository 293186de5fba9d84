"""Figures of time histories (matplotlib; functions return Figures, never show them)."""

from __future__ import annotations

import numpy as np

__all__ = ["time_history"]


def time_history(ds, *, names=None, excitation: bool = True):
    """Time histories of a :func:`pipefsi.transient` result, one panel per unit.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`pipefsi.transient` (coordinate ``time`` [s]).
    names : list of str, optional
        Responses to draw (default all).
    excitation : bool
        Draw the excitation signal in a top panel.

    Returns
    -------
    matplotlib.figure.Figure
        Axes share the time axis (in ms); the title states the method's
        parameters (``sigma``, number of frequencies, window).
    """
    from ..plot import _plt
    plt = _plt()
    names = list(ds.data_vars) if names is None else list(names)
    units: dict[str, list[str]] = {}
    for n in names:
        units.setdefault(ds[n].attrs.get("units", ""), []).append(n)
    panels = list(units.items())
    show_exc = excitation and "excitation" in ds.coords
    n_ax = len(panels) + int(show_exc)
    fig, axes = plt.subplots(n_ax, 1, figsize=(8, 2.2 + 1.8 * n_ax), sharex=True, squeeze=False)
    axes = axes[:, 0]
    t_ms = 1e3 * np.asarray(ds.time.values)
    k = 0
    if show_exc:
        e = ds.coords["excitation"]
        # from rest: draw the zero before t = 0, so a step shows as one
        t0 = -0.03 * (t_ms[-1] - t_ms[0] if t_ms.size > 1 else 1.0)
        axes[0].plot(np.concatenate([[t0, 0.0], t_ms]), np.concatenate([[0.0, 0.0], e.values]),
                     color="0.3", lw=1.0)
        axes[0].set_ylabel(f"{ds.attrs.get('excite', 'excitation')} [{e.attrs.get('units', '')}]")
        k = 1
    for ax, (unit, group) in zip(axes[k:], panels):
        for n in group:
            ax.plot(t_ms, ds[n].values, lw=1.0, label=n)
        ax.set_ylabel(f"[{unit}]")
        ax.legend(fontsize="small", loc="best")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [ms]")
    a = ds.attrs
    if "sigma_per_s" in a:
        axes[0].set_title(f"response to {a.get('signal', '')} of {a.get('excite', '')}: inverse "
                          f"Laplace by FFT, sigma = {a['sigma_per_s']:.4g} 1/s, "
                          f"{a['n_freq']} frequencies to {a['band_hz']:.4g} Hz, "
                          f"{a['window']} window", fontsize="small")
    fig.tight_layout()
    return fig
